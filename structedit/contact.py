"""Contacts between part boxes, and the step that keeps an edited shape in one piece.

An edit moves, scales, deletes and adds boxes one by one, so parts that touched can drift apart
(a top rail over its slats, a new arm beside the seat). ``hold_contacts`` repairs that after
``apply_delta``: it nudges the leaf boxes of the edited shape (a translation and a size change per
leaf, box orientations kept) by the smallest least-squares amounts that close the gaps

- between every pair of leaves that touched in the source (gap below ``tolerance``), and
- between every added leaf and the leaves it should attach to: the kept leaves its model touched
  (its model: the source leaf with the same label path, nearest in size; a new seat touches the
  legs the old seat stood on), or, where those are gone, the nearest edited leaf of their label;
  for a part with no model, the nearest leaf of another label among its parent's other
  descendants (a new slat attaches to the frame, never to its sibling slats; a stretcher to a
  leg); and
- bridges: every group of leaves those pairs leave apart from the body (the group with the most
  kept leaves) that holds an added leaf, or a kept leaf that touched something in the source
  (its neighbours were deleted), gets its one nearest pair to a leaf of another label outside
  it, nearest first, when that gap is under its reach (below), so a new arm reaches the seat or
  the back and legs whose stretchers were deleted still hold up the seat.

Afterwards, with ``samples``, the added leaves that touch no kept leaf, not even through other
added leaves, are dropped from the edit (``drop_parts``) as failed guesses and named in the
report (``dropped``): a part hanging in the air is what users see first in an edited cloud.
Kept parts are never dropped. ``on_the_floor`` (the pipeline's next step, not part of this one: the
synthetic benchmark's targets are each normalised to the unit sphere, so their floors differ) puts
an edit that hangs above the source's floor down on it: an edit that shortens the legs under a
kept top, or deletes a pedestal's feet, hung in the air.

Choices the issue leaves open:

- Where a pair touches, in points where there are points: with ``anchors`` (``contact_anchors``:
  the closest pair of points of two touching source parts, fixed in their boxes, so they move
  with them) a kept pair keeps its anchors as close as they were, and two parts whose boxes touch
  while their closest points are farther apart than the tolerance are not a touching pair (in
  points they did not touch: the bridges below join them if an edit leaves one alone); with ``samples`` (the part's
  extreme points along 26 directions and 48 random ones, ``part_samples``, of the points each
  edited leaf will get: its own, its model's, or a grid on its box faces) any other pair closes
  its nearest two samples to a quarter of the tolerance (two parts that touched in the source: to
  as close as their samples were there), so a part whose points fill only part of
  its box (scans) still ends up touching in points, not only in boxes. Without either (bare
  hierarchies: the synthetic E_t benchmark), boxes are closed to touching (gap 0), measured by
  alternating projections between the two solid boxes (exact for convex sets); overlaps are 0.
  ``contact_tolerance``: ``TOLERANCE``, or 2.5 point spacings for sparser clouds, the floating
  test of the benchmarks.
- Reach: a kept pair whose gap exceeds ``REACH`` is left open (parts that far apart were parted
  on purpose, or by a wrong edit that small moves cannot mend: moving the user's unchanged legs
  0.3 to meet a misplaced stretcher is worse than leaving it); pairs with an added leaf (guesses,
  cheap to move) and supports (``_supports``: a leaf on the floor and one off the floor that rose
  above it in the source, legs and the seat, not a stretcher: a seat hovering over its legs is
  not a chair) reach ``ADDED_REACH``.
- The problem is a hinge, solved by at most ``ROUNDS`` Gauss-Newton rounds: a pair joins when it
  is open and stays (anchors from the start), with its two points fixed in their boxes and its
  direction fixed from then on (samples: the nearest two at the start; a box pair: its closest
  points when it joins), so each round is linear and one settles it. Along the direction every
  pair closes to its target; across it box pairs may slide and point pairs only reluctantly
  (``LATERAL_WEIGHT``), so that a sideways edit moves the contact point rather than fighting the
  symmetry ties.
- Changes are penalised by their squared size: ``EDITED_COST`` for kept leaves the edit moved or
  resized (they carry the edit, which must not be undone), 1 for kept leaves it left as they were,
  ``ADDED_COST`` for added leaves (guesses). Leaves that stood on the floor (the lowest point of
  the source, along -y) keep their lowest point, so a raised seat stretches its legs instead of
  lifting them off the ground.
- Pairs of same-label leaves of equal size that mirror each other across a vertical plane normal
  to a horizontal axis of the root box are tied: their total translations are mirror images and
  their size changes equal, so symmetric parts stay symmetric.
- Orientations and inner boxes are left as the edit made them.
- A solution that would move or resize a leaf by more than ``MAX_CHANGE`` (half the diameter of
  the unit sphere the shapes fill) is not a repair: contacts that no small moves can all close (a
  badly segmented table, whose legs overlap its top) once stretched a leg to 5.6 and shrank its top
  to a sliver. The pairs of the leaves it moved that far are released (left open) and the problem
  solved again, up to ``RELEASES`` times; if that still fails, the step is declined and the boxes
  stay as the edit made them. (Declining at once, without releasing: at 0.6, 9.2% of the parts of
  the furniture-world tables' edits floated; at 1.0, 6.5%; with no limit, 1.5%.) Nor is a solution
  that makes a size more than ``MAX_GROWTH`` times larger (plus the tolerance) or smaller: the cheap
  added leaves used to close their gaps by growing (a new stretcher under a table top, 0.1 thick,
  became a panel 0.76 tall that rose through the top, its twin a sheet 0.001 thin). Such a leaf
  keeps its sizes (``FROZEN_COST``) and the problem is solved again; it may still move.
"""
from __future__ import annotations

from dataclasses import asdict, dataclass, field

import numpy as np

from .quaternion import quat_to_matrix
from .shape import Part, Shape

TOLERANCE = 0.04  # boxes closer than this touch (unit-sphere units: ~2.5 point spacings of a 10k-point chair)
PROJECTIONS = 16  # alternating-projection steps of a gap measurement
ROUNDS = 8  # Gauss-Newton rounds of the hinge problem, at most
SETTLED = 1e-3  # ... it is solved when no box parameter changes by more than this in a round
CONTACT_WEIGHT = 1e3  # weight of a contact row against a unit change of one box parameter
LATERAL_WEIGHT = 0.1  # ... relative weight of the rows that keep two held points from sliding apart sideways
TIE_WEIGHT = 1e2  # weight of a floor row
SYMMETRY_WEIGHT = 10.0  # weight of a symmetry row: symmetric parts stay so unless a contact needs otherwise
ADDED_COST = 0.25  # cost of changing an added leaf, relative to a kept leaf the edit left as it was
EDITED_COST = 25.0  # cost of changing a kept leaf that the edit moved or resized (it carries the edit)
EDITED_CHANGE = 0.01  # a kept leaf whose centre or sizes changed by more than this was edited
MIN_SIZE = 1e-3  # sizes are kept at least this large
SIZE_MATCH = 0.1  # relative size difference under which two same-label leaves can be mirror twins
REACH = 0.15  # contacts of kept parts farther apart than this are left open
ADDED_REACH = 0.3  # ... of added parts (guesses, cheap to move): a new leg 0.2 below the seat still reaches it
MAX_CHANGE = 1.0  # a solution that moves or resizes a leaf by more than this (half the unit sphere's diameter) ...
MAX_GROWTH = 2.0  # a solution that makes a leaf's size more than this many times larger (plus the tolerance) or
# smaller keeps that leaf's sizes as the edit made them and is solved again
FROZEN_COST = 1e12  # cost of a size change of such a leaf (a contact row weighs CONTACT_WEIGHT ** 2 = 1e6)
RELEASES = 2  # ... lets go of that leaf's pairs and is solved again, at most this many times, then is declined
CONTACT_SPACINGS = 2.5  # with points: parts touch when their points come within this many point spacings
SAMPLES = 48  # random points per part a contact is measured between (besides its extreme points)
AXIS_ALIGN = 0.95  # |cos| between a twin pair's offset and a root axis for the pair to be tied

_CUBE = np.stack(np.meshgrid(*[np.linspace(-0.5, 0.5, 5)] * 3, indexing="ij"), -1).reshape(-1, 3)
_FACE_GRID = _CUBE[np.abs(_CUBE).max(axis=1) == 0.5]  # (98, 3) box-local points on a box's faces (5 x 5 each)
_DIRECTIONS = np.array([d for d in np.ndindex(3, 3, 3) if d != (1, 1, 1)], dtype=np.float64) - 1  # (26, 3)


@dataclass
class ContactReport:
    """What ``hold_contacts`` did. contacts: attachment pairs; out_of_reach: those left alone
    because their gap exceeded ``REACH``; open_before / open_after: pairs whose gap exceeded half
    the tolerance before / after (the out-of-reach ones stay open); max_gap_before / after: the largest gap of an enforced
    pair; max_shift / mean_shift: centre displacement of the leaves (over all leaves);
    max_resize: the largest size change of a leaf along one axis (unit-sphere units); dropped: the
    label paths of the added parts dropped because they touched nothing kept after the step;
    released: pairs let go because closing them moved or resized a leaf by more than ``MAX_CHANGE``;
    frozen: leaves that kept their sizes because closing their pairs reshaped them (``MAX_GROWTH``);
    declined: even then the solution changed a leaf beyond a repair (pairs that no small moves
    can all close), so the boxes were left as the edit made them; lowered: how far the whole edit
    was moved down after the step to stand where the source stands (``on_the_floor``, set by the
    pipeline); node_map: {source pre-order index: pre-order index in the returned shape} (not in ``to_dict``)."""

    contacts: int = 0
    out_of_reach: int = 0
    open_before: int = 0
    open_after: int = 0
    max_gap_before: float = 0.0
    max_gap_after: float = 0.0
    max_shift: float = 0.0
    mean_shift: float = 0.0
    max_resize: float = 0.0
    dropped: list[str] = field(default_factory=list)
    released: int = 0
    frozen: int = 0
    declined: bool = False
    lowered: float = 0.0
    node_map: dict[int, int] = field(default_factory=dict, repr=False)

    def to_dict(self) -> dict:
        out = asdict(self)
        out.pop("node_map")
        return out


def box_gaps(boxes_a: np.ndarray, boxes_b: np.ndarray, steps: int = PROJECTIONS, rot_a: np.ndarray | None = None,
             rot_b: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Gaps between pairs of solid boxes and their closest points.

    boxes_a, boxes_b : (M, 10) -> gap (M,) (0 where they overlap), point_a (M, 3) on box a,
    point_b (M, 3) on box b; rot_a, rot_b : (M, 3, 3) their rotation matrices when known.
    Alternating projections from the centre of a, until they settle (to 1e-6), worked in the
    frame of box a (projecting onto a is then a clip).
    """
    rot_a = quat_to_matrix(boxes_a[:, 6:10]) if rot_a is None else rot_a
    rot_b = quat_to_matrix(boxes_b[:, 6:10]) if rot_b is None else rot_b
    half_a, half_b = boxes_a[:, 3:6] / 2, boxes_b[:, 3:6] / 2
    rel = np.einsum("mji,mjk->mik", rot_a, rot_b)  # (M, 3, 3): b's axes in a's frame
    offset = np.einsum("mji,mj->mi", rot_a, boxes_b[:, :3] - boxes_a[:, :3])  # b's centre in a's frame

    def onto_b(p):
        local = np.clip(np.einsum("mji,mj->mi", rel, p - offset), -half_b, half_b)
        return np.einsum("mij,mj->mi", rel, local) + offset

    p = np.zeros_like(offset)
    for _ in range(steps):
        p, before = np.clip(onto_b(p), -half_a, half_a), p
        if np.abs(p - before).max() < 1e-6:
            break
    q = onto_b(p)
    to_world = lambda x: np.einsum("mij,mj->mi", rot_a, x) + boxes_a[:, :3]  # noqa: E731
    return np.linalg.norm(q - p, axis=1), to_world(p), to_world(q)


def touching_pairs(shape: Shape, tolerance: float = TOLERANCE) -> tuple[list[tuple[int, int]], np.ndarray]:
    """Pairs (i < j) of leaves (pre-order indices) whose boxes are within ``tolerance``, and gaps."""
    parts = shape.parts()
    leaves = [i for i, p in enumerate(parts) if p.is_leaf]
    pairs = [(a, b) for k, a in enumerate(leaves) for b in leaves[k + 1:]]
    if not pairs:
        return [], np.zeros(0)
    boxes = np.stack([p.box for p in parts])
    i, j = np.array(pairs).T
    gap = box_gaps(boxes[i], boxes[j])[0]
    near = gap < tolerance
    return [pairs[k] for k in np.flatnonzero(near)], gap[near]


def attachment_pairs(source: Shape, edited: Shape, node_map: dict[int, int], tolerance: float = TOLERANCE,
                     source_pairs: list[tuple[int, int]] | None = None) -> list[tuple[int, int]]:
    """The leaf pairs (edited pre-order indices) that should touch after the edit (module
    docstring). source_pairs : ``touching_pairs(source, tolerance)[0]`` when already known."""
    src_parts, edit_parts = source.parts(), edited.parts()
    src_paths = [path for path, _ in source.walk()]
    edit_paths = [path for path, _ in edited.walk()]
    edit_leaves = [j for j, p in enumerate(edit_parts) if p.is_leaf]
    src_pairs = touching_pairs(source, tolerance)[0] if source_pairs is None else source_pairs
    wanted = set()
    for a, b in src_pairs:
        ea, eb = node_map.get(a), node_map.get(b)
        if ea is not None and eb is not None and edit_parts[ea].is_leaf and edit_parts[eb].is_leaf:
            wanted.add((min(ea, eb), max(ea, eb)))

    touched: dict[int, set[int]] = {}  # source leaf -> the source leaves it touches
    for a, b in src_pairs:
        touched.setdefault(a, set()).add(b)
        touched.setdefault(b, set()).add(a)
    kept = set(node_map.values())
    added = [j for j in edit_leaves if j not in kept or not src_parts[_inverse(node_map, j)].is_leaf]
    if len(edit_leaves) < 2:
        return sorted(wanted)
    slot = {j: s for s, j in enumerate(edit_leaves)}
    gap = _gap_matrix(np.stack([edit_parts[j].box for j in edit_leaves]))  # (L, L), inf on the diagonal
    descendants = _descendants(edited)
    parent = _parents(edited)
    for k in added:
        models = [i for i, p in enumerate(src_parts) if p.is_leaf and src_paths[i] == edit_paths[k]]
        others = [j for j in edit_leaves if j != k]
        strangers = [j for j in others if edit_paths[j] != edit_paths[k]]
        near = lambda j: gap[slot[k], slot[j]]  # noqa: E731
        targets = []
        if models:
            size = edit_parts[k].size
            model = min(models, key=lambda i: np.abs(np.sort(src_parts[i].size) - np.sort(size)).sum())
            for x in touched.get(model, ()):
                if node_map.get(x) in others:  # what its model touched, where it is still there
                    targets.append(node_map[x])
                    continue
                same = [j for j in others if edit_paths[j] == src_paths[x]]
                if same:  # else the nearest leaf of its label
                    targets.append(min(same, key=near))
        if not targets:  # no model, or nothing its model touched is left
            inside = [j for j in strangers if j in descendants.get(parent.get(k, 0), set())]
            targets = [min(inside, key=near)] if inside else []
        wanted.update((min(k, j), max(k, j)) for j in targets)
    connected = {node_map[a] for a in touched if a in node_map} | set(added)
    i, j = np.triu_indices(len(edit_leaves), 1)
    support = np.zeros_like(gap, dtype=bool)
    support[i, j] = support[j, i] = _supports(source, node_map, edit_leaves, i, j, tolerance)
    wanted |= _bridges(edit_leaves, edit_paths, gap, wanted, set(added), connected, support)
    return sorted(wanted)


def _bridges(leaves: list[int], paths: list[str], gap: np.ndarray, pairs: set[tuple[int, int]], added: set[int],
             connected: set[int], support: np.ndarray) -> set[tuple[int, int]]:
    """The pairs that join the groups ``pairs`` leave apart to the rest: the group with the most
    kept leaves is the body; every other group that holds an added leaf, or a kept leaf that
    touched something in the source (``connected``), gets its nearest pair (box gaps ``gap`` (L,
    L) over ``leaves``; a leaf outside the group, of another label) when it is within
    ``ADDED_REACH`` (a group with an added leaf, or a support pair: ``support`` (L, L),
    ``_supports``) or ``REACH``; nearest first, until none is left. A new arm whose bars only
    touch each other reaches the seat; a stretcher whose legs were deleted holds on to the next
    leg; legs whose stretchers were deleted reach up to the seat."""
    slot = {j: s for s, j in enumerate(leaves)}
    group = list(range(len(leaves)))

    def find(s):
        while group[s] != s:
            group[s] = group[group[s]]
            s = group[s]
        return s

    for a, b in pairs:
        group[find(slot[a])] = find(slot[b])
    label = np.array([paths[j] for j in leaves])
    strangers = label[:, None] != label[None, :]
    is_added = np.array([j in added for j in leaves])
    wants = np.array([j in connected for j in leaves])
    out = set()
    for _ in range(len(leaves)):
        root = np.array([find(s) for s in range(len(leaves))])
        body = max(set(root.tolist()), key=lambda r: ((root == r) & ~is_added).sum())
        best = None
        for r in set(root.tolist()) - {body}:
            inside = root == r
            if not wants[inside].any():  # kept parts that floated in the source too
                continue
            reach = np.where(is_added[inside].any() | support, ADDED_REACH, REACH)
            between = np.where(inside[:, None] & ~inside[None, :] & strangers & (gap < reach), gap, np.inf)
            a, b = np.unravel_index(between.argmin(), between.shape)
            if between[a, b] < np.inf and (best is None or between[a, b] < best[0]):
                best = (between[a, b], a, b)
        if best is None:
            break
        _, a, b = best
        out.add((min(leaves[a], leaves[b]), max(leaves[a], leaves[b])))
        group[find(a)] = find(b)
    return out


def _gap_matrix(boxes: np.ndarray) -> np.ndarray:
    """(L, L) box gaps between every two of ``boxes`` (L, 10); inf on the diagonal."""
    i, j = np.triu_indices(len(boxes), 1)
    out = np.full((len(boxes), len(boxes)), np.inf)
    if len(i):
        out[i, j] = out[j, i] = box_gaps(boxes[i], boxes[j])[0]
    return out


def mirror_twins(shape: Shape) -> list[tuple[int, int, np.ndarray]]:
    """Pairs of same-label leaves of equal size that mirror each other across a vertical plane
    normal to a horizontal axis of the root box (left-right or front-back; parts stacked along
    the up axis y, slats say, are not twins): (i, j, plane normal (3,))."""
    parts = shape.parts()
    paths = [path for path, _ in shape.walk()]
    axes = quat_to_matrix(shape.root.quat[None])[0].T  # (3, 3) rows = root axes
    leaves = [i for i, p in enumerate(parts) if p.is_leaf]
    twins = []
    for k, a in enumerate(leaves):
        for b in leaves[k + 1:]:
            if paths[a] != paths[b]:
                continue
            sa, sb = parts[a].size, parts[b].size
            if np.abs(sa - sb).max() > SIZE_MATCH * max(sa.max(), sb.max(), MIN_SIZE):
                continue
            offset = parts[a].center - parts[b].center
            length = np.linalg.norm(offset)
            if length < MIN_SIZE:
                continue
            align = np.abs(axes @ (offset / length))
            best = int(align.argmax())
            if align[best] > AXIS_ALIGN and abs(axes[best][1]) < 1 - AXIS_ALIGN:
                twins.append((a, b, axes[best]))
    return twins


def contact_tolerance(spacing: float) -> float:
    """The gap under which two parts of a cloud with this point spacing touch: ``TOLERANCE``, or
    ``CONTACT_SPACINGS`` spacings where the cloud is sparser."""
    return max(TOLERANCE, CONTACT_SPACINGS * spacing)


def contact_anchors(shape: Shape, points: np.ndarray, point_part: np.ndarray,
                    pairs: list[tuple[int, int]]) -> dict[tuple[int, int], tuple[np.ndarray, np.ndarray, float]]:
    """Where the points of touching parts meet: for each pair (i, j) of ``pairs`` (pre-order leaf
    indices of ``shape``) whose parts own points, the closest pair of points, each as box-local
    coordinates of its own box (in units of its sizes, [-0.5, 0.5]^3), and their distance.
    points (N, 3) in the frame of ``shape``; point_part (N,) pre-order node of each."""
    from scipy.spatial import cKDTree

    parts = shape.parts()
    order = np.argsort(point_part, kind="stable")
    starts = np.searchsorted(point_part[order], np.arange(len(parts) + 1))
    own = lambda k: points[order[starts[k]:starts[k + 1]]]  # noqa: E731
    trees, anchors = {}, {}
    for i, j in pairs:
        pi, pj = own(i), own(j)
        if not len(pi) or not len(pj):
            continue
        if i not in trees:
            trees[i] = cKDTree(pi)
        distance, nearest = trees[i].query(pj)
        k = int(distance.argmin())
        boxes = np.stack([parts[i].box, parts[j].box])
        local = _box_local(boxes, quat_to_matrix(boxes[:, 6:10]), np.stack([pi[nearest[k]], pj[k]]))
        anchors[(i, j)] = (local[0], local[1], float(distance[k]))
    return anchors


def part_samples(shape: Shape, points: np.ndarray, point_part: np.ndarray, count: int = SAMPLES,
                 seed: int = 0) -> dict[int, np.ndarray]:
    """The points a part's contacts are measured between: per leaf of ``shape`` that owns points,
    its extreme points along the 26 directions of its box's faces, edges and corners and
    ``count`` seeded random ones, as box-local coordinates ({pre-order index: (k, 3)}, in units
    of its sizes). points (N, 3) in the frame of ``shape``; point_part (N,) pre-order node of each."""
    parts = shape.parts()
    rng = np.random.default_rng(seed)
    out = {}
    order = np.argsort(point_part, kind="stable")
    starts = np.searchsorted(point_part[order], np.arange(len(parts) + 1))
    for i, part in enumerate(parts):
        mine = order[starts[i]:starts[i + 1]]
        if not part.is_leaf or not len(mine):
            continue
        box = part.box[None]
        local = _box_local(np.repeat(box, len(mine), 0), np.repeat(quat_to_matrix(box[:, 6:10]), len(mine), 0),
                           points[mine])
        extreme = (local @ _DIRECTIONS.T).argmax(axis=0)
        pick = np.unique(np.concatenate([extreme, rng.choice(len(mine), min(count, len(mine)), replace=False)]))
        out[i] = local[pick]
    return out


def hold_contacts(source: Shape, edited: Shape, node_map: dict[int, int], tolerance: float = TOLERANCE,
                  rounds: int = ROUNDS, source_pairs: list[tuple[int, int]] | None = None,
                  anchors: dict | None = None, samples: dict[int, np.ndarray] | None = None) -> tuple[Shape, ContactReport]:
    """A copy of ``edited`` whose leaf boxes are nudged so that the attachment pairs touch (module
    docstring), less the added parts that touch nothing kept after that, and a report (its
    ``node_map``: the node map of the returned shape). node_map : {source pre-order index: edited
    pre-order index} of the surviving source nodes (``pipeline.backproject.apply_delta_tracked``
    gives it); tolerance : the gap under which parts touch (``contact_tolerance`` of a cloud);
    source_pairs : ``touching_pairs(source, tolerance)[0]``, to compute it once for many edits of
    one source; anchors : ``contact_anchors`` of the source's points: a kept pair with an anchor
    keeps its two anchor points (which move with their boxes) as close as they were, instead of
    its boxes, and a pair whose anchors are farther apart than ``tolerance`` does not touch (an
    armrest whose box meets the back's while its points meet only its support's); samples : {edited leaf: (k, 3) box-local points} (``part_samples`` of the points
    each leaf will get): a pair without an anchor closes its nearest two samples to a quarter of
    the tolerance (a leaf without samples: points on its box's faces), instead of its boxes."""
    out = edited.copy()
    parts = out.parts()
    source_pairs = touching_pairs(source, tolerance)[0] if source_pairs is None else source_pairs
    if anchors:  # boxes that touch while their points stay apart do not touch
        source_pairs = [p for p in source_pairs if p not in anchors or anchors[p][2] <= tolerance]
        anchors = {p: a for p, a in anchors.items() if a[2] <= tolerance}
    pairs = attachment_pairs(source, edited, node_map, tolerance, source_pairs)
    report = ContactReport(contacts=len(pairs), node_map=dict(node_map))
    leaves = [j for j, p in enumerate(parts) if p.is_leaf]
    slot = {j: s for s, j in enumerate(leaves)}
    start = np.stack([parts[j].box for j in leaves])  # (L, 10)
    boxes = start.copy()
    rot = quat_to_matrix(start[:, 6:10])  # (L, 3, 3), fixed: orientations are kept
    cost = _change_costs(source, edited, node_map, leaves)
    local = None if samples is None else _sample_array(leaves, samples)  # (L, K, 3)
    if pairs:
        i, j = np.array([(slot[a], slot[b]) for a, b in pairs]).T
        witness, target = _witnesses(pairs, node_map, anchors or {})
        free = np.isnan(witness[:, 0, 0])
        if local is not None and free.any():  # pairs without an anchor: their nearest samples, held from the start
            _, ua, ub = _sample_gaps(boxes, rot, i[free], j[free], local)
            witness[free, 0], witness[free, 1], target[free] = ua, ub, tolerance / 4
            origin = {e: s for s, e in node_map.items()}
            touched = set(source_pairs)
            kept = free & np.array([tuple(sorted((origin.get(a, -1), origin.get(b, -1)))) in touched for a, b in pairs])
            if kept.any():  # two parts that touched in the source: as close as they were
                src = _source_boxes(source, node_map, leaves, boxes)
                target[kept] = _sample_gaps(src, quat_to_matrix(src[:, 6:10]), i[kept], j[kept], local)[0]
        use, frozen = np.ones(len(pairs), dtype=bool), np.zeros(len(leaves), dtype=bool)
        releases, first = 0, True
        while True:  # each pass freezes a leaf more or releases pairs (at most RELEASES times), so it ends
            trial = ContactReport()
            boxes = _solve_contacts(source, edited, node_map, leaves, start.copy(), rot, cost, frozen, i[use], j[use],
                                    witness[use], target[use], ~free[use], tolerance, rounds, trial)
            if first:
                report.open_before, report.max_gap_before, first = trial.open_before, trial.max_gap_before, False
            report.out_of_reach, report.open_after, report.max_gap_after = trial.out_of_reach, trial.open_after, trial.max_gap_after
            wild, reshaped = _beyond_repair(start, boxes, tolerance)  # (L,) each
            if (reshaped & ~frozen).any():  # keep their sizes and solve again
                frozen |= reshaped
                continue
            if not wild.any() or releases == RELEASES:
                break
            releases += 1
            use &= ~(wild[i] | wild[j])  # release the pairs of the leaves moved too far and solve again
            if not use.any():
                boxes, wild = start.copy(), np.zeros_like(wild)
                break
        report.released, report.frozen = int((~use).sum()), int(frozen.sum())
        report.open_after += report.released
        if wild.any():  # still not a repair: declined
            boxes, report.declined, report.open_after = start.copy(), True, report.open_before
    shift = np.linalg.norm(boxes[:, :3] - start[:, :3], axis=1)
    report.max_shift, report.mean_shift = float(shift.max()), float(shift.mean())
    report.max_resize = float(np.abs(boxes[:, 3:6] - start[:, 3:6]).max())
    for s, jj in enumerate(leaves):
        parts[jj].box = boxes[s]
    loose = [] if local is None else _loose_added(leaves, boxes, rot, local, cost == ADDED_COST, tolerance)
    if loose:
        paths = [path for path, _ in out.walk()]
        out, report.node_map, dropped = drop_parts(out, node_map, loose)
        report.dropped = [paths[k] for k in dropped]
    return out, report


def on_the_floor(source: Shape, edited: Shape, tolerance: float = TOLERANCE) -> float:
    """Move every box of ``edited`` (in place) down so that its lowest leaf-box corner is at the
    height of ``source``'s, when it is more than ``tolerance`` above it: an edit that hangs is put
    down where the source stands (one that reaches below, a part pushed down, is left as it is).
    -> how far it went down."""
    from .synthetic.bounds import box_corners

    drop = float(box_corners(edited.leaf_boxes())[..., 1].min() - box_corners(source.leaf_boxes())[..., 1].min())
    if drop <= tolerance:
        return 0.0
    for part in edited.parts():
        part.box[1] -= drop
    return drop


def _beyond_repair(start: np.ndarray, boxes: np.ndarray, tolerance: float) -> tuple[np.ndarray, np.ndarray]:
    """Two (L,) bool masks of the leaf boxes (L, 10) that a solution changed from ``start`` beyond a
    repair: moved or resized by more than ``MAX_CHANGE``; reshaped, a size grown past
    ``MAX_GROWTH`` times its start plus ``tolerance`` or shrunk below its start over ``MAX_GROWTH``."""
    before, after = start[:, 3:6], boxes[:, 3:6]
    change = np.maximum(np.linalg.norm(boxes[:, :3] - start[:, :3], axis=1), np.abs(after - before).max(1))
    reshaped = (after > MAX_GROWTH * before + tolerance) | (after < before / MAX_GROWTH)
    return change > MAX_CHANGE, reshaped.any(1)


def _solve_contacts(source, edited, node_map, leaves, boxes, rot, cost, frozen, i, j, witness, target, anchors,
                    tolerance, rounds, report) -> np.ndarray:
    """The hinge problem (module docstring): (L, 10) boxes whose pairs ``i``, ``j`` (slots) touch,
    the leaves ``frozen`` (L,) keeping their sizes;
    its held points: ``witness`` (P, 2, 3) box-local (anchors and samples; NaN: a box pair),
    ``anchors`` (P,) those of the source's anchors (held from the start, the others when they
    open); fills the pair counts and gaps of ``report``."""
    start = boxes.copy()
    anchored = ~np.isnan(witness[:, 0, 0])  # held points from the start: anchors and samples
    slot = {jj: s for s, jj in enumerate(leaves)}
    floor = _floor_rows(source, edited, node_map, leaves, tolerance)
    twins = [(slot[a], slot[b], n) for a, b, n in mirror_twins(edited)]
    gap = _pair_points(boxes, rot, i, j, witness)[0]
    report.open_before = int((gap - target > tolerance / 2).sum())
    report.max_gap_before = float((gap - target).max())
    limit = np.where((cost[i] == ADDED_COST) | (cost[j] == ADDED_COST) | _supports(source, node_map, leaves, i, j, tolerance),
                     ADDED_REACH, REACH)
    reach = gap - target <= limit  # farther apart: parted on purpose, or beyond small moves
    report.out_of_reach = int((~reach).sum())
    i, j, witness, target, anchored, anchors = (x[reach] for x in (i, j, witness, target, anchored, anchors))
    # A pair enters the problem when it is open and stays (no hinge flip-flop), with its two points
    # fixed in their boxes from then on (anchors and samples from the start: their whole offset is
    # held; a box pair's closest points and gap direction when it opens, along which it may
    # slide), so every round solves a linear problem.
    held = anchors.copy()
    points = witness.copy()  # (P, 2, 3) box-local coordinates of the held points
    _, pa, pb = _pair_points(boxes, rot, i, j, points)
    normal = _unit(pb - pa)  # the fixed direction of each held pair (box pairs: set when they open)
    for _ in range(rounds if report.open_before else 0):
        gap, pa, pb = _pair_points(boxes, rot, i, j, points)
        fresh = ~held & (gap > target + 1e-4)
        if fresh.any():
            boxy = fresh & ~anchored  # box pairs: their closest points now
            points[boxy, 0] = _box_local(boxes[i[boxy]], rot[i[boxy]], pa[boxy])
            points[boxy, 1] = _box_local(boxes[j[boxy]], rot[j[boxy]], pb[boxy])
            normal[fresh] = (pb[fresh] - pa[fresh]) / gap[fresh, None]
            held |= fresh
            _, pa, pb = _pair_points(boxes, rot, i, j, points)
        h = held
        step = _solve(boxes, start, rot, cost, frozen, i[h], j[h], normal[h], pa[h], pb[h], target[h], anchored[h],
                      twins, floor)
        boxes[:, :3] += step[:, :3]
        boxes[:, 3:6] = np.maximum(boxes[:, 3:6] + step[:, 3:6], MIN_SIZE)
        if not fresh.any() and np.abs(step).max() < SETTLED:
            break
    gap = _pair_points(boxes, rot, i, j, witness)[0]
    report.open_after = int((gap - target > tolerance / 2).sum()) + report.out_of_reach
    report.max_gap_after = float(max((gap - target).max(initial=0.0), report.max_gap_before if report.out_of_reach else 0.0))
    return boxes


def _loose_added(leaves: list[int], boxes: np.ndarray, rot: np.ndarray, local: np.ndarray | None,
                 added: np.ndarray, tolerance: float) -> list[int]:
    """The added leaves (edited pre-order indices) that touch no kept leaf, not even through other
    added leaves: the groups of leaves within ``tolerance`` of each other (boxes, then their
    samples ``local`` (L, K, 3) where given) without a kept leaf. added (L,) bool."""
    if not added.any() or added.all():
        return []
    i, j = np.triu_indices(len(leaves), 1)
    near = box_gaps(boxes[i], boxes[j], rot_a=rot[i], rot_b=rot[j])[0] <= tolerance
    i, j = i[near], j[near]
    if local is not None and len(i):
        touch = _sample_gaps(boxes, rot, i, j, local)[0] <= tolerance
        i, j = i[touch], j[touch]
    return [leaves[s] for s in np.flatnonzero(~spread(~added, i, j))]


def spread(reached: np.ndarray, i: np.ndarray, j: np.ndarray) -> np.ndarray:
    """reached (L,) bool grown along the links ``i``-``j`` (E,) until it stops: what the starting
    leaves reach through others."""
    for _ in range(len(reached)):
        grown = reached.copy()
        grown[j[reached[i]]] = True
        grown[i[reached[j]]] = True
        if (grown == reached).all():
            break
        reached = grown
    return reached


def drop_parts(shape: Shape, node_map: dict[int, int], leaves: list[int]) -> tuple[Shape, dict[int, int], list[int]]:
    """``shape`` without the added ``leaves`` (pre-order indices; nodes no source node became) and
    the added inner nodes they leave empty; a kept node keeps its last child (it would become an
    empty leaf). -> the new shape, its node map (``node_map`` re-indexed) and the leaves dropped."""
    out = shape.copy()
    parts = out.parts()
    index = {id(p): k for k, p in enumerate(parts)}
    kept = set(node_map.values())
    gone = set(leaves) - kept
    inner = {k for k, p in enumerate(parts) if p.children}

    def prune(part: Part) -> None:
        for child in part.children:
            prune(child)
        k = index[id(part)]
        left = [c for c in part.children if index[id(c)] not in gone
                and (c.children or index[id(c)] in kept or index[id(c)] not in inner)]
        if left or k not in kept:
            part.children = left

    prune(out.root)
    new_index = {id(p): k for k, p in enumerate(out.parts())}
    dropped = [k for k in sorted(gone) if id(parts[k]) not in new_index]
    return out, {s: new_index[id(parts[e])] for s, e in node_map.items()}, dropped


def _sample_array(leaves: list[int], samples: dict[int, np.ndarray]) -> np.ndarray:
    """(L, K, 3) box-local samples of ``leaves`` (``_FACE_GRID`` where ``samples`` has none), each
    padded to K by repeating its first."""
    rows = [samples.get(j, _FACE_GRID) for j in leaves]
    k = max(len(r) for r in rows)
    return np.stack([np.concatenate([r, np.repeat(r[:1], k - len(r), 0)]) for r in rows])


def _sample_gaps(boxes: np.ndarray, rot: np.ndarray, i: np.ndarray, j: np.ndarray,
                 local: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The nearest two samples of each pair of leaves (slots ``i``, ``j``) at ``boxes`` (L, 10):
    distance (P,) and the two box-local coordinates (P, 3), (P, 3). local (L, K, 3)."""
    world = np.einsum("lij,lkj->lki", rot, local * boxes[:, None, 3:6]) + boxes[:, None, :3]  # (L, K, 3)
    square = (world ** 2).sum(axis=2)  # (L, K)
    d2 = square[i][:, :, None] + square[j][:, None, :] - 2 * np.einsum("pki,pmi->pkm", world[i], world[j])
    best = d2.reshape(len(i), -1).argmin(axis=1)
    a, b = np.divmod(best, local.shape[1])
    gap = np.linalg.norm(world[i, a] - world[j, b], axis=1)
    return gap, local[i, a], local[j, b]


def _witnesses(pairs: list[tuple[int, int]], node_map: dict[int, int], anchors: dict) -> tuple[np.ndarray, np.ndarray]:
    """Per edited pair: (P, 2, 3) anchor coordinates (NaN where the pair has no anchor) and (P,)
    the distance to restore (the anchors' source distance; 0 for the closest points of boxes)."""
    origin = {e: s for s, e in node_map.items()}
    witness = np.full((len(pairs), 2, 3), np.nan)
    target = np.zeros(len(pairs))
    for k, (a, b) in enumerate(pairs):
        sa, sb = origin.get(a), origin.get(b)
        if sa is None or sb is None:
            continue
        key, flip = ((sa, sb), False) if sa < sb else ((sb, sa), True)
        if key in anchors:
            ua, ub, distance = anchors[key]
            witness[k] = (ub, ua) if flip else (ua, ub)
            target[k] = distance
    return witness, target


def _pair_points(boxes: np.ndarray, rot: np.ndarray, i: np.ndarray, j: np.ndarray,
                 witness: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Distance and the two points of each pair: its held points (``witness``: box-local
    coordinates, NaN where none) where it has them, else the closest points of its boxes.
    -> (P,), (P, 3), (P, 3)."""
    w = ~np.isnan(witness[:, 0, 0])
    gap, pa, pb = np.zeros(len(i)), np.zeros((len(i), 3)), np.zeros((len(i), 3))
    if (~w).any():
        gap[~w], pa[~w], pb[~w] = box_gaps(boxes[i[~w]], boxes[j[~w]], rot_a=rot[i[~w]], rot_b=rot[j[~w]])
    if w.any():
        pa[w] = np.einsum("pij,pj->pi", rot[i[w]], witness[w, 0] * boxes[i[w], 3:6]) + boxes[i[w], :3]
        pb[w] = np.einsum("pij,pj->pi", rot[j[w]], witness[w, 1] * boxes[j[w], 3:6]) + boxes[j[w], :3]
        gap[w] = np.linalg.norm(pb[w] - pa[w], axis=1)
    return gap, pa, pb


def _unit(v: np.ndarray) -> np.ndarray:
    """(P, 3) the rows of ``v`` (P, 3) scaled to length 1 (zero rows: along x)."""
    length = np.linalg.norm(v, axis=1, keepdims=True)
    return np.where(length > 1e-12, v / np.maximum(length, 1e-12), np.array([[1.0, 0, 0]]))


def _frames(direction: np.ndarray) -> np.ndarray:
    """(P, 3, 3) orthonormal frames whose first row is ``direction`` (P, 3), unit vectors."""
    helper = np.where(np.abs(direction[:, :1]) < 0.9, np.array([[1.0, 0, 0]]), np.array([[0, 1.0, 0]]))
    first = np.cross(direction, helper)
    first /= np.linalg.norm(first, axis=1, keepdims=True)
    return np.stack([direction, first, np.cross(direction, first)], axis=1)


def _box_local(boxes: np.ndarray, rot: np.ndarray, points: np.ndarray) -> np.ndarray:
    """(M, 3) coordinates of points in their boxes' frames, in units of the sizes. boxes (M, 10),
    rot (M, 3, 3) their rotation matrices, points (M, 3)."""
    return np.einsum("mji,mj->mi", rot, points - boxes[:, :3]) / np.maximum(boxes[:, 3:6], MIN_SIZE)


def _solve(boxes, start, rot, cost, frozen, i, j, direction, pa, pb, target, anchored, twins, floor) -> np.ndarray:
    """One Gauss-Newton step (L, 6): translation and size change of every leaf, minimising the
    squared total change (from ``start``, weighted by ``cost``; the sizes of the leaves ``frozen``
    by ``FROZEN_COST``) plus the held contacts' residuals
    (the offset ``pb' - pa' - target x direction`` of the two held points, ``direction`` fixed:
    along it for every pair; box pairs may slide across it, anchored and sample pairs only
    reluctantly: those rows weigh ``LATERAL_WEIGHT``),
    the symmetry ties and the floor rows (``_floor_rows``). Points move with their boxes:
    ``d p = t + R (u * d size)``, u the point's box-local coordinates."""
    n_leaves, width = len(boxes), 6 * len(boxes)
    eye = np.eye(3)
    counts = np.where(anchored, 3, 1)
    pair = np.repeat(np.arange(len(i)), counts)  # (R,) the contact of each row
    within = np.arange(len(pair)) - np.repeat(np.cumsum(counts) - counts, counts)  # row index within its contact
    row_dir = _frames(direction)[pair, within.clip(max=2)] if len(pair) else eye[:0]  # (R, 3)
    row_weight = CONTACT_WEIGHT * np.where(within > 0, LATERAL_WEIGHT, 1.0)
    contact = np.zeros((len(pair), width))
    rows_index = np.arange(len(pair))
    for box, point, sign in ((i[pair], pa[pair], 1.0), (j[pair], pb[pair], -1.0)):
        u = np.einsum("rji,rj->ri", rot[box], point - boxes[box, :3]) / np.maximum(boxes[box, 3:6], MIN_SIZE)
        ds = np.einsum("rk,rkj->rj", row_dir, rot[box]) * u  # d point along the row = dir . R (u * d size)
        contact[rows_index[:, None], 6 * box[:, None] + np.arange(6)] = sign * np.concatenate([row_dir, ds], axis=1)
    rows = [row_weight[:, None] * contact]
    rhs = [row_weight * (((pb - pa)[pair] * row_dir).sum(axis=1) - target[pair] * (within == 0))]
    if twins:  # t_a = H t_b (their centres stay mirror images), ds_a = ds_b
        tie = np.zeros((6 * len(twins), width))
        for t, (a, b, n) in enumerate(twins):
            tie[6 * t:6 * t + 3, 6 * a:6 * a + 3] = eye
            tie[6 * t:6 * t + 3, 6 * b:6 * b + 3] = -(eye - 2 * np.outer(n, n))
            tie[6 * t + 3:6 * t + 6, 6 * a + 3:6 * a + 6] = eye
            tie[6 * t + 3:6 * t + 6, 6 * b + 3:6 * b + 6] = -eye
    done = np.concatenate([boxes[:, :3] - start[:, :3], boxes[:, 3:6] - start[:, 3:6]], axis=1)  # (L, 6)
    if twins:  # on the total change, as the floor rows: a step must not undo what an earlier one tied
        rows.append(SYMMETRY_WEIGHT * tie)
        rhs.append(-SYMMETRY_WEIGHT * (tie @ done.ravel()))
    if floor:
        ground = np.zeros((len(floor), width))
        for r, (slot_, coefficients) in enumerate(floor):
            ground[r, 6 * slot_:6 * slot_ + 6] = coefficients
        rows.append(TIE_WEIGHT * ground)
        rhs.append(-TIE_WEIGHT * (ground @ done.ravel()))
    # Regularise the total change from the start: x = step, so penalise (current - start) + step.
    done = done.ravel()
    costs = np.repeat(cost[:, None], 6, axis=1)  # (L, 6): translations, then sizes
    costs[frozen, 3:] = FROZEN_COST
    weight = np.sqrt(costs.ravel())
    a, b = np.vstack(rows), np.concatenate(rhs)
    normal_matrix = a.T @ a + np.diag(weight ** 2)  # the normal equations of [a; diag(w)] x = [b; -w done]
    return np.linalg.solve(normal_matrix, a.T @ b - weight ** 2 * done).reshape(n_leaves, 6)


def _source_boxes(source: Shape, node_map: dict[int, int], leaves: list[int], boxes: np.ndarray) -> np.ndarray:
    """(L, 10) ``boxes`` of the edited ``leaves`` with each kept leaf's source box instead."""
    src_parts = source.parts()
    out = boxes.copy()
    for e, s in {e: s for s, e in node_map.items()}.items():
        if e in leaves and src_parts[s].is_leaf:
            out[leaves.index(e)] = src_parts[s].box
    return out


def _change_costs(source: Shape, edited: Shape, node_map: dict[int, int], leaves: list[int]) -> np.ndarray:
    """(L,) cost of changing each edited leaf: ``ADDED_COST`` for added leaves, ``EDITED_COST`` for
    kept leaves the edit moved or resized by more than ``EDITED_CHANGE``, 1 for the others."""
    src_parts, edit_parts = source.parts(), edited.parts()
    origin = {j: i for i, j in node_map.items()}
    cost = np.full(len(leaves), ADDED_COST)
    for s, j in enumerate(leaves):
        if j in origin and src_parts[origin[j]].is_leaf:
            change = np.abs(edit_parts[j].box[:6] - src_parts[origin[j]].box[:6]).max()
            cost[s] = EDITED_COST if change > EDITED_CHANGE else 1.0
    return cost


def _floor_rows(source: Shape, edited: Shape, node_map: dict[int, int], leaves: list[int],
                tolerance: float) -> list[tuple[int, np.ndarray]]:
    """The kept leaves that stood on the source's floor (their lowest point within ``tolerance``
    of the shape's, along -y, the models' down), and the added leaves the edit put there, keep
    their lowest point: (leaf slot, (6,) gradient
    of that point's height with respect to the leaf's translation and size change)."""
    src_parts, edit_parts = source.parts(), edited.parts()
    origin = {j: i for i, j in node_map.items()}
    kept = [j in origin and src_parts[origin[j]].is_leaf for j in leaves]
    boxes = np.stack([src_parts[origin[j]].box if k else edit_parts[j].box for j, k in zip(leaves, kept)])
    up = np.abs(quat_to_matrix(np.stack([edit_parts[j].box for j in leaves])[:, 6:10])[:, 1])  # (L, 3)
    on_floor = _heights(boxes)[:, 0] < _heights(source.leaf_boxes())[:, 0].min() + tolerance
    return [(s, np.concatenate([[0.0, 1.0, 0.0], -up[s] / 2])) for s in np.flatnonzero(on_floor)]


def _supports(source: Shape, node_map: dict[int, int], leaves: list[int], i: np.ndarray, j: np.ndarray,
              tolerance: float) -> np.ndarray:
    """(P,) whether each pair of leaf slots is a support in the source: a leaf that stood on the
    floor and a leaf off the floor that rose above its top (by more than ``tolerance``): legs and
    the seat they hold up, not a stretcher or a rail between them."""
    src_parts = source.parts()
    origin = {e: s for s, e in node_map.items()}
    span = np.full((len(leaves), 2), np.nan)  # source (lowest, highest) of the kept leaves
    kept = [s for s, e in enumerate(leaves) if e in origin and src_parts[origin[e]].is_leaf]
    if kept:
        span[kept] = _heights(np.stack([src_parts[origin[leaves[s]]].box for s in kept]))
    on_floor = span[:, 0] < _heights(source.leaf_boxes())[:, 0].min() + tolerance

    def rests(a, b):  # b rests on a, a stands on the floor
        return on_floor[a] & ~on_floor[b] & (span[b, 1] > span[a, 1] + tolerance)

    return rests(i, j) | rests(j, i)


def _heights(boxes: np.ndarray) -> np.ndarray:
    """(M, 2) the lowest and highest point of boxes (M, 10) along y, the models' up."""
    half = np.einsum("mi,mi->m", np.abs(quat_to_matrix(boxes[:, 6:10])[:, 1]), boxes[:, 3:6]) / 2
    return np.stack([boxes[:, 1] - half, boxes[:, 1] + half], axis=1)


def _inverse(node_map: dict[int, int], edited_index: int) -> int:
    return next(i for i, j in node_map.items() if j == edited_index)


def _parents(shape: Shape) -> dict[int, int]:
    """{pre-order index: parent's pre-order index} for every node but the root."""
    index = {id(p): k for k, p in enumerate(shape.parts())}
    return {index[id(c)]: index[id(p)] for p in shape.parts() for c in p.children}


def _descendants(shape: Shape) -> dict[int, set[int]]:
    """{pre-order index: pre-order indices of all nodes below it}."""
    parts = shape.parts()
    index = {id(p): k for k, p in enumerate(parts)}
    out: dict[int, set[int]] = {}
    for k in reversed(range(len(parts))):
        below = set()
        for c in parts[k].children:
            below.add(index[id(c)])
            below |= out[index[id(c)]]
        out[k] = below
    return out
