"""Choosing the edits ``generate`` shows: a pool of sampled deltas, the implausible ones set aside,
the rest picked for variety.

StructEdit samples z ~ N(0, I) and decodes a delta per code (the paper's generation, and what
``structedit evaluate --task generate`` measures). Shown to a user as they come, those samples
repeat one another (three of eight edits of a table deleting the same stretchers) and, for the
real-structure editors, often throw most of a shape away: the k-NN training pairs of real cabinets
delete half of a source's leaves and add new ones, and the editor learned the deletions better than
the additions (``benchmarks/RESULTS.md``, "Generated edits: plausibility and variety"). So
``EditPipeline.generate`` decodes ``pool`` times as many codes (``propose_deltas``) and keeps n:

1. **plausible** (``implausibility``): the edited shape still is a shape of its category, as the
   refusal checks read an input (``segmentation.recogniser.SLABS``: a chair keeps a seat and legs or
   a back, a table a top and a base; a cabinet two kinds of part), and it keeps at least
   ``MIN_AREA_KEPT`` of the source's part surface (the leaf boxes' area): an edit may replace
   parts, not leave a fragment of the shape; it names one subtype under each OR node of the
   taxonomy (``mixed_subtypes``: legs added under a table base that is a drawer base make two
   bases); and it is not **lopsided** (``lopsided``): it does not
   delete one part of a mirror pair of the source (``mirror_pairs``: the left of two legs, one
   upright of a back) and keep the other, nor add a part off the middle without a twin mirrored
   across it, nor grow a lone splinter of the segmentation into such a part (``unpaired_additions``: an
   arm on one side only); and its parts are within the
   contact step's reach of its seat or top (``hanging_parts``);
2. **varied** (``choose``): in sampling order, one proposal per *kind of change*
   (``kinds_of_change``: the set of added / deleted / moved label paths; the identity, which changes
   nothing, not among them) first; then the remaining plausible ones in sampling order; then, if fewer than n are plausible, the implausible ones that
   keep the most surface;
3. **enough** (``EditPipeline.propose_deltas``): while fewer than n of the decoded deltas are
   plausible, another pool of codes is decoded (seeded by ``extra_pool_seed``), at most
   ``EXTRA_POOLS`` more: an input far from the editor's training shapes (a stool read as a table)
   gets plausible edits where the first pool had too few, instead of a board without legs.

Every choice is deterministic for a seed; ``pool=1`` shows the raw samples.
"""
from __future__ import annotations

from typing import Callable, Sequence

import numpy as np

from segmentation.recogniser import SLABS, holds_slab
from structedit.box import box_points, box_surface_area
from structedit.contact import ADDED_REACH, box_gaps, mirror_twins, spread
from structedit.delta import DELETE, ShapeDelta
from structedit.quaternion import quat_to_matrix
from structedit.shape import Shape

from .backproject import MOVE_TOLERANCE, SCALE_TOLERANCE, apply_delta_tracked

POOL = 4  # codes decoded per edit shown
EXTRA_POOLS = 3  # pools decoded again, at most, while fewer than n deltas of those decoded are plausible
MIN_AREA_KEPT = 0.5  # an edited shape keeps at least this share of the source's leaf-box surface
MIRROR_CENTRE = 0.1  # two twins mirror each other when their midpoint is this near the root's middle (share of its size)
TWIN_DISTANCE = 0.15  # an added leaf's twin lies this near its mirror image across x (share of the shape's width)
ASYMMETRY = 0.05  # a source mirrors itself when its leaves without a mirror twin hold less than this share of its
# leaf-box surface (splinters and fragments of a segmentation)
FLOOR_REACH = 0.1  # a leaf stands on the floor when it reaches this share of the shape's height above its lowest point
FLOOR_LIFT = 0.25  # an edit whose lowest point lies this share of the source's height above the source's floor hangs
TIP_MARGIN = 0.1  # an edit's middle may lie this share of the source's footprint outside the footprint of its feet
GROWN = 2.0  # a kept leaf an edit grows past this many times its box surface counts as new (``unpaired_additions``)
MIRROR_AXES = {"chair": {0: None}, "table": {0: None, 2: ("leg", "support", "pedestal", "foot")}}  # root label ->
# {axis: the leaves it judges (words of their label; None: all)} of the planes whose mirror symmetry an edit must
# keep: left-right (x) for every part; a table's front-back (z) for its supports alone (a drawer or an apron at the
# front is a table's own; a chair's back is at its rear); not cabinets, which often hold a door or drawers on one side


def extra_pool_seed(seed: int, pool: int) -> int:
    """The seed of the codes of pool ``pool`` (0: the first, ``seed`` itself) of a ``generate`` seeded ``seed``."""
    return seed if pool == 0 else int(np.random.SeedSequence([seed, pool]).generate_state(1)[0])


def kinds_of_change(source: Shape, delta: ShapeDelta) -> frozenset:
    """The (op, label path) pairs of a delta of ``source``: ("deleted", path) at the top node of each
    deleted subtree, ("moved", path) for a kept leaf whose centre shifts by more than
    ``MOVE_TOLERANCE`` or whose size changes by more than ``SCALE_TOLERANCE`` (as the edit summaries
    count them), ("added", parent path/label) per added subtree. The identity is the empty set."""
    walk = list(source.walk())
    index = {id(part): i for i, (_, part) in enumerate(walk)}
    parent = {index[id(c)]: i for i, (_, p) in enumerate(walk) for c in p.children}
    boxes = np.stack([part.box for _, part in walk])  # (P, 10)
    size = np.maximum(boxes[:, 3:6] + delta.box_deltas[:, 3:6], 0.0)  # as apply_box_delta
    changed = ((np.linalg.norm(delta.box_deltas[:, :3], axis=1) > MOVE_TOLERANCE)
               | np.any(np.abs(size / np.maximum(boxes[:, 3:6], 1e-9) - 1) > SCALE_TOLERANCE, axis=1))  # (P,)
    kinds = set()
    for i, (path, part) in enumerate(walk):
        if delta.types[i] == DELETE:
            if i not in parent or delta.types[parent[i]] != DELETE:
                kinds.add(("deleted", path))
        elif part.is_leaf and changed[i]:
            kinds.add(("moved", path))
    kinds |= {("added", f"{walk[i][0]}/{sub.label}") for i, sub in delta.added}
    return frozenset(kinds)


def leaf_area(shape: Shape, ignore: frozenset = frozenset()) -> float:
    """Total surface area of the shape's leaf boxes, but those of childless nodes at the label paths
    ``ignore`` (``emptied_paths``)."""
    sizes = np.abs(np.array([p.box[3:6] for path, p in shape.walk() if p.is_leaf and path not in ignore]).reshape(-1, 3))
    return float((2 * (sizes[:, 0] * sizes[:, 1] + sizes[:, 1] * sizes[:, 2] + sizes[:, 2] * sizes[:, 0])).sum())


def emptied_paths(source: Shape) -> frozenset:
    """The label paths of the source's inner nodes: childless in an edit, such a node is one whose
    parts the edit deleted (``apply_delta`` keeps it), not a part."""
    return frozenset(path for path, p in source.walk() if not p.is_leaf)


def mixed_subtypes(shape: Shape) -> str | None:
    """The first node of ``shape`` that its taxonomy makes an OR node (PartNet's ``subtypes``: a
    table base is a leg base or a drawer base or a pedestal) but whose children name two of them, or None."""
    taxonomy = shape.taxonomy
    for path, part in shape.walk():
        if path in taxonomy and taxonomy.is_or_node(path):
            # a subtype an edit emptied (its parts all deleted, ``apply_delta`` keeps the node) does not count
            present = {c.label for c in part.children if c.children or taxonomy.is_leaf(f"{path}/{c.label}")}
            if len(present) > 1:
                return path
    return None


def implausibility(source: Shape, edited: Shape, standing: Callable[[Shape], str | None] | None = None) -> str | None:
    """Why ``edited`` (an edit of ``source``) is not a plausible shape of its category, or None
    (``standing``: ``standing_rule(source)``, when the caller judges many edits of it)."""
    emptied = emptied_paths(source)
    labels = {p.label for path, p in edited.walk() if p.is_leaf and path not in emptied}
    category = source.root.label
    if category in SLABS:
        if not holds_slab(edited, emptied):
            return f"not {SLABS[category][2]}"
    elif len(labels) < 2:
        return "one kind of part"
    mixed = mixed_subtypes(edited)
    if mixed is not None:
        return f"two kinds of {mixed.rsplit('/', 1)[-1]}"
    kept = leaf_area(edited, emptied) / max(leaf_area(source), 1e-12)
    if kept < MIN_AREA_KEPT:
        return f"{100 * kept:.0f}% of the part surface kept"
    return (standing or standing_rule(source))(edited)


def standing_problem(source: Shape, edited: Shape) -> str | None:
    """Why ``edited`` would not stand where ``source`` stands, or None (``standing_rule``)."""
    return standing_rule(source)(edited)


def standing_rule(source: Shape) -> Callable[[Shape], str | None]:
    """The judge of whether an edit of ``source`` stands where the source stands, the source's floor
    and footprint found once: edited -> why not, or None. An edit does not stand when its lowest
    point is more than ``FLOOR_LIFT`` of the source's height above the source's floor (its legs
    deleted, what is left hangs from the top), or when the leaves that reach its own lowest point
    (within ``FLOOR_REACH`` of the height; an edit shortens legs a few per cent apart) leave its middle
    (its leaf boxes' area-weighted centre, x and z) outside their footprint grown by ``TIP_MARGIN``
    of the source's (legs kept on one side only). A source that does not stand so itself is not judged."""
    points = box_points(source.leaf_boxes())[0]  # (L, 150, 3)
    floor, height = float(points[..., 1].min()), float(np.ptp(points[..., 1]))
    reach = FLOOR_REACH * height
    lo, hi, middle = _footing(source, points, reach)
    margin = TIP_MARGIN * np.maximum(hi - lo, 1e-9)

    def over_feet(lo: np.ndarray, hi: np.ndarray, middle: np.ndarray) -> bool:
        return bool(((lo - margin <= middle) & (middle <= hi + margin)).all())

    if not over_feet(lo, hi, middle):
        return lambda edited: None

    def judge(edited: Shape) -> str | None:
        edited_points = box_points(edited.leaf_boxes())[0]
        if float(edited_points[..., 1].min()) > floor + FLOOR_LIFT * height:
            return "nothing reaches the floor"
        return None if over_feet(*_footing(edited, edited_points, reach)) else "its middle is not over its feet"
    return judge


def _footing(shape: Shape, points: np.ndarray, reach: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(low corner, high corner) (2,) each of the x-z rectangle of the leaf-box points (L, 150, 3)
    of ``shape`` within ``reach`` of its lowest point, and its leaf boxes' area-weighted centre (2,), x and z."""
    feet = points[points[..., 1] <= points[..., 1].min() + reach][:, [0, 2]]
    area = box_surface_area(shape.leaf_boxes())
    middle = (np.stack([p.center[[0, 2]] for p in shape.leaves()]) * area[:, None]).sum(0) / max(area.sum(), 1e-12)
    return feet.min(0), feet.max(0), middle


def hanging_parts(source: Shape, delta: ShapeDelta) -> int:
    """How many leaves of ``apply_delta(source, delta)`` hang in the air: out of the contact step's
    reach, steps of at most ``contact.ADDED_REACH`` between boxes, from the slab (``SLABS``: a chair's
    seat, a table's top; for other categories from the kept leaves), not even through other leaves,
    where the source's slab reached them (new supports 0.4 under a board whose base was deleted; a
    star base under a top whose central support was deleted)."""
    return _hanging(source, *apply_delta_tracked(source, delta), slab_reach(source))


def slab_reach(source: Shape) -> dict[int, bool]:
    """{leaf pre-order index: whether the source's slab reaches it} (``hanging_parts``; a category
    without a slab: every leaf)."""
    slab = SLABS[source.root.label][0] if source.root.label in SLABS else None
    return _reached_leaves(source, lambda k, path: slab is None or slab in path)


def _hanging(source: Shape, edited: Shape, node_map: dict[int, int], source_reached: dict[int, bool]) -> int:
    """``hanging_parts`` of the edit ``apply_delta_tracked`` gave (``edited``, ``node_map``), the
    source's ``slab_reach`` given."""
    slab = SLABS[source.root.label][0] if source.root.label in SLABS else None
    origin = {e: k for k, e in node_map.items()}
    edit_reached = _reached_leaves(edited, lambda k, path: slab in path if slab else k in origin)
    return sum(not ok and source_reached.get(origin.get(k), True) for k, ok in edit_reached.items())


def _reached_leaves(shape: Shape, start: Callable[[int, str], bool]) -> dict[int, bool]:
    """{leaf pre-order index: whether the leaves ``start(index, label path)`` reach it in steps of at
    most ``ADDED_REACH`` between boxes}."""
    leaves = [(k, path, p) for k, (path, p) in enumerate(shape.walk()) if p.is_leaf]
    reached = np.array([start(k, path) for k, path, _ in leaves], dtype=bool)
    if len(leaves) > 1 and reached.any() and not reached.all():
        boxes = np.stack([p.box for _, _, p in leaves])  # (L, 10)
        i, j = np.triu_indices(len(leaves), 1)
        near = box_gaps(boxes[i], boxes[j])[0] <= ADDED_REACH
        reached = spread(reached, i[near], j[near])
    return {k: bool(r) for (k, _, _), r in zip(leaves, reached)}


def mirror_pairs(shape: Shape) -> list[tuple[int, int]]:
    """Node indices (pre-order, as a delta's) of the leaf pairs that mirror each other across the
    shape's own middle plane: ``structedit.contact.mirror_twins`` (same label, same size, side by
    side along a horizontal root axis) whose midpoint lies within ``MIRROR_CENTRE`` of the root box's
    size of its centre along that axis. Two of five slats side by side are twins; only the outer two,
    or the second and fourth, mirror each other."""
    root = shape.root
    axes = quat_to_matrix(root.quat[None])[0].T  # (3, 3) rows = root axes
    parts = shape.parts()
    pairs = []
    for a, b, normal in mirror_twins(shape):
        axis = int(np.abs(axes @ normal).argmax())
        off_centre = abs(((parts[a].center + parts[b].center) / 2 - root.center) @ axes[axis])
        if off_centre <= MIRROR_CENTRE * max(root.size[axis], 1e-9):
            pairs.append((a, b))
    return pairs


def deleted_nodes(source: Shape, delta: ShapeDelta) -> np.ndarray:
    """(P,) bool: the delta deletes the node, itself or with an ancestor (pre-order of ``source``)."""
    deleted = np.asarray(delta.types) == DELETE
    gone = deleted.copy()
    for i, (_, part) in enumerate(source.walk()):
        if deleted[i]:
            gone[i:i + part.num_nodes()] = True  # a pre-order subtree is contiguous
    return gone


def mirror_planes(source: Shape) -> list[tuple[int, float, float, tuple[str, ...] | None]]:
    """(axis, middle, extent, the words of the leaves judged) of each plane of ``MIRROR_AXES`` that
    the source mirrors itself across (the plane ``axis`` = the root's centre): the judged leaves off
    it without a leaf of their label near their mirror image hold less than ``ASYMMETRY`` of the
    judged leaves' box surface (splinters and fragments of a segmentation). The shapes face as the
    training shapes, which mirror themselves across x. The extent is the leaf boxes' along the axis;
    "off the middle": farther than ``MIRROR_CENTRE`` of it from the plane; "near": ``TWIN_DISTANCE`` of it."""
    extents = np.ptp(box_points(source.leaf_boxes())[0].reshape(-1, 3), axis=0)
    planes = []
    for axis, words in MIRROR_AXES.get(source.root.label, {}).items():
        plane = (axis, float(source.root.center[axis]), max(float(extents[axis]), 1e-9), words)
        leaves = [leaf for leaf in _leaves(source.root) if _judged(leaf[0], words)]
        area = np.array([a for _, _, a in leaves])
        if leaves and area[_unpaired(leaves, leaves, plane)].sum() < ASYMMETRY * area.sum():
            planes.append(plane)
    return planes


def _judged(path: str, words: tuple[str, ...] | None) -> bool:
    """Whether a plane that judges the leaves of ``words`` (None: all) judges the leaf at ``path``."""
    return words is None or any(w in path.rsplit("/", 1)[-1] for w in words)


def unpaired_additions(source: Shape, delta: ShapeDelta, planes: Sequence[tuple],
                       tracked: tuple[Shape, dict[int, int]] | None = None) -> int:
    """How many leaves of the edit lie off the middle of a source that mirrors itself across one of
    ``planes`` (``mirror_planes``; none: 0) with no leaf of the same label near their mirror image,
    among those the delta adds or grows past ``GROWN`` times their surface (a splinter of the
    segmentation made an arm): an arm added on one side only, a leg behind a pedestal. ``tracked``:
    ``apply_delta_tracked(source, delta)``, when the caller has it."""
    if not planes:
        return 0
    edited, node_map = tracked or apply_delta_tracked(source, delta)
    before = {node_map[k]: box_surface_area(p.box[None])[0] for k, p in enumerate(source.parts()) if k in node_map}
    leaves = _leaves(edited.root)
    indices = [k for k, (_, p) in enumerate(edited.walk()) if p.is_leaf]
    new = [leaf for k, leaf in zip(indices, leaves) if k not in before or leaf[2] > GROWN * before[k]]
    lone = np.zeros(len(new), dtype=bool)
    for plane in planes:
        judged = np.array([_judged(leaf[0], plane[3]) for leaf in new], dtype=bool)
        lone |= judged & _unpaired(new, leaves, plane)
    return int(lone.sum())


def _leaves(part, prefix: str = "") -> list[tuple[str, np.ndarray, float]]:
    """(label path, box centre (3,), box surface area) of each leaf of the subtree ``part`` under
    the path ``prefix``."""
    return [(path, p.center, float(box_surface_area(p.box[None])[0])) for path, p in part.walk(prefix) if p.is_leaf]


def _unpaired(candidates, leaves, plane: tuple) -> np.ndarray:
    """(len(candidates),) bool: which of the ``candidates`` (``_leaves``' tuples) lie off the plane
    (axis, middle, extent, ...) with none of the ``leaves`` of their path near their mirror image across
    it (a leaf off the middle is never near its own image: they are more than ``2 MIRROR_CENTRE`` of
    the extent apart)."""
    axis, middle, extent = plane[:3]
    flip, shift = np.ones(3), np.zeros(3)
    flip[axis], shift[axis] = -1.0, 2 * middle
    lone = np.zeros(len(candidates), dtype=bool)
    for i, (path, centre, _) in enumerate(candidates):
        if abs(centre[axis] - middle) <= MIRROR_CENTRE * extent:
            continue
        image = centre * flip + shift
        lone[i] = not any(other == path and np.linalg.norm(c - image) <= TWIN_DISTANCE * extent for other, c, _ in leaves)
    return lone


def lopsided(pairs: list[tuple[int, int]], gone: np.ndarray, unpaired: int = 0) -> str | None:
    """Why an edit that deletes the nodes ``gone`` (``deleted_nodes``) and adds ``unpaired`` leaves
    without a mirror twin (``unpaired_additions``) is lopsided, or None: it deletes one of a mirror
    pair (``mirror_pairs`` of the source) and keeps the other, or it adds such a leaf."""
    broken = sum(gone[a] != gone[b] for a, b in pairs)
    if broken:
        return f"one of {broken} mirror pair{'s' if broken > 1 else ''} deleted"
    return (f"{unpaired} part{'s' if unpaired > 1 else ''} added or grown on one side, without a mirror twin"
            if unpaired else None)


def lopsided_edit(source: Shape, delta: ShapeDelta, pairs: list[tuple[int, int]],
                  planes: Sequence[tuple],
                  tracked: tuple[Shape, dict[int, int]] | None = None) -> str | None:
    """``lopsided`` of a delta of ``source``, whose ``mirror_pairs`` are ``pairs`` and whose
    ``mirror_planes`` are ``planes`` (``tracked``: ``apply_delta_tracked(source, delta)``, when the caller has it)."""
    return lopsided(pairs, deleted_nodes(source, delta), unpaired_additions(source, delta, planes, tracked))


def set_aside_reason(source: Shape) -> Callable[[ShapeDelta], tuple[str | None, Shape]]:
    """The judge ``choose`` applies to the deltas of ``source``: delta -> (why it is set aside, or
    None; the edited shape, as ``apply_delta_tracked`` gives it). The source's mirror pairs, mirror
    planes, slab reach and footing are found once; each delta is applied once."""
    pairs, planes, reach, standing = mirror_pairs(source), mirror_planes(source), slab_reach(source), standing_rule(source)

    def judge(delta: ShapeDelta) -> tuple[str | None, Shape]:
        edited, node_map = apply_delta_tracked(source, delta)
        reason = implausibility(source, edited, standing) or lopsided_edit(source, delta, pairs, planes, (edited, node_map))
        if reason is None and _hanging(source, edited, node_map, reach):
            reason = "parts out of the shape's reach"
        return reason, edited
    return judge


def remembered(judge: Callable[[ShapeDelta], tuple[str | None, Shape]]) -> Callable[[ShapeDelta], tuple[str | None, Shape]]:
    """``judge`` that judges each delta object once (for ``choose`` called again on a grown pool)."""
    verdicts: dict[int, tuple[ShapeDelta, tuple[str | None, Shape]]] = {}

    def again(delta: ShapeDelta) -> tuple[str | None, Shape]:
        if id(delta) not in verdicts:
            verdicts[id(delta)] = (delta, judge(delta))  # the delta is kept so that its id stays its own
        return verdicts[id(delta)][1]
    return again


def choose(source: Shape, deltas: Sequence[ShapeDelta], n: int,
           judge: Callable[[ShapeDelta], tuple[str | None, Shape]] | None = None) -> list[int]:
    """Indices (ascending) of the ``n`` deltas to show (``len(deltas)`` >= n), picked as the module
    docstring's step 2 says; the deltas are read in order only until n new kinds are found.
    ``judge``: ``set_aside_reason(source)`` or a ``remembered`` one."""
    chosen, kinds, plausible, area = [], set(), [], {}
    judge, emptied = judge or set_aside_reason(source), emptied_paths(source)
    for i, delta in enumerate(deltas):
        reason, edited = judge(delta)
        if reason is not None:
            area[i] = leaf_area(edited, emptied)
            continue
        plausible.append(i)
        kind = kinds_of_change(source, delta)
        if kind and kind not in kinds:
            kinds.add(kind)
            chosen.append(i)
            if len(chosen) == n:
                return chosen
    chosen += [i for i in plausible if i not in chosen]
    return sorted((chosen + sorted(area, key=lambda i: -area[i]))[:n])


def choose_from_pools(source: Shape, decode: Callable[[int, int], list[ShapeDelta]], n: int, pool: int = POOL,
                      seed: int = 0) -> tuple[list[ShapeDelta], list[int], list[str | None]]:
    """Step 3: pools of ``pool`` x n deltas of ``source`` (``decode(count, seed)``, seeded by
    ``extra_pool_seed``) decoded while ``choose``'s n picks are not all plausible, at most
    ``EXTRA_POOLS`` more than one -> (every delta decoded, the indices of the n picked, why each
    pick would be set aside: None for a plausible one, a reason for one shown because too few passed)."""
    judge, deltas = remembered(set_aside_reason(source)), []
    for extra in range(1 + EXTRA_POOLS):
        deltas += decode(pool * n, extra_pool_seed(seed, extra))
        picked = choose(source, deltas, n, judge)
        reasons = [judge(deltas[i])[0] for i in picked]
        if all(reason is None for reason in reasons):
            break
    return deltas, picked, reasons
