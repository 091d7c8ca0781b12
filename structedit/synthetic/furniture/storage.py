"""Storage furniture in PartNet's hierarchy (``structedit/taxonomies/partnet_storage.txt``), all
``cabinet`` as the ShapeAssembly import makes them.

storage_furniture -> cabinet -> cabinet_frame (2 vertical_side_panel, top_panel, bottom_panel,
back_panel, a vertical_divider_panel between columns, sometimes face-frame bars or a kick-plate
vertical_front_panel), and the front
split into 1-3 columns, each a stack of 1-5 drawers (drawer -> drawer_box -> drawer_front [+ sides,
bottom, back] + 0-2 handles), a cabinet_door (surface + handle, sometimes 2 hinges; two columns of doors make a pair)
with 0-3 shelves behind it, or 1-4 open shelves; at most 10 children per node as StructureNet's
lists. Optional countertop, mirror (surface + frame) on dressers, and cabinet_base: foot_base
(4-6 feet of any ``parts.FOOT_STYLES`` or short legs, or casters) or panel_base (plinth:
base_side_panel boards round the bottom). The front faces +z.
"""
from __future__ import annotations

import numpy as np

from . import meshes as m
from .assembly import Node, group, leaf
from .parts import FOOT_STYLES, HANDLE_STYLES, caster, drawer, foot, handle, leg, panel

COLUMN_KINDS = ("drawers", "door", "open")


def build_storage(rng: np.random.Generator) -> Node:
    """One random cabinet (see the module docstring); the floor is y = 0."""
    W = rng.uniform(0.4, 1.8)
    D = rng.uniform(0.3, 0.65)
    H = rng.uniform(0.4, 2.0)
    t = rng.uniform(0.012, 0.03)
    base_kind = str(rng.choice(("none", "feet", "legs", "casters", "panel"), p=(0.3, 0.25, 0.15, 0.1, 0.2)))
    base_h = {"none": 0.0, "feet": rng.uniform(0.02, 0.06), "legs": rng.uniform(0.1, 0.3),
              "casters": rng.uniform(0.05, 0.08), "panel": rng.uniform(0.04, 0.12)}[base_kind]
    y0, y1 = base_h, base_h + H
    x = W / 2
    zb, zf = -D / 2, D / 2
    frame = [leaf("vertical_side_panel", panel([s * x - (t if s > 0 else 0), y0, zb], [s * x + (0 if s > 0 else t), y1, zf]))
             for s in (-1, 1)]
    frame.append(leaf("top_panel", panel([-x + t, y1 - t, zb], [x - t, y1, zf])))
    frame.append(leaf("bottom_panel", panel([-x + t, y0, zb], [x - t, y0 + t, zf])))
    if rng.random() < 0.85:
        frame.append(leaf("back_panel", panel([-x + t, y0 + t, zb], [x - t, y1 - t, zb + t * 0.5])))
    n_cols = int(rng.choice((1, 2, 3), p=(0.45, 0.4, 0.15))) if W > 0.6 else 1
    inner_lo, inner_hi = -x + t, x - t
    col_w = (inner_hi - inner_lo - (n_cols - 1) * t) / n_cols
    cols = [(inner_lo + i * (col_w + t), inner_lo + i * (col_w + t) + col_w) for i in range(n_cols)]
    for lo, _ in cols[1:]:
        frame.append(leaf("vertical_divider_panel", panel([lo - t, y0 + t, zb + t], [lo, y1 - t, zf])))
    if rng.random() < 0.1 and len(frame) < 10:  # a fixed front board over the bottom panel (a kick plate)
        frame.append(leaf("vertical_front_panel", panel([-x + t, y0, zf - t], [x - t, y0 + t + 0.05, zf])))
        y0 += 0.05  # the front's openings start above it
    if rng.random() < 0.15:  # a face frame: bars along the front edges
        b = rng.uniform(0.015, 0.03)
        frame.append(leaf("frame_horizontal_bar", panel([-x + t, y1 - t - b, zf], [x - t, y1 - t, zf + b])))
        frame.append(leaf("frame_horizontal_bar", panel([-x + t, y0 + t, zf], [x - t, y0 + t + b, zf + b])))
        if len(frame) <= 8:
            frame += [leaf("frame_vertical_bar", panel([s * (x - t) - b / 2 * (1 + s), y0, zf], [s * (x - t) + b / 2 * (1 - s), y1, zf + b]))
                      for s in (-1, 1)][: 10 - len(frame)]

    extras = []
    if rng.random() < 0.15:
        over = rng.uniform(0.0, 0.04)
        extras.append(leaf("countertop", m.box((W + 2 * over, rng.uniform(0.02, 0.05), D + over),
                                               (0, y1 + 0.015, over / 2))))
    if H < 1.1 and W > 0.7 and rng.random() < 0.1:  # a dresser mirror
        mw, mh = W * rng.uniform(0.4, 0.8), rng.uniform(0.4, 0.8)
        my = y1 + 0.04 + (0.03 if extras else 0)
        extras.append(group("mirror", [
            leaf("mirror_surface", m.box((mw, mh, 0.01), (0, my + mh / 2, zb + 0.03))),
            leaf("mirror_frame", m.sweep(_rect_loop(mw, mh, my, zb + 0.03), m.circle(0.015, 8), hint=(0, 0, 1)))]))
    base = _base(base_kind, W, D, base_h, rng)
    budget = 10 - 1 - len(extras) - (base is not None)  # what the front may add to the cabinet
    handle_style = str(rng.choice(HANDLE_STYLES))
    front = _front(cols, y0 + t, y1 - t, zb + t, zf, budget, handle_style, rng)
    children = [group("cabinet_frame", frame)] + front + extras + ([base] if base is not None else [])
    return group("storage_furniture", [group("cabinet", children)])


def _rect_loop(w: float, h: float, y: float, z: float) -> np.ndarray:
    """A closed rectangle path round a ``w`` x ``h`` mirror standing on ``y`` at depth ``z``."""
    corners = np.array([(-w / 2, y, z), (-w / 2, y + h, z), (w / 2, y + h, z), (w / 2, y, z), (-w / 2, y, z)])
    return np.concatenate([np.linspace(corners[i], corners[i + 1], 4)[:-1] for i in range(4)] + [corners[:1]])


def _front(cols: list[tuple[float, float]], lo: float, hi: float, back: float, front: float, budget: int,
           handle_style: str, rng: np.random.Generator) -> list[Node]:
    """Drawers, doors and shelves filling the columns, at most ``budget`` nodes in all."""
    kinds = [str(rng.choice(COLUMN_KINDS, p=(0.4, 0.4, 0.2))) for _ in cols]
    room = budget
    nodes: list[Node] = []
    for i, ((x0, x1), kind) in enumerate(zip(cols, kinds)):
        left_cols = len(cols) - i - 1
        share = max(1, room - left_cols)
        if kind == "drawers":
            n = int(min(rng.integers(1, 6), share))
            h = (hi - lo) / n
            handles = int(rng.integers(0, 3)) if x1 - x0 > 0.45 else int(rng.integers(0, 2))
            box_parts = rng.random() < 0.25
            for k in range(n):
                nodes.append(drawer([x0 + 0.003, lo + k * h + 0.003, back], [x1 - 0.003, lo + (k + 1) * h - 0.003, front],
                                    rng, handles, handle_style, box_parts))
            room -= n
            continue
        shelves = int(min(rng.integers(0, 4) if kind == "door" else rng.integers(1, 5), share - (kind == "door")))
        for k in range(shelves):
            y = lo + (k + 1) * (hi - lo) / (shelves + 1)
            nodes.append(leaf("shelf", panel([x0, y - 0.01, back], [x1, y + 0.01, front - 0.025])))
        room -= shelves
        if kind == "door":
            thick = rng.uniform(0.012, 0.025)
            surface = m.box((x1 - x0 - 0.004, hi - lo - 0.004, thick), ((x0 + x1) / 2, (lo + hi) / 2, front - thick / 2))
            hinge_right = i % 2 == 1 if len(cols) > 1 else rng.random() < 0.5
            hx = x0 + 0.04 if hinge_right else x1 - 0.04
            hy = (lo + hi) / 2 + (hi - lo) * rng.uniform(-0.1, 0.3)
            door = [leaf("cabinet_door_surface", surface)]
            if rng.random() < 0.2:  # two hinge barrels on the hinge side
                hinge_x = x1 - 0.004 if hinge_right else x0 + 0.004
                door += [leaf("hinge", m.cylinder(0.006, 0.05, 8, centre=(hinge_x, y, front + 0.003)))
                         for y in (lo + 0.1 * (hi - lo), hi - 0.1 * (hi - lo))]
            if rng.random() < 0.9:
                door.append(leaf("handle", handle(handle_style, (hx, hy, front), min(0.2, (hi - lo) * 0.3), rng,
                                                  vertical=rng.random() < 0.7)))
            nodes.append(group("cabinet_door", door))
            room -= 1
    return nodes


def _base(kind: str, W: float, D: float, h: float, rng: np.random.Generator) -> Node | None:
    if kind == "none":
        return None
    x, z = W / 2, D / 2
    if kind == "panel":
        t = rng.uniform(0.012, 0.025)
        inset = rng.uniform(0.0, 0.04)
        boards = [leaf("base_side_panel", panel([-x + inset, 0, z - inset - t], [x - inset, h, z - inset]))]
        boards += [leaf("base_side_panel", panel([s * (x - inset) - (t if s > 0 else 0), 0, -z + inset],
                                                 [s * (x - inset) + (0 if s > 0 else t), h, z - inset - t])) for s in (-1, 1)]
        if rng.random() < 0.5:
            boards.append(leaf("base_side_panel", panel([-x + inset + t, 0, -z + inset], [x - inset - t, h, -z + inset + t])))
        if rng.random() < 0.3:
            boards.append(leaf("bottom_panel", panel([-x + inset + t, h - 0.015, -z + inset + t], [x - inset - t, h, z - inset - t])))
        return group("cabinet_base", [group("panel_base", boards)])
    size = rng.uniform(0.03, 0.07)
    n = 6 if W > 1.2 and kind != "casters" and rng.random() < 0.5 else 4
    xs = [-x + size, x - size] + ([0.0] if n == 6 else [])
    spots = [(px, pz) for pz in (z - size, -z + size) for px in xs]
    if kind == "casters":
        r = h / 2.2
        return group("cabinet_base", [group("foot_base", [caster((px, h, pz), r, rng, heading=float(rng.uniform(0, np.pi)))
                                                          for px, pz in spots])])
    if kind == "legs":
        style = str(rng.choice(("square", "round", "tapered_square", "tapered_round")))
        feet = [leaf("foot", leg(style, (px, h, pz), (px, 0, pz), size, rng=rng)) for px, pz in spots]
    else:
        style = str(rng.choice(FOOT_STYLES))
        feet = [leaf("foot", foot(style, (px, 0, pz), size * 1.5, h)) for px, pz in spots]
    return group("cabinet_base", [group("foot_base", feet)])
