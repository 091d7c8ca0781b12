"""PartNet labels for executed ShapeAssembly programs: cuboids -> a PartNet-format ``Shape``.

The programs keep PartNet's cuboids but not their labels, and their sub-programs only partly keep
PartNet's hierarchy (many programs list all parts in the root block). The labeller infers the
labels from geometry, in the program's frame (y up, chairs face +z, the floor at the root bbox's
bottom), in two steps:

1. **Level-1 nodes.** The root block's cuboids and sub-programs are the candidate units. A unit is
   split into its children when they would be labelled differently. Chairs: the seat is the
   largest horizontal slab in the lower three quarters of the height; units below its middle are
   the base; units above it are the back when they sit at the rear or span half the seat's width,
   else an arm (one ``chair_arm`` per side). Tables: the tabletop is the highest large horizontal
   slab (with its sub-program when that is flat), the rest is the base. Storage: panels are read by
   their thin axis and position (sides, top, bottom, back and dividers form the ``cabinet_frame``;
   inner horizontal panels are shelves; front panels are doors when taller than wide, else drawer
   fronts; low parts under the body are the ``cabinet_base``).
2. **Leaves**, by shape and position within the level-1 node: legs (vertical bars), stretchers and
   runners (horizontal bars, off or on the floor), star and pedestal bases (a central column);
   seat surface and frame bars; back single surface, frame bars (at the sides and the top) and
   surface bars; arm horizontal bars, near-vertical bars and sofa-style blocks; tabletop boards and
   frame bars; drawer fronts, sides, bottoms and backs and handles.

Every label path is a node of PartNet's hierarchy of the category (the bundled ``partnet_chair``,
``partnet_table``, ``partnet_storage`` taxonomies); tables are ``regular_table`` and storage is
``cabinet`` (the other subtypes are not inferred). Internal boxes are the axis-aligned boxes of
their children (``fit_internal_boxes``); ``label_program(..., normalize=True)`` puts the leaves in
the unit sphere (``normalize_leaves``). Known limits: chair heads and footrests, game and picnic
tables, countertops and mirrors are never produced; the rules were set on synthetic chairs and a
look at real programs, and their accuracy is measured only on synthetic shapes
(``benchmarks/shapeassembly_labels.py``).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..box import box12_to_box10
from ..errors import InputError
from ..shape import Part, Shape, ShapeError
from ..synthetic.bounds import fit_internal_boxes
from ..synthetic.bounds import CORNER_SIGNS
from ..synthetic.normalize import normalize_leaves
from ..taxonomy import load_taxonomy
from .executor import ExecNode, ExecutedProgram, PlacedCuboid

CATEGORIES = {"chair": "partnet_chair", "table": "partnet_table", "storage": "partnet_storage"}
X, Y, Z = 0, 1, 2


class _Bounds:
    """Extent and middle of the axis-aligned bounds ``lo``, ``hi`` (3,) of a leaf or a unit."""

    lo: np.ndarray
    hi: np.ndarray

    @property
    def ext(self) -> np.ndarray:
        return self.hi - self.lo

    @property
    def mid(self) -> np.ndarray:
        return (self.lo + self.hi) / 2


@dataclass
class _Leaf(_Bounds):
    """A leaf cuboid with its world axis-aligned bounds (for positions) and its form (for shape tests).

    form : (3,) the cuboid's own sizes along the world axes nearest its own axes, so a rotated bar
    (an X stretcher) is still a bar; the bounds' extents when two own axes are nearest the same one.
    """

    cuboid: PlacedCuboid
    lo: np.ndarray
    hi: np.ndarray
    form: np.ndarray


@dataclass
class _Unit(_Bounds):
    """A set of leaves (a sub-program, a leaf, or a group of them) with their joint bounds."""

    leaves: list[int]
    node: ExecNode | None
    lo: np.ndarray
    hi: np.ndarray


class _Scene:
    """The leaves of one executed program and helpers to group them."""

    def __init__(self, executed: ExecutedProgram):
        self.root = executed.root
        self.size = np.abs(executed.root.cuboid.size)
        self.floor = -self.size[Y] / 2
        self._index: dict[int, int] = {}
        self.leaves: list[_Leaf] = []
        for node in _leaf_nodes(executed.root):
            c = node.cuboid
            corners = c.center + (CORNER_SIGNS * c.size) @ c.axes.T
            self._index[id(node)] = len(self.leaves)
            lo, hi = corners.min(0), corners.max(0)
            nearest = np.abs(c.axes).argmax(axis=0)  # the world axis nearest each own axis
            form = hi - lo
            if len(set(nearest.tolist())) == 3:
                form = np.empty(3)
                form[nearest] = np.abs(c.size)
            self.leaves.append(_Leaf(c, lo, hi, form))

    def unit(self, node: ExecNode) -> _Unit:
        ids = [self._index[id(n)] for n in _leaf_nodes(node)]
        return self.group(ids, node)

    def group(self, ids: list[int], node: ExecNode | None = None) -> _Unit:
        lo = np.min([self.leaves[i].lo for i in ids], axis=0)
        hi = np.max([self.leaves[i].hi for i in ids], axis=0)
        return _Unit(list(ids), node, lo, hi)

    def children(self, unit: _Unit) -> list[_Unit]:
        if unit.node is None or unit.node.is_leaf:
            return []
        return [self.unit(c) for c in unit.node.children]

    def top_units(self) -> list[_Unit]:
        return [self.unit(c) for c in self.root.children]

    def height(self, y: float) -> float:
        """Height above the floor as a fraction of the shape's height."""
        return (y - self.floor) / self.size[Y]


def _leaf_nodes(node: ExecNode):
    stack = [node]
    while stack:
        n = stack.pop()
        if n.is_leaf:
            yield n
        stack.extend(reversed(n.children))


# -- generic part shapes ----------------------------------------------------------------------------

def _is_bar(ext: np.ndarray, ratio: float = 2.5) -> bool:
    """Elongated: the longest extent is ``ratio`` times the middle one."""
    e = np.sort(ext)
    return e[2] >= ratio * max(e[1], 1e-9)


def _is_plate(ext: np.ndarray, ratio: float = 4.0) -> bool:
    """Thin: the smallest extent is at most ``1/ratio`` of the middle one."""
    e = np.sort(ext)
    return e[1] >= ratio * e[0]


def _long_axis(ext: np.ndarray) -> int:
    return int(np.argmax(ext))


def _thin_axis(ext: np.ndarray) -> int:
    return int(np.argmin(ext))


# -- chairs ---------------------------------------------------------------------------------------------

def _label_chair(scene: _Scene) -> list[tuple[str, str]]:
    leaves = scene.leaves
    seat = _find_seat(scene)
    s = leaves[seat]
    units, seat_unit = _split_off_seat(scene, seat)

    def level1(u: _Unit) -> str:
        if u.mid[Y] < s.mid[Y]:
            return "chair_base"
        rear = u.mid[Z] < s.lo[Z] + 0.3 * s.ext[Z]
        wide = u.ext[X] >= 0.5 * s.ext[X]
        off = abs(u.mid[X] - s.mid[X]) > 0.25 * s.ext[X]
        return "chair_arm" if (off and not rear and not wide) else "chair_back"

    groups: dict[str, list[int]] = {"chair_seat": list(seat_unit.leaves)}
    for u in _consistent_units(scene, units, level1):
        groups.setdefault(level1(u), []).extend(u.leaves)
    labels: list[tuple[str, str]] = [("", "")] * len(leaves)
    for name, ids in groups.items():
        for i, (path, key) in zip(ids, _chair_leaves(scene, name, ids, seat)):
            labels[i] = (f"chair/{name}/{path}", key)
    return labels


def _find_seat(scene: _Scene) -> int:
    """The largest horizontal slab in the lower three quarters of the chair (anywhere for a stool)."""
    slabs = [i for i, leaf in enumerate(scene.leaves) if leaf.form[Y] <= 0.9 * min(leaf.form[X], leaf.form[Z])
             and leaf.form[X] >= 0.35 * scene.size[X] and leaf.form[Z] >= 0.3 * scene.size[Z]]
    low = [i for i in slabs if scene.height(scene.leaves[i].mid[Y]) <= 0.75]
    best = max(low or slabs, key=lambda i: scene.leaves[i].form[X] * scene.leaves[i].form[Z], default=None)
    if best is None:  # no slab: the largest footprint in the lower three quarters, else anywhere
        low = [i for i, leaf in enumerate(scene.leaves) if scene.height(leaf.mid[Y]) <= 0.75] or \
            list(range(len(scene.leaves)))
        best = max(low, key=lambda i: scene.leaves[i].form[X] * scene.leaves[i].form[Z])
    return best


def _split_off_seat(scene: _Scene, seat: int) -> tuple[list[_Unit], _Unit]:
    """The top-level units with the seat's unit taken out: descend until the unit is as flat as the seat."""
    s = scene.leaves[seat]
    margin = 0.15 * scene.size[Y]
    units = scene.top_units()
    holder = next(u for u in units if seat in u.leaves)
    units.remove(holder)
    while holder.lo[Y] < s.lo[Y] - margin or holder.hi[Y] > s.hi[Y] + margin:
        children = scene.children(holder)
        if not children:
            break
        holder = next(c for c in children if seat in c.leaves)
        units.extend(c for c in children if seat not in c.leaves)
    return units, holder


def _consistent_units(scene: _Scene, units: list[_Unit], classify) -> list[_Unit]:
    """Split every unit whose children ``classify`` differently, recursively."""
    out, stack = [], list(units)
    while stack:
        u = stack.pop()
        children = scene.children(u)
        if len(children) > 1 and len({classify(c) for c in children}) > 1:
            stack.extend(children)
        else:
            out.append(u)
    return out


def _chair_leaves(scene: _Scene, group: str, ids: list[int], seat: int) -> list[tuple[str, str]]:
    """(label path below the level-1 node, instance key) per leaf of a level-1 group."""
    leaves = scene.leaves
    s = leaves[seat]
    if group == "chair_seat":
        return [("seat_surface/seat_single_surface" if i == seat else
                 "seat_frame/seat_frame_bar" if _is_bar(leaves[i].form) else "seat_support", "seat") for i in ids]
    if group == "chair_arm":
        out = []
        for i in ids:
            e = leaves[i].form
            side = "left" if leaves[i].mid[X] < s.mid[X] else "right"
            if e[Y] >= max(e[X], e[Z]):
                path = "arm_near_vertical_bar"
            elif e[Y] >= 0.4 * e[Z] and e[Z] >= 0.4 * s.ext[Z] and e[X] >= 0.08 * s.ext[X]:
                path = "arm_sofa_style"
            else:
                path = "arm_horizontal_bar"
            out.append((path, side))
        return out
    if group == "chair_back":
        return [(p, "back") for p in _back_leaves(scene, ids)]
    return [(p, "base") for p in _base_leaves(scene, ids, s.mid, s.ext, "chair")]


def _back_leaves(scene: _Scene, ids: list[int]) -> list[str]:
    leaves = scene.leaves
    back = scene.group(ids)
    area = [leaves[i].form[X] * leaves[i].form[Y] for i in ids]
    main = int(np.argmax(area))
    single = len(ids) == 1 or area[main] >= 0.4 * back.ext[X] * back.ext[Y]
    out = []
    for k, i in enumerate(ids):
        leaf = leaves[i]
        if single and k == main:
            out.append("back_surface/back_single_surface")
        elif leaf.form[Y] > leaf.form[X]:
            side = min(leaf.mid[X] - back.lo[X], back.hi[X] - leaf.mid[X]) <= 0.12 * back.ext[X]
            out.append("back_frame/back_frame_vertical_bar" if side else "back_surface/back_surface_vertical_bar")
        else:
            top = back.hi[Y] - leaf.hi[Y] <= 0.08 * back.ext[Y]
            out.append("back_frame/back_frame_horizontal_bar" if top else "back_surface/back_surface_horizontal_bar")
    return out


def _base_leaves(scene: _Scene, ids: list[int], centre: np.ndarray, span: np.ndarray, category: str) -> list[str]:
    """Leaves of a chair or table base: star, pedestal or regular leg base (``span``: the seat/top extents)."""
    leaves = scene.leaves
    column = [i for i in ids if leaves[i].form[Y] >= 2 * max(leaves[i].form[X], leaves[i].form[Z])
              and abs(leaves[i].mid[X] - centre[X]) <= 0.15 * span[X]
              and abs(leaves[i].mid[Z] - centre[Z]) <= 0.15 * span[Z]]
    corner_legs = [i for i in ids if i not in column
                   and leaves[i].form[Y] >= 1.5 * max(leaves[i].form[X], leaves[i].form[Z])
                   and scene.height(leaves[i].lo[Y]) < 0.05]
    if column and not corner_legs:
        low = [i for i in ids if i not in column and scene.height(leaves[i].mid[Y]) < 0.25]
        radial = sum(1 for i in low if _is_bar(leaves[i].form) and _long_axis(leaves[i].form) != Y) >= 3
        out = []
        for i in ids:
            if i in column:
                out.append("star_leg_base/central_support" if radial else "pedestal_base/central_support")
            elif radial:
                out.append("star_leg_base/star_leg_set/leg")
            else:
                out.append("pedestal_base/pedestal")
        return out
    if not corner_legs and category == "chair" and len(ids) <= 2:
        return ["foot_base/foot"] * len(ids)
    out = []
    for i in ids:
        leaf = leaves[i]
        e = leaf.form
        on_floor = scene.height(leaf.lo[Y]) < 0.03
        if e[Y] >= max(e[X], e[Z]) or not _is_bar(e, 2.0) and e[Y] >= 0.5 * max(e[X], e[Z]):
            out.append("regular_leg_base/leg")
        elif on_floor and _is_bar(e) and _long_axis(e) == Z:
            out.append("regular_leg_base/runner")
        elif on_floor and not _is_bar(e):
            out.append("regular_leg_base/foot")
        else:
            out.append("regular_leg_base/bar_stretcher")
    return out


# -- tables ---------------------------------------------------------------------------------------------

def _label_table(scene: _Scene) -> list[tuple[str, str]]:
    leaves = scene.leaves
    top = _find_tabletop(scene)
    t = leaves[top]
    units, top_unit = _split_off_top(scene, top)
    tolerance = 0.02 * scene.size[Y]

    def level1(u: _Unit) -> str:
        return "tabletop" if u.lo[Y] >= t.lo[Y] - tolerance else "table_base"

    groups: dict[str, list[int]] = {"tabletop": list(top_unit.leaves)}
    for u in _consistent_units(scene, units, level1):
        groups.setdefault(level1(u), []).extend(u.leaves)
    labels: list[tuple[str, str]] = [("", "")] * len(leaves)
    for i in groups["tabletop"]:
        leaf = leaves[i]
        flat_top = leaf.hi[Y] >= t.hi[Y] - tolerance and leaf.form[Y] <= 0.5 * min(leaf.form[X], leaf.form[Z])
        board = i == top or flat_top and not _is_bar(leaf.form)
        path = "tabletop_surface/board" if board else "tabletop_surface/bar" if flat_top else "tabletop_frame/bar"
        labels[i] = (f"table/regular_table/tabletop/{path}", "top")
    base = groups.get("table_base", [])
    if base:
        if any(_is_plate(leaves[i].form) and np.sort(leaves[i].form)[1] >= 0.3 * scene.size[Y] for i in base):
            paths = _drawer_base_leaves(scene, base)
        else:
            paths = _base_leaves(scene, base, t.mid, t.ext, "table")
        for i, path in zip(base, paths):
            labels[i] = (f"table/regular_table/table_base/{path}", "base")
    return labels


def _find_tabletop(scene: _Scene) -> int:
    """The highest large horizontal slab, else the leaf with the highest top."""
    footprint = scene.size[X] * scene.size[Z]
    slabs = [i for i, leaf in enumerate(scene.leaves)
             if leaf.form[X] * leaf.form[Z] >= 0.3 * footprint
             and leaf.form[Y] <= 0.5 * min(leaf.form[X], leaf.form[Z])]
    if slabs:
        return max(slabs, key=lambda i: scene.leaves[i].mid[Y])
    return max(range(len(scene.leaves)), key=lambda i: scene.leaves[i].hi[Y])


def _split_off_top(scene: _Scene, top: int) -> tuple[list[_Unit], _Unit]:
    """The top-level units with the tabletop's unit taken out (descend while it reaches far below the top)."""
    t = scene.leaves[top]
    units = scene.top_units()
    holder = next(u for u in units if top in u.leaves)
    units.remove(holder)
    while holder.lo[Y] < t.lo[Y] - 0.35 * scene.size[Y]:
        children = scene.children(holder)
        if not children:
            break
        holder = next(c for c in children if top in c.leaves)
        units.extend(c for c in children if top not in c.leaves)
    return units, holder


def _drawer_base_leaves(scene: _Scene, ids: list[int]) -> list[str]:
    leaves = scene.leaves
    base = scene.group(ids)
    out = []
    for i in ids:
        leaf = leaves[i]
        e = leaf.form
        if _is_plate(e):
            thin = _thin_axis(e)
            if thin == X:
                out.append("drawer_base/vertical_side_panel")
            elif thin == Y:
                out.append("drawer_base/bottom_panel" if scene.height(leaf.lo[Y]) < 0.1 else "drawer_base/shelf")
            elif leaf.mid[Z] < base.mid[Z]:
                out.append("drawer_base/back_panel")
            elif e[X] >= 0.8 * base.ext[X]:
                out.append("drawer_base/vertical_front_panel")
            else:
                out.append("drawer_base/drawer/drawer_box/drawer_front")
        elif e.max() < 0.08 * scene.size.max():
            out.append("drawer_base/drawer/handle")
        elif e[Y] >= max(e[X], e[Z]):
            out.append("drawer_base/leg")
        else:
            out.append("drawer_base/bar_stretcher")
    return out


# -- storage furniture ----------------------------------------------------------------------------------

def _label_storage(scene: _Scene) -> list[tuple[str, str]]:
    leaves = scene.leaves
    size = scene.size
    base = [i for i, leaf in enumerate(leaves) if scene.height(leaf.hi[Y]) <= 0.15 and not
            (_is_plate(leaf.form) and _thin_axis(leaf.form) == Y and leaf.form[X] >= 0.7 * size[X])]
    body = scene.group([i for i in range(len(leaves)) if i not in base] or list(range(len(leaves))))
    labels: list[tuple[str, str]] = [("", "")] * len(leaves)
    for i in base:
        e = leaves[i].form
        panel = _is_plate(e) and _thin_axis(e) != Y
        labels[i] = ("cabinet_base/panel_base/base_side_panel" if panel else "cabinet_base/foot_base/foot", "base")
    drawer_units = _drawer_units(scene, body)
    in_drawer = {i: k for k, u in enumerate(drawer_units) for i in u.leaves}
    fronts = []  # (leaf, "drawer" | "door", key) of front panels, for the handles
    for i, leaf in enumerate(leaves):
        if i in base:
            continue
        if i in in_drawer:
            labels[i] = (f"drawer/{_drawer_part(scene, drawer_units[in_drawer[i]], i)}", f"drawer{in_drawer[i]}")
            continue
        labels[i] = _storage_part(scene, body, i)
        if labels[i][0].startswith(("drawer/", "cabinet_door/")) and not labels[i][0].endswith("handle"):
            fronts.append(i)
    for i, (path, key) in enumerate(labels):  # a handle joins the nearest door or drawer front
        if path == "handle":
            if fronts:
                j = min(fronts, key=lambda f: np.linalg.norm(leaves[f].mid - leaves[i].mid))
                labels[i] = (labels[j][0].split("/")[0] + "/handle", labels[j][1])
            else:
                labels[i] = ("cabinet_frame/frame_horizontal_bar", "frame")
    return [(f"storage_furniture/cabinet/{p}", k) for p, k in labels]


def _drawer_units(scene: _Scene, body: _Unit) -> list[_Unit]:
    """Sub-programs that look like drawers: several leaves, one of them a front plate wider than tall."""
    out, stack = [], [scene.unit(c) for c in scene.root.children]
    while stack:
        u = stack.pop()
        children = scene.children(u)
        if not children:
            continue
        fronts = [i for i in u.leaves if _is_plate(scene.leaves[i].form) and _thin_axis(scene.leaves[i].form) == Z
                  and scene.leaves[i].hi[Z] >= u.hi[Z] - 0.02 * body.ext[Z]]
        small = u.ext[X] <= 0.9 * body.ext[X] or u.ext[Y] <= 0.5 * body.ext[Y]
        if 2 <= len(u.leaves) <= 8 and fronts and small and u.ext[Z] >= 0.3 * body.ext[Z] \
                and scene.leaves[fronts[0]].form[X] >= scene.leaves[fronts[0]].form[Y]:
            out.append(u)
        else:
            stack.extend(children)
    return out


def _drawer_part(scene: _Scene, drawer: _Unit, i: int) -> str:
    leaf = scene.leaves[i]
    e = leaf.form
    if e.max() < 0.25 * drawer.ext.max() and not _is_plate(e):
        return "handle"
    thin = _thin_axis(e)
    if thin == X:
        return "drawer_box/drawer_side"
    if thin == Y:
        return "drawer_box/drawer_bottom"
    return "drawer_box/drawer_front" if leaf.mid[Z] >= drawer.mid[Z] else "drawer_box/drawer_back"


def _storage_part(scene: _Scene, body: _Unit, i: int) -> tuple[str, str]:
    """A body leaf outside drawer sub-programs: a frame panel or bar, a shelf, a door or drawer front."""
    leaf = scene.leaves[i]
    e = leaf.form
    near = 0.08
    if e.max() < 0.08 * scene.size.max():
        return "handle", ""
    if _is_bar(e, 4.0) and np.sort(e)[1] <= 0.1 * scene.size.max():
        bar = "frame_vertical_bar" if _long_axis(e) == Y else "frame_horizontal_bar"
        return f"cabinet_frame/{bar}", "frame"
    if _is_plate(e):
        thin = _thin_axis(e)
        if thin == X:
            side = min(leaf.mid[X] - body.lo[X], body.hi[X] - leaf.mid[X]) <= near * body.ext[X]
            return ("cabinet_frame/vertical_side_panel" if side else "cabinet_frame/vertical_divider_panel"), "frame"
        if thin == Y:
            if body.hi[Y] - leaf.hi[Y] <= near * body.ext[Y]:
                return "cabinet_frame/top_panel", "frame"
            if leaf.lo[Y] - body.lo[Y] <= near * body.ext[Y]:
                return "cabinet_frame/bottom_panel", "frame"
            return "shelf", f"shelf{i}"
        if leaf.mid[Z] < body.mid[Z]:
            return "cabinet_frame/back_panel", "frame"
        if e[Y] >= e[X] or (e[X] >= 0.8 * body.ext[X] and e[Y] >= 0.8 * body.ext[Y]):
            return "cabinet_door/cabinet_door_surface", f"door{i}"
        return "drawer/drawer_box/drawer_front", f"drawer_front{i}"
    if leaf.mid[Z] > body.mid[Z] and e[X] < 0.8 * body.ext[X]:  # a solid box in the front: a closed drawer
        return "drawer/drawer_box/drawer_front", f"drawer_front{i}"
    return "cabinet_frame/back_panel", "frame"  # a solid block at the back or across the body: kept with the frame


# -- the shape ------------------------------------------------------------------------------------------

_LABELLERS = {"chair": _label_chair, "table": _label_table, "storage": _label_storage}
_LEVEL1_DEPTH = {"chair": 1, "table": 2, "storage": 2}  # index of the level-1 component in a label path


def leaf_labels(executed: ExecutedProgram, category: str) -> list[tuple[str, str]]:
    """(full PartNet label path, level-1 instance key) for each leaf, in ``executed.leaves`` order.

    Leaves with the same instance key under the same level-1 label form one node (two arms, one
    chair_arm node per side; one drawer node per drawer).
    """
    if category not in _LABELLERS:
        raise InputError(f"unknown category {category!r}: use one of {', '.join(_LABELLERS)}")
    if not executed.leaves:
        raise InputError(f"{executed.source}: the program makes no cuboids")
    scene = _Scene(executed)
    labels = _LABELLERS[category](scene)
    order = {id(leaf.cuboid): k for k, leaf in enumerate(scene.leaves)}
    return [labels[order[id(c)]] for c in executed.leaves]


MAX_COORDINATE = 1e9  # beyond it a part's place swamps its size in float64 (a program in mm stays far below)


def label_program(executed: ExecutedProgram, category: str, normalize: bool = True, name: str = "") -> Shape:
    """An executed program as a PartNet-format ``Shape`` of the category's PartNet taxonomy.

    normalize: move and scale the leaves into the unit sphere (centre of their bounds at the origin).
    Raises ``ShapeError`` (a ``ValueError``) when the tree breaks the limits, e.g. a node with more
    than 10 children, as StructureNet's lists leave such shapes out.
    """
    taxonomy = load_taxonomy(CATEGORIES[category])
    labels = leaf_labels(executed, category)
    depth = _LEVEL1_DEPTH[category]
    root = Part(taxonomy.root, _identity_box())
    nodes: dict[tuple, Part] = {}
    boxes = np.array([_leaf_box(cuboid) for cuboid in executed.leaves])
    if not (np.abs(boxes[:, :6]) <= MAX_COORDINATE).all():  # NaN too
        raise ShapeError(f"a cuboid's size or place is beyond {MAX_COORDINATE:g}: its numbers are out of range")
    for box, (path, key) in zip(boxes, labels):
        names = path.split("/")
        parent = root
        for level in range(1, len(names) - 1):
            node_key = (tuple(names[: level + 1]), key if level >= depth else "")
            if node_key not in nodes:
                nodes[node_key] = Part(names[level], _identity_box())
                parent.children.append(nodes[node_key])
            parent = nodes[node_key]
        parent.children.append(Part(names[-1], box))
    if normalize:
        normalize_leaves(root)
    fit_internal_boxes(root)
    for k, (_, part) in enumerate(root.walk()):
        part.id = k
    shape = Shape(root, taxonomy, name)
    shape.validate()
    return shape


def _leaf_box(c: PlacedCuboid) -> np.ndarray:
    """(10,) box of a placed cuboid; a dim shrunk below zero by the executor covers the same region as its size."""
    return box12_to_box10(np.concatenate([c.center, np.abs(c.size), c.axes[:, 0], c.axes[:, 1]]))


def _identity_box() -> np.ndarray:
    return np.array([0, 0, 0, 0, 0, 0, 1.0, 0, 0, 0])
