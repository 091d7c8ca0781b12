"""Back-projection: carry an edit of a part hierarchy over to the points of a segmented cloud.

Each point belongs to one source node (``point_part``: pre-order index into ``source.parts()``).
A ``node_map`` says which edited node each surviving source node became; ``apply_delta_tracked``
gives it exactly for a ``ShapeDelta``, ``match_nodes`` recovers it by matching for an edited shape
that comes without its delta. Then

- points of a surviving node move with the map between its source box and its edited box: into the
  source box frame, scaled per axis by edited size / source size, out of the edited box frame
  (``p' = R_e diag(k) R_s^T (p - c_s) + c_e``); normals go through the inverse transpose
  ``R_e diag(1/k) R_s^T`` and are re-normalised (a pure rotation for uniform scaling);
- points of deleted nodes (and of nodes under a deleted ancestor) are dropped;
- a kept leaf whose box area changed by more than ``SCALE_TOLERANCE`` is resampled to the density
  it had (count x area ratio): a seeded, evenly spread subset where it shrank (``_thinned``: one
  point per grid cell first, so thin ends where parts touch keep points), and where it grew new points
  between some of its points and near neighbours (``_resampled``: the fields of the first point,
  normals interpolated), so that the spacing stays the input's;
- every edited leaf that receives no points (the added parts) copies a real part: the part of
  the input with the same label path (any one, the edit may have deleted it; the one nearest in
  box size), else the one of a ``PartDonor`` (the example cloud B of a transfer), else the same
  local label in either. The model's points, colours, normals and other properties are mapped from
  its box into the new box, whose axes are first renamed after the model box's (long to long:
  ``structedit.box.aligned_box``; a decoded box names its axes in any order), and resampled as above (its count x box area ratio x the input's
  density / the donor's). Only a part with no model anywhere is sampled on its box surface
  (``area x density`` points), with face normals, the mean colour of the nearest kept part and
  the other properties (an alpha, an intensity) of the kept point nearest to the box centre. Densities are points per unit area estimated from the spacing
  (``surface_density``), so new points get the input's spacing.

The output cloud carries two extra properties: ``part`` (pre-order index into ``edited.parts()``
of each point's node; it replaces a ``part`` property of the input) and ``is_new`` (1 for every
point that is not an input point carried over: the points of added parts and the points that
fill grown parts). Every random draw takes a part's points in their canonical order
(``segmentation.subset.canonical_order``), so a file with its points shuffled gets the same
points back: the unchanged parts' in the file's order, the resampled and copied ones sorted.
"""
from __future__ import annotations

import warnings
from dataclasses import asdict, dataclass
from typing import Sequence

import numpy as np

from structedit.box import aligned_box, axis_renaming, box_surface_area, sample_box_surfaces
from structedit.delta import ShapeDelta, apply_delta
from structedit.matching import match_children
from structedit.quaternion import quat_to_matrix
from structedit.shape import Shape

from segmentation.point_io import PointCloud, concatenate
from segmentation.subset import canonical_order, canonical_subset

# What the summary counts as moved / scaled (the points always follow the exact map): a decoded
# delta is never exactly the identity, so changes below these are reported as "kept as is".
MOVE_TOLERANCE = 0.01  # centre shift in unit-sphere units (1% of the shape's radius)
ROTATE_TOLERANCE = np.radians(2.0)  # rotation angle
SCALE_TOLERANCE = 0.02  # relative size change along any box axis
RESAMPLE_SURFACE = 2.0  # a grown part gets at most this many times the input's density x its box area in points
NEIGHBOURS = 10  # new points of a grown part lie between a point and one of this many nearest
CANDIDATES = 4  # ... the best of this many candidates (4 and 10: spacing 0.93-1.03x the input's on the tests' chair)
THIN_GRID = 0.8  # a shrunk part that keeps less than this share of its points is thinned on a grid
THIN_STEPS = 3  # bisections of the cell size of the grid that thins a shrunk part (to a factor of 1.19)
SPACING_QUERIES = 20_000  # the spacing of a larger cloud is the median over this many of its points (1M: 0.9 s, not 13)
MIN_SIZE = 1e-9  # box extents below this are treated as flat: no scaling along that axis
_TAG = -(10 ** 12)  # temporary node ids that mark source nodes while a delta is applied


@dataclass
class EditSummary:
    """What one edit did to the cloud. Parts are leaves (the nodes points belong to):
    kept = source leaves still present (moved and scaled are among them: centre shifted by more
    than ``MOVE_TOLERANCE`` or turned by more than ``ROTATE_TOLERANCE``; a size changed by more
    than ``SCALE_TOLERANCE``, in the unit-sphere frame), deleted = the others,
    added = edited leaves that no source node became, copied = those of them filled from a real
    part (the others are sampled on their box). Points: in = input, kept = carried over, moved =
    carried over by a non-identity map, deleted = dropped (with their part, or thinned out of a
    shrunk part), added = new (``is_new``), sampled = the new points on box surfaces, out = total.
    Added parts are the edited leaves that receive no input points: the new parts (a source inner node
    whose children were all deleted goes with them, ``apply_delta_tracked``).
    """

    parts_kept: int
    parts_moved: int
    parts_scaled: int
    parts_deleted: int
    parts_added: int
    parts_copied: int
    points_in: int
    points_kept: int
    points_moved: int
    points_deleted: int
    points_added: int
    points_sampled: int
    points_out: int

    def to_dict(self) -> dict:
        return asdict(self)


def apply_delta_tracked(source: Shape, delta: ShapeDelta) -> tuple[Shape, dict[int, int]]:
    """``apply_delta`` plus the node map {source pre-order index: edited pre-order index} of every
    source node that is still in the edited tree. An inner node of the source that the delta emptied
    (a leg base whose legs were all deleted) is removed with them: it has no geometry of its own.
    Neither input is modified."""
    tagged = source.copy()
    for i, part in enumerate(tagged.parts()):
        part.id = _TAG - i
    edited = apply_delta(tagged, delta)
    inner = {_TAG - i for i, p in enumerate(source.parts()) if p.children}  # tags of the source's inner nodes
    _prune_emptied(edited.root, inner)
    source_ids = [p.id for p in source.parts()]
    node_map = {}
    for j, part in enumerate(edited.parts()):
        i = _TAG - part.id
        if part.id <= _TAG and 0 <= i < len(source_ids):
            node_map[i] = j
            part.id = source_ids[i]
    return edited, node_map


def _prune_emptied(part, inner: set[int]) -> bool:
    """Remove, bottom-up, the children of ``part`` that were inner nodes of the source (tags ``inner``)
    and have no children left; True when ``part`` itself stays."""
    part.children = [c for c in part.children if _prune_emptied(c, inner)]
    return bool(part.children) or part.id not in inner


def match_nodes(source: Shape, edited: Shape) -> dict[int, int]:
    """The node map of an edited shape without its delta: roots matched, then children recursively
    by label and box distance (``match_children``, as ``compute_delta`` does)."""
    if source.root.label != edited.root.label:
        raise ValueError(f"cannot match shapes with different roots ({source.root.label} vs {edited.root.label})")
    s_index = {id(p): i for i, p in enumerate(source.parts())}
    e_index = {id(p): j for j, p in enumerate(edited.parts())}
    node_map = {}
    stack = [(source.root, edited.root)]
    while stack:
        s, e = stack.pop()
        node_map[s_index[id(s)]] = e_index[id(e)]
        stack.extend((s.children[a], e.children[b]) for a, b in match_children(s, e))
    return node_map


def box_maps(source_boxes: np.ndarray, edited_boxes: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The affine maps taking each source box onto its edited box, and their normal maps.

    source_boxes, edited_boxes: (M, 10) -> A (M, 3, 3), b (M, 3) with ``p' = A p + b``, and
    N (M, 3, 3) = inverse transpose of A (for normals).
    """
    rs = quat_to_matrix(source_boxes[:, 6:10])  # (M, 3, 3), columns = box axes
    re = quat_to_matrix(edited_boxes[:, 6:10])
    s_src, s_edit = source_boxes[:, 3:6], edited_boxes[:, 3:6]
    flat = s_src < MIN_SIZE
    k = np.where(flat, 1.0, s_edit / np.where(flat, 1.0, s_src))  # (M, 3) per-axis scale
    a = re @ (k[:, :, None] * rs.transpose(0, 2, 1))
    n = re @ ((1.0 / np.maximum(k, MIN_SIZE))[:, :, None] * rs.transpose(0, 2, 1))
    b = edited_boxes[:, :3] - (a @ source_boxes[:, :3, None])[..., 0]
    return a, b, n


def surface_density(points: np.ndarray, spacing: float | None = None) -> float:
    """Points per unit area of a uniform random surface sample whose ``point_spacing`` is that of
    ``points`` (``spacing``, when known): for a Poisson process of density rho the median
    nearest-neighbour distance is ``sqrt(ln 2 / (pi rho))``. points (N, 3), N >= 2."""
    spacing = point_spacing(points) if spacing is None else spacing
    return float(np.log(2) / (np.pi * max(spacing, MIN_SIZE) ** 2))


def point_spacing(points: np.ndarray) -> float:
    """The median distance of a point to its nearest other point, over the distinct points (a cloud
    written twice has the spacing of the cloud; 0 with fewer than two); of a cloud of more than
    ``SPACING_QUERIES`` points, the median over a seeded subset of that many of them, taken in their
    canonical order (each still against all the others). points (N, 3)."""
    from scipy.spatial import cKDTree

    queries = points[canonical_subset(points, SPACING_QUERIES, 0)]
    nearest = cKDTree(points).query(queries, 2)[0][:, 1]
    if nearest.all():
        return float(np.median(nearest))
    distinct = np.unique(points, axis=0)
    return point_spacing(distinct) if len(distinct) > 1 else 0.0


@dataclass
class PartDonor:
    """A segmented cloud whose parts added parts may copy. cloud : in the unit frame of ``shape``;
    point_part : (N,) pre-order node of ``shape`` of every point; density : its points per unit
    area (default ``surface_density``)."""

    cloud: PointCloud
    point_part: np.ndarray
    shape: Shape
    density: float | None = None

    def __post_init__(self):
        self.point_part = np.asarray(self.point_part, dtype=np.int64)
        self.owners = set(np.unique(self.point_part).tolist())  # the nodes that own points
        if self.density is None:
            self.density = surface_density(self.cloud.points)


def backproject(cloud: PointCloud, point_part: np.ndarray, source: Shape, edited: Shape,
                node_map: dict[int, int], density: float | None = None, seed: int = 0,
                max_new_points: int | None = None, donors: Sequence[PartDonor] = (),
                resample: bool = True) -> tuple[PointCloud, EditSummary]:
    """The edited cloud and a summary (see the module docstring).

    cloud : N points in the frame of ``source``; point_part : (N,) int, pre-order source node of
    each point; node_map : {source node index: edited node index}; density : the input's points
    per unit area (default: ``surface_density``); seed : for the new points;
    max_new_points : at most this many new points in all (default 4 N; more are thinned evenly,
    with a warning: a guard against degenerate decoded boxes); donors : other clouds whose parts
    added parts may copy (after the input's own); resample : keep the density of scaled parts
    (False: their points only follow the box map).
    """
    src_parts, edit_parts = source.parts(), edited.parts()
    point_part = np.asarray(point_part, dtype=np.int64)
    if point_part.shape != (len(cloud),):
        raise ValueError(f"point_part must have one entry per point ({len(cloud)}), got shape {point_part.shape}")
    if len(cloud) and (point_part.min() < 0 or point_part.max() >= len(src_parts)):
        raise ValueError(f"point_part holds node indices outside 0..{len(src_parts) - 1}")
    bad = [(i, j) for i, j in node_map.items() if not (0 <= i < len(src_parts) and 0 <= j < len(edit_parts))]
    if bad:
        raise ValueError(f"node_map entries {bad[:3]} are outside the source or edited tree")
    rng = np.random.default_rng(seed)
    if density is None:
        density = surface_density(cloud.points) if len(cloud) > 1 else 0.0
    cloud = _without_part(cloud)

    # 1. one affine map per surviving source node
    survivors = np.array(sorted(node_map), dtype=np.int64)
    target = np.full(len(src_parts), -1, dtype=np.int64)
    target[survivors] = [node_map[i] for i in survivors]
    src_boxes = np.stack([p.box for p in src_parts])
    edit_boxes = np.stack([p.box for p in edit_parts])
    a = np.tile(np.eye(3), (len(src_parts), 1, 1))
    b = np.zeros((len(src_parts), 3))
    nmat = a.copy()
    if len(survivors):
        a[survivors], b[survivors], nmat[survivors] = box_maps(src_boxes[survivors], edit_boxes[target[survivors]])
    moved, scaled = _changed_nodes(src_boxes, edit_boxes, target)

    # 2. carry over the points of surviving nodes, drop the others
    keep = target[point_part] >= 0
    owner = point_part[keep]
    kept = _mapped(cloud.subset(keep), owner, a, b, nmat)
    kept.properties["part"] = target[owner].astype(np.int32)
    kept.properties["is_new"] = np.zeros(len(kept), dtype=np.uint8)
    point_moved = (moved | scaled)[owner]

    # 3. resample the kept leaves whose area changed, copy or sample the empty leaves
    pieces, budget = [kept], 4 * len(cloud) if max_new_points is None else max_new_points
    if resample:
        pieces = _resample_scaled(kept, owner, src_boxes, edit_boxes, target, density, rng)
    filled = set(target[owner].tolist())
    empty = [j for j, p in enumerate(edit_parts) if p.is_leaf and j not in filled]
    library = [PartDonor(cloud, point_part, source, density), *donors]
    copies, sampled = [], []
    for j in empty:
        model = _find_model(library, edited, j)
        if model is None:
            sampled.append(j)
        else:
            copies.append(_copy_part(model, edit_boxes[j], j, density, cloud, kept, rng))
    fallback = _sample_parts(edit_boxes, sampled, density, seed, cloud, kept, budget)
    out = _cap_new(concatenate(pieces + copies + ([fallback] if fallback is not None else [])), budget, rng)

    src_leaves = np.array([i for i, p in enumerate(src_parts) if p.is_leaf])
    carried = out.properties["is_new"] == 0
    new_sampled = np.isin(out.properties["part"], sampled) & ~carried
    summary = EditSummary(
        parts_kept=int((target[src_leaves] >= 0).sum()),
        parts_moved=int(moved[src_leaves].sum()),
        parts_scaled=int(scaled[src_leaves].sum()),
        parts_deleted=int((target[src_leaves] < 0).sum()),
        parts_added=len(empty), parts_copied=len(copies),
        points_in=len(cloud), points_kept=int(carried.sum()), points_moved=int(point_moved.sum()),
        points_deleted=len(cloud) - int(carried.sum()), points_added=int((~carried).sum()),
        points_sampled=int(new_sampled.sum()), points_out=len(out),
    )
    return out, summary


def _without_part(cloud: PointCloud) -> PointCloud:
    """The cloud without a ``part`` / ``is_new`` property (the output's own)."""
    if not {"part", "is_new"} & set(cloud.properties):
        return cloud
    out = cloud.subset(np.arange(len(cloud)))
    out.properties.pop("part", None)
    out.properties.pop("is_new", None)
    return out


def _mapped(cloud: PointCloud, owner: np.ndarray, a: np.ndarray, b: np.ndarray, nmat: np.ndarray) -> PointCloud:
    """The cloud with every point mapped by its node's affine map. owner (n,) node of each point;
    per node a (S, 3, 3), b (S, 3), nmat (S, 3, 3)."""
    points = np.empty_like(cloud.points, dtype=np.float64)
    normals = None if cloud.normals is None else np.empty_like(cloud.normals, dtype=np.float64)
    order = np.argsort(owner, kind="stable")
    nodes, starts = np.unique(owner[order], return_index=True)
    for node, mine in zip(nodes, np.split(order, starts[1:])):
        points[mine] = cloud.points[mine] @ a[node].T + b[node]
        if normals is not None:
            normals[mine] = cloud.normals[mine] @ nmat[node].T
    return cloud.with_points(points, None if normals is None else _unit(normals))


def _resample_scaled(kept: PointCloud, owner: np.ndarray, src_boxes: np.ndarray, edit_boxes: np.ndarray,
                     target: np.ndarray, density: float, rng: np.random.Generator) -> list[PointCloud]:
    """``kept`` split into its unchanged points and, per source node whose box area changed by
    more than ``SCALE_TOLERANCE``, that node's points resampled to count x area ratio, at most
    ``RESAMPLE_SURFACE`` x the input's ``density`` x the new box's area (a part of repeated points
    in a near-flat box would otherwise grow by the huge ratio of its areas)."""
    src_area = box_surface_area(src_boxes)
    edit_area = np.zeros(len(src_boxes))
    alive = target >= 0
    edit_area[alive] = box_surface_area(edit_boxes[target[alive]])
    ratio = np.where(src_area > 0, edit_area / np.maximum(src_area, MIN_SIZE), 1.0)
    changed = alive & (np.abs(ratio - 1) > SCALE_TOLERANCE)
    if not changed[owner].any():
        return [kept]
    pieces = [kept.subset(~changed[owner])]
    for i in np.flatnonzero(changed):
        mine = np.flatnonzero(owner == i)
        if len(mine):
            surface = int(round(RESAMPLE_SURFACE * density * edit_area[i]))
            pieces.append(_resampled(kept.subset(mine), int(round(min(len(mine) * ratio[i], max(len(mine), surface)))),
                                     rng))
    return pieces


def _resampled(part: PointCloud, count: int, rng: np.random.Generator) -> PointCloud:
    """``count`` points of one part: an even subset if it has more (``_thinned``), else all of them plus new points
    (module docstring), with ``is_new = 1``. Each new point is the best of ``CANDIDATES`` random
    points on segments from a random point to one of its ``NEIGHBOURS`` nearest: the one farthest
    from the part's points (Mitchell's best candidate), so that new points fill the gaps of a
    stretched part and the spacing stays the input's. The part is taken in its points' canonical
    order, so the draws do not depend on the order of the input file."""
    part = part.subset(canonical_order(part.points))
    if count <= len(part):
        return part.subset(_thinned(part.points, count, rng))
    if len(part) < 2:
        return part
    from scipy.spatial import cKDTree

    extra, k = count - len(part), min(NEIGHBOURS, len(part) - 1)
    tree = cKDTree(part.points)
    first = rng.integers(len(part), size=(extra, CANDIDATES))
    starts, where = np.unique(first, return_inverse=True)
    near = tree.query(part.points[starts], k + 1)[1]  # (S, k + 1) of the start points; the first is the point itself
    second = near[where.reshape(first.shape), rng.integers(1, k + 1, size=(extra, CANDIDATES))]
    t = rng.random((extra, CANDIDATES, 1))
    candidates = (1 - t) * part.points[first] + t * part.points[second]  # (extra, C, 3)
    best = tree.query(candidates.reshape(-1, 3))[0].reshape(extra, CANDIDATES).argmax(axis=1)
    pick = np.arange(extra)
    first, second, t = first[pick, best], second[pick, best], t[pick, best]
    normals = None if part.normals is None else _unit((1 - t) * part.normals[first] + t * part.normals[second])
    new = part.subset(first).with_points(candidates[pick, best], normals)
    new.properties["is_new"] = np.ones(extra, dtype=np.uint8)
    return concatenate([part, new])


def leaf_samples(library: Sequence[PartDonor], samples: Sequence[dict[int, np.ndarray]], edited: Shape,
                 node_map: dict[int, int]) -> dict[int, np.ndarray]:
    """{edited leaf: (k, 3) box-local samples of the points ``backproject`` gives it}, for the
    contact step (``structedit.contact.hold_contacts``): a kept leaf's are its source leaf's, an
    added leaf's its model's (``_find_model``). library : the input as a ``PartDonor`` first, then
    the other donors; samples : per donor, ``structedit.contact.part_samples`` of its cloud. A leaf
    that will be sampled on its box has none."""
    origin = {e: s for s, e in node_map.items()}
    out = {}
    for j, part in enumerate(edited.parts()):
        if not part.is_leaf:
            continue
        if origin.get(j) in samples[0]:  # a kept leaf that owns points
            out[j] = samples[0][origin[j]]
            continue
        model = _find_model(library, edited, j)
        if model is not None:  # its model's samples, their axes renamed as _copy_part maps them
            donor, node = model
            renaming = axis_renaming(part.box, donor.shape.parts()[node].box)
            out[j] = samples[next(k for k, d in enumerate(library) if d is donor)][node] @ renaming.T
    return out


def _thinned(points: np.ndarray, count: int, rng: np.random.Generator) -> np.ndarray:
    """Sorted indices of ``count`` of ``points`` (n, 3) spread over the part as evenly as it allows:
    one random point per cell of the coarsest grid with at least ``count`` occupied cells, then a
    random subset of those. The cell size is found by ``THIN_STEPS`` bisections of its log between
    a quarter of and the size that would split the surface of the points' bounding box into
    ``count`` cells. A random subset of all points would leave holes and lose the few points of a
    thin end, where parts touch. A part that keeps more than ``THIN_GRID`` of its points loses a
    random subset (the grid would cost more than it helps)."""
    if count > THIN_GRID * len(points):
        return np.sort(rng.choice(len(points), count, replace=False))
    order = rng.permutation(len(points))
    shuffled = points[order] - points.min(axis=0)
    a, b, c = shuffled.max(axis=0) + MIN_SIZE
    high = 0.5 * np.log(2 * (a * b + b * c + c * a) / max(count, 1))
    low = high - np.log(4.0)
    first = np.arange(len(points))
    for _ in range(THIN_STEPS):
        size = np.exp((low + high) / 2)
        cells = np.floor(shuffled / size).astype(np.int64)  # (n, 3), >= 0
        side = cells.max() + 1
        occupied = np.unique((cells[:, 0] * side + cells[:, 1]) * side + cells[:, 2], return_index=True)[1]
        if len(occupied) >= count:
            low, first = np.log(size), occupied
        else:
            high = np.log(size)
    return np.sort(rng.choice(order[first], count, replace=False))


def _find_model(library: Sequence[PartDonor], edited: Shape, leaf: int) -> tuple[PartDonor, int] | None:
    """The donor part an added leaf copies: same label path first (the input before the other
    donors), then the same local label; among candidates, the nearest in box size (sizes sorted: a
    box may name its axes in any order); only parts that own points. (donor, its node) or None."""
    path, part = list(edited.walk())[leaf]
    for same in (lambda p, q: p == q, lambda p, q: p.rsplit("/", 1)[-1] == q.rsplit("/", 1)[-1]):
        for donor in library:
            nodes = [i for i, (p, node) in enumerate(donor.shape.walk())
                     if node.is_leaf and i in donor.owners and same(p, path)]
            if nodes:
                sizes = np.sort(np.stack([donor.shape.parts()[i].size for i in nodes]), axis=1)
                return donor, nodes[int(np.abs(sizes - np.sort(part.size)).sum(axis=1).argmin())]
    return None


def _copy_part(model: tuple[PartDonor, int], box: np.ndarray, node: int, density: float, like: PointCloud,
               kept: PointCloud, rng: np.random.Generator) -> PointCloud:
    """The points of a donor part mapped into ``box`` (10,; its axes renamed after the donor box's,
    ``aligned_box``) and resampled to as many points as it has, times the box area ratio, times
    ``density`` / the donor's density (at most ``RESAMPLE_SURFACE`` x ``density`` x the box's area:
    a donor box near flat has a huge ratio), in the layout of ``like`` (its properties, as its
    dtypes; the donor's colours, or those of the nearest kept part when the donor has none)."""
    donor, i = model
    part = donor.cloud.subset(donor.point_part == i)
    box = aligned_box(box, donor.shape.parts()[i].box)
    a, b, n = box_maps(donor.shape.parts()[i].box[None], box[None])
    part = _mapped(part, np.zeros(len(part), dtype=np.int64), a, b, n)
    near = _nearest_kept(kept, box[:3])
    props = {k: part.properties[k].astype(v.dtype) if k in part.properties and part.properties[k].shape[1:] == v.shape[1:]
             else _nearest_properties(kept, near, k, v, len(part)) for k, v in like.properties.items()}
    colors = None
    if like.colors is not None:
        colors = part.colors if part.colors is not None else np.tile(_nearest_part_color(kept, near), (len(part), 1))
    normals = None
    if like.normals is not None:
        normals = part.normals if part.normals is not None else _box_face_normals(np.repeat(box[None], len(part), 0),
                                                                                   part.points)
    props["part"] = np.full(len(part), node, dtype=np.int32)
    props["is_new"] = np.ones(len(part), dtype=np.uint8)
    part = PointCloud(part.points, normals, colors, props, like.format)
    area = box_surface_area(box[None])[0]
    area_ratio = area / max(box_surface_area(donor.shape.parts()[i].box[None])[0], MIN_SIZE)
    count = len(part) * area_ratio * density / max(donor.density, MIN_SIZE)
    return _resampled(part, max(1, int(round(min(count, RESAMPLE_SURFACE * density * area)))), rng)


def _cap_new(cloud: PointCloud, cap: int, rng: np.random.Generator) -> PointCloud:
    """``cloud`` with its new points thinned evenly to ``cap`` (with a warning) if it has more."""
    new = np.flatnonzero(cloud.properties["is_new"] == 1)
    if len(new) <= cap:
        return cloud
    warnings.warn(f"the edit would add {len(new)} points; thinned to {cap}", stacklevel=3)
    drop = rng.choice(new, len(new) - cap, replace=False)
    keep = np.ones(len(cloud), dtype=bool)
    keep[drop] = False
    return cloud.subset(keep)


def _changed_nodes(src_boxes: np.ndarray, edit_boxes: np.ndarray, target: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(S,) bool masks of surviving source nodes whose box moved (shift or rotation) / was scaled
    beyond the tolerances."""
    alive = target >= 0
    moved = np.zeros(len(target), dtype=bool)
    scaled = np.zeros(len(target), dtype=bool)
    s, e = src_boxes[alive], edit_boxes[target[alive]]
    shift = np.linalg.norm(e[:, :3] - s[:, :3], axis=1)
    angle = 2 * np.arccos(np.clip(np.abs((s[:, 6:] * e[:, 6:]).sum(1)), 0, 1))
    moved[alive] = (shift > MOVE_TOLERANCE) | (angle > ROTATE_TOLERANCE)
    ratio = np.abs(e[:, 3:6] - s[:, 3:6]) / np.maximum(s[:, 3:6], MIN_SIZE)
    scaled[alive] = (ratio > SCALE_TOLERANCE).any(axis=1)
    return moved, scaled


def _sample_parts(boxes: np.ndarray, nodes: list[int], density: float, seed: int, like: PointCloud,
                  kept: PointCloud, cap: int) -> PointCloud | None:
    """Points on the surfaces of ``boxes[nodes]`` (``round(area * density)`` each, at most ``cap``
    in all) in the layout of ``like``: face normals, the colour of the nearest kept part (``kept``:
    the carried points with their ``part``), the other properties of the kept point nearest to each
    box's centre (``_nearest_properties``)."""
    counts = np.rint(box_surface_area(boxes[nodes].reshape(-1, 10)) * density).astype(int)
    if counts.sum() > cap:
        warnings.warn(f"the added parts would get {counts.sum()} points; thinned to {cap}", stacklevel=3)
        counts = np.floor(counts * (cap / counts.sum())).astype(int)
    chunks = [(j, *sample_box_surfaces(boxes[j][None], int(c), seed + 7919 * j)) for j, c in zip(nodes, counts) if c > 0]
    if not chunks:
        return None
    points = np.concatenate([p for _, p, _ in chunks])
    node = np.concatenate([np.full(len(p), j) for j, p, _ in chunks])
    normals = _box_face_normals(boxes[node], points) if like.normals is not None else None
    near = {j: _nearest_kept(kept, boxes[j, :3]) for j, _, _ in chunks}
    colors = None
    if like.colors is not None:
        colors = np.concatenate([np.tile(_nearest_part_color(kept, near[j]), (len(p), 1)) for j, p, _ in chunks])
    props = {k: np.concatenate([_nearest_properties(kept, near[j], k, v, len(p)) for j, p, _ in chunks])
             for k, v in like.properties.items()}
    props["part"] = node.astype(np.int32)
    props["is_new"] = np.ones(len(points), dtype=np.uint8)
    return PointCloud(points, normals, colors, props, like.format)


def _nearest_kept(kept: PointCloud, point: np.ndarray) -> int | None:
    """Index of the kept point nearest to ``point`` (3,); None if no point is kept."""
    return int(np.linalg.norm(kept.points - point, axis=1).argmin()) if len(kept) else None


def _nearest_part_color(kept: PointCloud, nearest: int | None) -> np.ndarray:
    """(3,) uint8 mean colour of the kept part of the point ``nearest`` (``_nearest_kept``; grey if None)."""
    if nearest is None:
        return np.full(3, 128, dtype=np.uint8)
    mine = kept.properties["part"] == kept.properties["part"][nearest]
    return np.rint(kept.colors[mine].mean(axis=0)).astype(np.uint8)


def _nearest_properties(kept: PointCloud, nearest: int | None, name: str, like: np.ndarray, count: int) -> np.ndarray:
    """``count`` copies of property ``name``'s value at the kept point ``nearest`` (``_nearest_kept``: an
    alpha, an intensity, a label; a new point looks like its neighbourhood), in the layout of ``like``
    (the input's column); zeros where no point is kept or the kept points lack it."""
    values = kept.properties.get(name)
    if nearest is None or values is None or values.shape[1:] != like.shape[1:]:
        return np.zeros((count,) + like.shape[1:], dtype=like.dtype)
    return np.repeat(values[nearest:nearest + 1].astype(like.dtype), count, axis=0)


def _box_face_normals(boxes: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Outward normal of the face of each box a surface point lies on. boxes (n, 10), points (n, 3)."""
    rot = quat_to_matrix(boxes[:, 6:10])  # (n, 3, 3)
    local = np.einsum("nji,nj->ni", rot, points - boxes[:, :3])  # R^T (p - c)
    half = boxes[:, 3:6] / 2
    closeness = np.where(half > MIN_SIZE, np.abs(local) / np.maximum(half, MIN_SIZE), np.inf)
    axis = closeness.argmax(axis=1)
    sign = np.where(local[np.arange(len(points)), axis] < 0, -1.0, 1.0)
    return rot[np.arange(len(points)), :, axis] * sign[:, None]


def _unit(v: np.ndarray) -> np.ndarray:
    norm = np.linalg.norm(v, axis=1, keepdims=True)
    return np.where(norm > 0, v / np.where(norm > 0, norm, 1), v)


def nearest_leaf(shape: Shape, points: np.ndarray, chunk: int = 65536) -> np.ndarray:
    """Pre-order index of the leaf whose box surface is nearest to each point. points (N, 3) -> (N,).

    The fallback labels of a cloud on which the segmenter labelled no point.
    """
    parts = shape.parts()
    leaves = np.array([i for i, p in enumerate(parts) if p.is_leaf])
    boxes = np.stack([parts[i].box for i in leaves])  # (L, 10)
    rot = quat_to_matrix(boxes[:, 6:10])  # (L, 3, 3)
    half = boxes[:, 3:6] / 2
    out = np.empty(len(points), dtype=np.int64)
    for start in range(0, len(points), chunk):
        p = np.asarray(points[start:start + chunk], dtype=np.float64)
        local = np.einsum("lji,nlj->nli", rot, p[:, None, :] - boxes[None, :, :3])  # (n, L, 3)
        q = np.abs(local) - half
        outside = np.linalg.norm(np.maximum(q, 0), axis=2)
        distance = np.where(outside > 0, outside, -q.max(axis=2))  # (n, L) to the surface
        out[start:start + chunk] = leaves[distance.argmin(axis=1)]
    return out
