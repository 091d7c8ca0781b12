"""Builders of the components: seat, back, legs, stretchers and arms as ``Part`` trees.

Leaves get their boxes here, in the generator frame of ``layout.Layout`` (y up, front +z); internal
nodes get a placeholder box that ``bounds.fit_internal_boxes`` replaces by the tight box of their
children. Labels follow the synthetic taxonomy (``structedit/taxonomies/synthetic.txt``).

- seat: one ``chair_seat`` leaf on top of the legs.
- back (``chair_back``, on the seat's rear edge, ``back_width`` wide, centred):
  0 slab: ``back_surface/back_single_surface``;
  1 H with top and side bars: ``back_frame`` = top bar (height back/5, full width) + two side bars
  (width back_width/10) under it, ``back_surface`` = 5 horizontal bars 0.01 x 0.01 between the side bars;
  2 H with side bars only: two full-height side bars + 3 horizontal surface bars 0.02 x 0.02;
  3 T: a top bar (height back/10) + 4 vertical surface bars 0.01 x 0.01 under it.
- legs: 4 ``leg`` leaves under the seat's corners, from the floor to the seat.
- stretchers (``bar_stretcher``, 0.03 high, 0.6 leg thickness wide, at 0.3 of the leg length):
  0 none; 1 O: front, back, left and right bars between the legs; 2 H: left and right bars plus a
  middle bar across; 3 X: two bars crossing at the centre, rotated +-45 deg about y, reaching the
  leg line of the seat's shorter side.
- arms: 0 none; 1 T; 2 "7". Each arm is its own ``chair_arm`` (armrest + armsupport) at a seat side,
  over the front half of the seat (arm depth = seat depth / 2), its top back_height/2 above the seat.
  Armrest 0.7 x 0.3 leg thicknesses (width x height; T armrests 1.5x wider), support 0.4 leg
  thicknesses square; the T support stands under the armrest's middle, the 7 support at its front.
"""
from __future__ import annotations

import math

import numpy as np

from ..shape import Part
from .layout import STRETCHER_HEIGHT, STRETCHER_LEVEL, STRETCHER_WIDTH_FACTOR, Layout

IDENTITY_QUAT = (1.0, 0.0, 0.0, 0.0)
PLACEHOLDER_BOX = np.array([0, 0, 0, 0, 0, 0, 1, 0, 0, 0], dtype=np.float64)
H_TOP_BAR = 1 / 5  # top bar height / back height (back 1)
T_TOP_BAR = 1 / 10  # top bar height / back height (back 3)
SIDE_BAR = 1 / 10  # side bar width / back width (backs 1 and 2)
BACK_BARS = {1: (5, 0.01), 2: (3, 0.02), 3: (4, 0.01)}  # back -> (number of surface bars, their section)
ARMREST_WIDTH, ARMREST_HEIGHT, ARMSUPPORT_WIDTH = 0.7, 0.3, 0.4  # x leg thickness
T_ARM_WIDEN = 1.5


def leaf(label: str, center, size, quat=IDENTITY_QUAT) -> Part:
    return Part(label, np.concatenate([center, size, quat]).astype(np.float64))


def group(label: str, children: list[Part]) -> Part:
    """An internal node; its box is fitted later from its children."""
    return Part(label, PLACEHOLDER_BOX.copy(), children)


def build_seat(lay: Layout) -> Part:
    p = lay.params
    return leaf("chair_seat", [0, lay.seat_bottom + lay.seat_thickness / 2, 0],
                [p.seat_width, lay.seat_thickness, p.seat_depth])


def build_back(back: int, lay: Layout) -> Part:
    """The ``chair_back`` subtree of back sub-index 0..3."""
    p = lay.params
    w, h, d = p.back_width, lay.back_height, lay.back_depth
    y0 = lay.seat_top
    z = -p.seat_depth / 2 + d / 2  # flush with the seat's rear edge
    if back == 0:
        slab = leaf("back_single_surface", [0, y0 + h / 2, z], [w, h, d])
        return group("chair_back", [group("back_surface", [slab])])
    count, section = BACK_BARS[back]
    top = {1: H_TOP_BAR, 2: 0.0, 3: T_TOP_BAR}[back] * h  # top bar height (0: none)
    frame = []
    if top > 0:
        frame.append(leaf("back_frame_horizontal_bar", [0, y0 + h - top / 2, z], [w, top, d]))
    below = h - top  # height under the top bar
    if back in (1, 2):
        side = SIDE_BAR * w
        frame += [leaf("back_frame_vertical_bar", [sx * (w - side) / 2, y0 + below / 2, z], [side, below, d])
                  for sx in (-1, 1)]
        bar_length = w - 2 * side
        surface = [leaf("back_surface_horizontal_bar", [0, y0 + below * (k + 1) / (count + 1), z],
                        [bar_length, section, section]) for k in range(count)]
    else:
        surface = [leaf("back_surface_vertical_bar", [-w / 2 + w * (k + 1) / (count + 1), y0 + below / 2, z],
                        [section, below, section]) for k in range(count)]
    return group("chair_back", [group("back_surface", surface), group("back_frame", frame)])


def build_legs(lay: Layout) -> list[Part]:
    x, z = lay.leg_offsets
    t, length = lay.leg_thickness, lay.leg_length
    return [leaf("leg", [sx * x, length / 2, sz * z], [t, length, t]) for sx in (-1, 1) for sz in (-1, 1)]


def build_stretchers(stretcher: int, lay: Layout) -> list[Part]:
    """The ``bar_stretcher`` leaves of stretcher sub-index 0..3 (they go under ``chair_base``)."""
    if stretcher == 0:
        return []
    x, z = lay.leg_offsets
    t = lay.leg_thickness
    w, h = STRETCHER_WIDTH_FACTOR * t, STRETCHER_HEIGHT
    y = STRETCHER_LEVEL * lay.leg_length
    gap_x, gap_z = 2 * (x - t / 2), 2 * (z - t / 2)  # clear spans between the legs' inner faces
    sides = [leaf("bar_stretcher", [sx * x, y, 0], [w, h, gap_z]) for sx in (-1, 1)]
    if stretcher == 1:
        return [leaf("bar_stretcher", [0, y, sz * z], [gap_x, h, w]) for sz in (-1, 1)] + sides
    if stretcher == 2:
        return sides + [leaf("bar_stretcher", [0, y, 0], [2 * x - w, h, w])]
    half = math.radians(45) / 2
    length = 2 * math.sqrt(2) * min(x, z)
    return [leaf("bar_stretcher", [0, y, 0], [length, h, w], (math.cos(half), 0.0, sign * math.sin(half), 0.0))
            for sign in (1, -1)]


def build_arms(arm: int, lay: Layout) -> list[Part]:
    """Two ``chair_arm`` subtrees (left, right) for arm sub-index 1 (T) or 2 (7); none for 0."""
    if arm == 0:
        return []
    p = lay.params
    t = lay.leg_thickness
    rest_w = ARMREST_WIDTH * t * (T_ARM_WIDEN if arm == 1 else 1.0)
    rest_h, support_w = ARMREST_HEIGHT * t, ARMSUPPORT_WIDTH * t
    depth = p.seat_depth / 2
    top = lay.seat_top + p.back_height / 2
    rest_z = p.seat_depth / 2 - depth / 2  # front half of the seat
    support_z = rest_z if arm == 1 else p.seat_depth / 2 - support_w / 2
    support_h = top - rest_h - lay.seat_top
    arms = []
    for sx in (-1, 1):
        x = sx * (p.seat_width - rest_w) / 2
        rest = leaf("armrest", [x, top - rest_h / 2, rest_z], [rest_w, rest_h, depth])
        support = leaf("armsupport", [x, lay.seat_top + support_h / 2, support_z], [support_w, support_h, support_w])
        arms.append(group("chair_arm", [rest, support]))
    return arms
