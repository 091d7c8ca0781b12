"""PartNet chair hierarchies -> the synthetic family's vocabulary, the one the segmenter speaks.

The bundled segmenter labels points with the synthetic tree (``taxonomies/synthetic.txt``), so a
StructEdit model that edits its output must be trained on shapes of that tree. ``coarsen_chair``
turns a PartNet chair (``partnet_chair``) into it, keeping every leaf box it can place:

- each leaf label path becomes the synthetic leaf it plays the role of
  (``PARTNET_CHAIR_TO_SYNTHETIC``): every kind of leg, foot and pedestal a ``leg``, runners a
  ``bar_stretcher``, arm bars ``armrest`` (horizontal) or ``armsupport`` (vertical), back
  connectors and supports back-frame vertical bars; head rests, knobs and foot rests have no
  counterpart and are dropped;
- the seat parts (surface, frame bars, supports) become one ``chair_seat`` leaf, the axis-aligned
  box of their corners, as the segmenter makes one seat;
- every level-1 node of the source (one chair_back, one chair_arm per side, one chair_base) stays
  one node, with the intermediate PartNet levels (``regular_leg_base``, ``star_leg_base`` ...)
  folded away; internal boxes are refitted to their children;
- a caster (its wheel and its stem) joins the star leg nearest to it, whose box grows to hold it
  (in the leg's own frame), as the segmenter sees a leg with its wheel: an office chair's five legs,
  five wheels, five stems and column would otherwise be 16 legs under one node, over the 10 a
  node may have, and every such chair would be left out.
"""
from __future__ import annotations

import numpy as np

from .quaternion import quat_to_matrix
from .shape import Part, Shape, ShapeError
from .synthetic.bounds import box_corners, enclosing_box, fit_internal_boxes
from .taxonomy import load_taxonomy

S = "chair/"
PARTNET_CHAIR_TO_SYNTHETIC: dict[str, str | None] = {
    "chair/chair_head/headrest": None,
    "chair/chair_head/head_connector": None,
    "chair/chair_back/back_surface/back_surface_vertical_bar": S + "chair_back/back_surface/back_surface_vertical_bar",
    "chair/chair_back/back_surface/back_surface_horizontal_bar": S + "chair_back/back_surface/back_surface_horizontal_bar",
    "chair/chair_back/back_surface/back_single_surface": S + "chair_back/back_surface/back_single_surface",
    "chair/chair_back/back_connector": S + "chair_back/back_frame/back_frame_vertical_bar",
    "chair/chair_back/back_support": S + "chair_back/back_frame/back_frame_vertical_bar",
    "chair/chair_back/back_frame/back_frame_vertical_bar": S + "chair_back/back_frame/back_frame_vertical_bar",
    "chair/chair_back/back_frame/back_frame_horizontal_bar": S + "chair_back/back_frame/back_frame_horizontal_bar",
    "chair/chair_back/back_frame/back_holistic_frame": S + "chair_back/back_frame/back_frame_vertical_bar",
    "chair/chair_arm/arm_sofa_style": S + "chair_arm/armrest",
    "chair/chair_arm/arm_horizontal_bar": S + "chair_arm/armrest",
    "chair/chair_arm/arm_near_vertical_bar": S + "chair_arm/armsupport",
    "chair/chair_arm/arm_writing_table": S + "chair_arm/armrest",
    "chair/chair_arm/arm_holistic_frame": S + "chair_arm/armrest",
    "chair/chair_arm/arm_connector": S + "chair_arm/armsupport",
    "chair/chair_base/star_leg_base/star_leg_set/caster/wheel": S + "chair_base/leg",  # joins a leg: CASTER
    "chair/chair_base/star_leg_base/star_leg_set/caster/caster_stem": S + "chair_base/leg",
    "chair/chair_base/star_leg_base/star_leg_set/leg": S + "chair_base/leg",
    "chair/chair_base/star_leg_base/central_support": S + "chair_base/leg",
    "chair/chair_base/star_leg_base/mechanical_control/knob": None,
    "chair/chair_base/star_leg_base/mechanical_control/lever": None,
    "chair/chair_base/regular_leg_base/foot": S + "chair_base/leg",
    "chair/chair_base/regular_leg_base/runner": S + "chair_base/bar_stretcher",
    "chair/chair_base/regular_leg_base/bar_stretcher": S + "chair_base/bar_stretcher",
    "chair/chair_base/regular_leg_base/rocker": S + "chair_base/leg",
    "chair/chair_base/regular_leg_base/leg": S + "chair_base/leg",
    "chair/chair_base/foot_base/foot": S + "chair_base/leg",
    "chair/chair_base/pedestal_base/pedestal": S + "chair_base/leg",
    "chair/chair_base/pedestal_base/central_support": S + "chair_base/leg",
    "chair/chair_seat/seat_support": S + "chair_seat",
    "chair/chair_seat/seat_frame/seat_holistic_frame": S + "chair_seat",
    "chair/chair_seat/seat_frame/seat_frame_bar": S + "chair_seat",
    "chair/chair_seat/seat_surface/seat_surface_bar": S + "chair_seat",
    "chair/chair_seat/seat_surface/seat_single_surface": S + "chair_seat",
    "chair/footrest/chair_base": None,
    "chair/footrest/chair_seat/seat_support": None,
    "chair/footrest/chair_seat/seat_surface": None,
}
CASTER = "chair/chair_base/star_leg_base/star_leg_set/caster/"  # its leaves join the nearest STAR_LEG
STAR_LEG = "chair/chair_base/star_leg_base/star_leg_set/leg"


def coarsen_chair(shape: Shape) -> Shape:
    """A ``partnet_chair`` Shape -> a ``synthetic`` Shape (see the module docstring).

    Raises ``ShapeError`` when nothing is left (no leaf has a counterpart) or a node would get more
    than 10 children.
    """
    taxonomy = load_taxonomy("synthetic")
    root = Part(taxonomy.root, shape.root.box.copy())
    seat_boxes: list[np.ndarray] = []
    for top in shape.root.children:
        groups: dict[str, Part] = {}  # the synthetic level-1 nodes made from this source node
        leaves = [(path, part) for path, part in top.walk(shape.root.label) if part.is_leaf]
        boxes = {id(leaf): leaf.box.copy() for _, leaf in leaves}
        star_legs = [leaf for path, leaf in leaves if path == STAR_LEG]
        if star_legs:  # each caster's leaves into the nearest star leg
            casters = [leaf for path, leaf in leaves if path.startswith(CASTER)]
            leaves = [(path, leaf) for path, leaf in leaves if not path.startswith(CASTER)]
            for caster in casters:
                leg = min(star_legs, key=lambda leg: np.linalg.norm(leg.box[:3] - caster.box[:3]))
                _grow_to_hold(boxes[id(leg)], caster.box)
        for path, leaf in leaves:
            target = PARTNET_CHAIR_TO_SYNTHETIC.get(path)
            if target is None:
                if path not in PARTNET_CHAIR_TO_SYNTHETIC:
                    raise ShapeError(f"{shape.name}: {path} is not a PartNet chair leaf label")
                continue
            names = target.split("/")[1:]
            if names == ["chair_seat"]:
                seat_boxes.append(leaf.box)
                continue
            parent = groups.setdefault(names[0], Part(names[0], leaf.box.copy()))
            for name in names[1:-1]:
                parent = next((c for c in parent.children if c.label == name), None) or _add(parent, name, leaf.box)
            parent.children.append(Part(names[-1], boxes[id(leaf)]))
        root.children.extend(groups.values())
    if seat_boxes:
        root.children.append(Part("chair_seat", enclosing_box(box_corners(np.stack(seat_boxes)).reshape(-1, 3))))
    if not root.children:
        raise ShapeError(f"{shape.name}: no part of the chair has a counterpart in the synthetic vocabulary")
    fit_internal_boxes(root)
    for k, (_, part) in enumerate(root.walk()):
        part.id = k
    out = Shape(root, taxonomy, shape.name)
    out.validate()
    return out


def _grow_to_hold(box: np.ndarray, other: np.ndarray) -> None:
    """Grow ``box`` (10,) in place, in its own frame, to the tight box of itself and ``other`` (10,)."""
    rotation = quat_to_matrix(box[6:10])  # columns: the box's axes
    local = (box_corners(np.stack([box, other])).reshape(-1, 3) - box[:3]) @ rotation
    lo, hi = local.min(axis=0), local.max(axis=0)
    box[:3] += rotation @ ((lo + hi) / 2)
    box[3:6] = hi - lo


def _add(parent: Part, label: str, box: np.ndarray) -> Part:
    child = Part(label, box.copy())
    parent.children.append(child)
    return child
