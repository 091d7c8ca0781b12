"""``build_shape``: one synthetic chair, sofa or stool from its source parameters and variant.

chair = back + seat + 2 arms (or none) + base (4 legs + stretchers); sofa = the same without the
base; stool = seat + base, without back and arms. Children of the root in the order chair_back,
chair_seat, chair_arm, chair_arm, chair_base. The shape is normalised into the unit sphere
(``normalize``), then every internal box is fitted tightly to its children (``bounds``); node ids
are the pre-order positions.
"""
from __future__ import annotations

from ..shape import Shape
from ..taxonomy import load_taxonomy
from .bounds import fit_internal_boxes
from .layout import LEG_MODES, Layout
from .normalize import normalize_leaves
from .params import SourceParams
from .parts import build_arms, build_back, build_legs, build_seat, build_stretchers, group
from .variants import check_kind, decode_variant


def build_shape(kind: str, params: SourceParams, variant: int) -> Shape:
    """The ``kind`` ("chair" | "sofa" | "stool") shape of variant 0..95, unit-sphere normalised."""
    check_kind(kind)
    sub = decode_variant(variant)
    lay = Layout(params, LEG_MODES[sub["leg"]])
    children = []
    if kind != "stool":
        children.append(build_back(sub["back"], lay))
    children.append(build_seat(lay))
    if kind != "stool":
        children += build_arms(sub["arm"], lay)
    if kind != "sofa":
        children.append(group("chair_base", build_legs(lay) + build_stretchers(sub["stretcher"], lay)))
    root = group("chair", children)
    normalize_leaves(root)
    fit_internal_boxes(root)
    for i, (_, part) in enumerate(root.walk()):
        part.id = i
    return Shape(root, load_taxonomy("synthetic"), f"{kind}_v{int(variant):02d}")
