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
- every edited leaf that receives no points (the added parts) is sampled uniformly on its box
  surface at the density of the input: points per unit box area of the source nodes that own
  points. New points get their box face normal, the mean input colour, zeros for the other
  properties, and ``is_new = 1``.

The output cloud carries two extra properties: ``edit_part`` (pre-order index into
``edited.parts()`` of each point's node) and ``is_new`` (1 for sampled points).
"""
from __future__ import annotations

import warnings
from dataclasses import asdict, dataclass

import numpy as np

from structedit.box import box_surface_area, sample_box_surfaces
from structedit.delta import ShapeDelta, apply_delta
from structedit.matching import match_children
from structedit.quaternion import quat_to_matrix
from structedit.shape import Shape

from segmentation.point_io import PointCloud, concatenate

# What the summary counts as moved / scaled (the points always follow the exact map): a decoded
# delta is never exactly the identity, so changes below these are reported as "kept as is".
MOVE_TOLERANCE = 0.01  # centre shift in unit-sphere units (1% of the shape's radius)
ROTATE_TOLERANCE = np.radians(2.0)  # rotation angle
SCALE_TOLERANCE = 0.02  # relative size change along any box axis
MIN_SIZE = 1e-9  # box extents below this are treated as flat: no scaling along that axis
_TAG = -(10 ** 12)  # temporary node ids that mark source nodes while a delta is applied


@dataclass
class EditSummary:
    """What one edit did to the cloud. Parts are leaves (the nodes points belong to):
    kept = source leaves still present (moved and scaled are among them: centre shifted by more
    than ``MOVE_TOLERANCE`` or turned by more than ``ROTATE_TOLERANCE``; a size changed by more
    than ``SCALE_TOLERANCE``, in the unit-sphere frame), deleted = the others,
    added = edited leaves that no source node became. Points: in = input, kept = carried over,
    moved = carried over by a non-identity map, deleted = dropped, added = sampled, out = total.
    Added parts are the edited leaves sampled anew: the new parts, and also a kept inner node whose
    children were all deleted (it is a leaf of the edited shape, so its box is part of its surface).
    """

    parts_kept: int
    parts_moved: int
    parts_scaled: int
    parts_deleted: int
    parts_added: int
    points_in: int
    points_kept: int
    points_moved: int
    points_deleted: int
    points_added: int
    points_out: int

    def to_dict(self) -> dict:
        return asdict(self)


def apply_delta_tracked(source: Shape, delta: ShapeDelta) -> tuple[Shape, dict[int, int]]:
    """``apply_delta`` plus the node map {source pre-order index: edited pre-order index} of every
    source node that is still in the edited tree. Neither input is modified."""
    tagged = source.copy()
    for i, part in enumerate(tagged.parts()):
        part.id = _TAG - i
    edited = apply_delta(tagged, delta)
    source_ids = [p.id for p in source.parts()]
    node_map = {}
    for j, part in enumerate(edited.parts()):
        i = _TAG - part.id
        if part.id <= _TAG and 0 <= i < len(source_ids):
            node_map[i] = j
            part.id = source_ids[i]
    return edited, node_map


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


def cloud_density(point_part: np.ndarray, source: Shape) -> float:
    """Points per unit box surface area over the source nodes that own points."""
    boxes = np.stack([p.box for p in source.parts()])
    owners = np.unique(point_part)
    area = float(box_surface_area(boxes[owners]).sum())
    return len(point_part) / area if area > 0 else 0.0


def backproject(cloud: PointCloud, point_part: np.ndarray, source: Shape, edited: Shape,
                node_map: dict[int, int], density: float | None = None, seed: int = 0,
                max_new_points: int | None = None) -> tuple[PointCloud, EditSummary]:
    """The edited cloud and a summary (see the module docstring).

    cloud : N points in the frame of ``source``; point_part : (N,) int, pre-order source node of
    each point; node_map : {source node index: edited node index}; density : points per unit
    area for added parts (default: ``cloud_density``); seed : for sampling the added parts;
    max_new_points : at most this many sampled points in all (default 4 N; more are thinned evenly,
    with a warning: a guard against degenerate decoded boxes).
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
    kept = cloud.subset(keep)
    owner = point_part[keep]
    points = np.einsum("nij,nj->ni", a[owner], kept.points) + b[owner]
    normals = None
    if kept.normals is not None:
        normals = _unit(np.einsum("nij,nj->ni", nmat[owner], kept.normals))
    kept = kept.with_points(points, normals)
    kept.properties["edit_part"] = target[owner].astype(np.int32)
    kept.properties["is_new"] = np.zeros(len(kept), dtype=np.uint8)

    # 3. sample the edited leaves that received no points
    density = cloud_density(point_part, source) if density is None else density
    filled = set(target[owner].tolist())
    empty = [j for j, p in enumerate(edit_parts) if p.is_leaf and j not in filled]
    cap = 4 * len(cloud) if max_new_points is None else max_new_points
    new = _sample_parts(edit_boxes, empty, density, seed, kept, cap)
    out = kept if new is None else concatenate([kept, new])

    src_leaves = np.array([i for i, p in enumerate(src_parts) if p.is_leaf])
    point_moved = (moved | scaled)[owner]
    summary = EditSummary(
        parts_kept=int((target[src_leaves] >= 0).sum()),
        parts_moved=int(moved[src_leaves].sum()),
        parts_scaled=int(scaled[src_leaves].sum()),
        parts_deleted=int((target[src_leaves] < 0).sum()),
        parts_added=len(empty),
        points_in=len(cloud), points_kept=len(kept), points_moved=int(point_moved.sum()),
        points_deleted=len(cloud) - len(kept), points_added=len(out) - len(kept), points_out=len(out),
    )
    return out, summary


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


def _sample_parts(boxes: np.ndarray, nodes: list[int], density: float, seed: int,
                  like: PointCloud, cap: int) -> PointCloud | None:
    """Points on the surfaces of ``boxes[nodes]`` (``round(area * density)`` each, at most ``cap``
    in all) with the per-point fields of ``like``: face normals, its mean colour, zero properties."""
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
    colors = None
    if like.colors is not None:
        mean = like.colors.mean(axis=0) if len(like) else np.full(3, 128.0)
        colors = np.tile(np.rint(mean).astype(np.uint8), (len(points), 1))
    props = {k: np.zeros((len(points),) + v.shape[1:], dtype=v.dtype) for k, v in like.properties.items()}
    props["edit_part"] = node.astype(np.int32)
    props["is_new"] = np.ones(len(points), dtype=np.uint8)
    return PointCloud(points, normals, colors, props, like.format)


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

    Used to label the points left out when a large cloud is segmented from a subsample.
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
