"""Tables in PartNet's table hierarchy (``structedit/taxonomies/partnet_table.txt``), all
``regular_table`` as the ShapeAssembly import makes them.

table -> regular_table -> tabletop (tabletop_surface: one board, a board inside 2 or 4 edge bars,
3-7 boards, or glass, alone, on a board or in a frame of surface bars; rectangular, rounded, round or oval; optional tabletop_frame: 4 apron bars, or one ring
under a round top; optional 2 tabletop_dropleaf) and table_base of one subtype:
regular_leg_base (3-6 legs of any ``parts.LEG_STYLES``, bar_stretchers at one or two levels, runners
of trestle legs, a circular_stretcher, feet or casters), star_leg_base (3-6 spokes and a central_support), pedestal_base
(1 column, or 2 under a long top, on pedestal discs or domes, sometimes tabletop_connector plates), drawer_base (a desk: legs
(on feet or casters, a front modesty panel) or side panels (a back panel, a bottom panel), 1-4
drawers in a row or a side stack, or a door, a shelf, a keyboard tray, mounting rails). The
front faces +z.
"""
from __future__ import annotations

import numpy as np

from . import meshes as m
from .assembly import Node, group, leaf
from .parts import FOOT_STYLES, HANDLE_STYLES, LEG_STYLES, caster, drawer, foot, handle, leg, panel

BASES = ("regular", "star", "pedestal", "drawer")
BASE_WEIGHTS = (0.5, 0.12, 0.16, 0.22)


def build_table(rng: np.random.Generator) -> Node:
    """One random table (see the module docstring); the floor is y = 0."""
    base = str(rng.choice(BASES, p=BASE_WEIGHTS))
    round_top = base in ("star", "pedestal") and rng.random() < 0.6 or base == "regular" and rng.random() < 0.2
    kind = "coffee" if rng.random() < 0.25 else "dining"
    W = rng.uniform(0.6, 1.2) if kind == "coffee" else rng.uniform(0.7, 2.0)
    D = W * rng.uniform(0.9, 1.0) if round_top else min(W, rng.uniform(0.45, 1.0))
    c = {"W": W, "D": D, "H": rng.uniform(0.35, 0.5) if kind == "coffee" else rng.uniform(0.65, 0.8),
         "tt": rng.uniform(0.015, 0.06), "round": round_top, "base": base}
    top = build_top(c, rng)
    builders = {"regular": _leg_base, "star": _star_base, "pedestal": _pedestal_base, "drawer": _drawer_base}
    return group("table", [group("regular_table", [top, group("table_base", [builders[base](c, rng)])])])


def _top_solid(c: dict, thickness: float, y: float) -> m.Solid:
    """The top's outline (round/oval disc, rounded or sharp rectangle) as a slab centred at height ``y``."""
    W, D = c["W"], c["D"]
    if c["round"]:
        return m.disc(W / 2, thickness, centre=(0, y, 0), scale_xz=(1.0, D / W))
    if c.get("corner", 0) > 0:
        return m.rounded_box((W, thickness, D), min(c["corner"], thickness / 2.01), (0, y, 0))
    return m.box((W, thickness, D), (0, y, 0))


def build_top(c: dict, rng: np.random.Generator) -> Node:
    W, D, H, tt = c["W"], c["D"], c["H"], c["tt"]
    y = H - tt / 2
    c["corner"] = rng.uniform(0.003, 0.03) if rng.random() < 0.3 else 0.0
    style = str(rng.choice(("board", "boards", "glass"), p=(0.62, 0.2, 0.18)))
    if style == "boards" and c["round"]:
        style = "board"
    if style == "board" and not c["round"] and rng.random() < 0.2:  # a board inside edge bars (2 or 4)
        b = rng.uniform(0.02, 0.06)
        ends = rng.random() < 0.6
        inner_w = W - 2 * b if ends else W
        surface = [leaf("board", m.box((inner_w, tt, D - 2 * b), (0, y, 0)))]
        surface += [leaf("bar", m.box((W, tt, b), (0, y, s * (D / 2 - b / 2)))) for s in (-1, 1)]
        if ends:
            surface += [leaf("bar", m.box((b, tt, D - 2 * b), (s * (W / 2 - b / 2), y, 0))) for s in (-1, 1)]
    elif style == "board":
        surface = [leaf("board", _top_solid(c, tt, y))]
    elif style == "boards":
        n = int(rng.integers(3, 8))
        gap = rng.uniform(0.0, 0.02)
        w = (D - (n - 1) * gap) / n
        surface = [leaf("board", m.box((W, tt, w), (0, y, -D / 2 + w / 2 + i * (w + gap)))) for i in range(n)]
    else:
        gt = rng.uniform(0.006, 0.015)
        surface = [leaf("glass", _top_solid(c, gt, H - gt / 2))]
        if rng.random() < 0.2:  # a glass sheet laid on a board
            surface.append(leaf("board", _top_solid(c, tt, H - gt - tt / 2)))
            c["tt"] = tt + gt
        elif not c["round"] and rng.random() < 0.6:  # a frame of surface bars round the glass
            b = rng.uniform(0.02, 0.05)
            yb = H - gt - tt / 2
            surface += [leaf("bar", m.box((W, tt, b), (0, yb, s * (D / 2 - b / 2)))) for s in (-1, 1)]
            surface += [leaf("bar", m.box((b, tt, D - 2 * b), (s * (W / 2 - b / 2), yb, 0))) for s in (-1, 1)]
            c["tt"] = tt + gt
        else:
            c["tt"] = gt
    children = [group("tabletop_surface", surface)]
    top_bottom = H - c["tt"]
    c["inset"] = rng.uniform(0.02, 0.12) * min(W, D)
    if rng.random() < (0.5 if c["base"] in ("regular", "drawer") else 0.25):
        h = rng.uniform(0.04, 0.12)
        t = rng.uniform(0.015, 0.03)
        yb = top_bottom - h / 2
        if c["round"]:
            r = W / 2 - c["inset"]
            a = np.linspace(0, 2 * np.pi, 33)
            path = np.stack([r * np.sin(a), np.full_like(a, yb), r * np.cos(a) * D / W], 1)
            bars = [leaf("bar", m.sweep(path, m.rect(h, t), hint=(0, 1, 0)))]
        else:
            x, z = W / 2 - c["inset"], D / 2 - c["inset"]
            bars = [leaf("bar", m.box((2 * x, h, t), (0, yb, s * (z - t / 2)))) for s in (-1, 1)]
            bars += [leaf("bar", m.box((t, h, 2 * z - 2 * t), (s * (x - t / 2), yb, 0))) for s in (-1, 1)]
        children.append(group("tabletop_frame", bars))
        c["apron"] = h
    if not c["round"] and c["base"] != "drawer" and rng.random() < 0.07:  # hanging leaves at the sides
        drop = rng.uniform(0.15, 0.3)
        children += [leaf("tabletop_dropleaf", m.box((tt, drop, D * 0.9), (s * (W / 2 + tt / 2), H - drop / 2, 0)))
                     for s in (-1, 1)]
    return group("tabletop", children)


def _corner_points(c: dict, n: int, inset: float, rng: np.random.Generator) -> list[np.ndarray]:
    """Floor-level (x, 0, z) points of ``n`` legs: round tables on a circle, others at the corners
    (a 5th and 6th leg in the middle of the long sides)."""
    W, D = c["W"], c["D"]
    if c["round"] or n == 3:
        phase = rng.uniform(0, np.pi / 2)
        r = min(W, D) / 2 - inset
        return [np.array([r * np.sin(phase + 2 * np.pi * i / n) * W / min(W, D), 0,
                          r * np.cos(phase + 2 * np.pi * i / n) * D / min(W, D)]) for i in range(n)]
    x, z = W / 2 - inset, D / 2 - inset
    pts = [(-x, 0, z), (x, 0, z), (-x, 0, -z), (x, 0, -z)]
    if n >= 5:
        pts.append((0, 0, z))
    if n == 6:
        pts.append((0, 0, -z))
    return [np.array(p, float) for p in pts]


def _leg_base(c: dict, rng: np.random.Generator) -> Node:
    top_y = c["H"] - c["tt"]
    n = int(rng.integers(3, 6)) if c["round"] else int(rng.choice((4, 4, 4, 5, 6)) if c["W"] > 1.4 else 4)
    t = rng.uniform(0.03, 0.08)
    style = str(rng.choice(LEG_STYLES))
    trestle = not c["round"] and n == 4 and rng.random() < 0.12
    inset = max(c["inset"], t)
    tops = _corner_points(c, n, inset, rng)
    splay = rng.uniform(0.0, 0.08) if rng.random() < 0.3 else 0.0
    ground = 0.0
    end = str(rng.choice(("none", "none", "none", "foot", "caster"))) if 2 * n <= 10 else "none"
    wheel_r = rng.uniform(0.02, 0.035)
    if trestle:
        end = "none"
        ground = rng.uniform(0.03, 0.06)
    if end == "foot":
        ground = rng.uniform(0.01, 0.03)
    elif end == "caster":
        ground = 2.2 * wheel_r
    bottoms = [p + splay * np.array([np.sign(p[0]), 0, np.sign(p[2])]) + [0, ground, 0] for p in tops]
    children = [leaf("leg", leg(style, p + [0, top_y, 0], b, t, (np.sign(p[0]) or 1.0, np.sign(p[2])), rng))
                for p, b in zip(tops, bottoms)]
    if end == "foot":
        fs = str(rng.choice(FOOT_STYLES))
        children += [leaf("foot", foot(fs, (b[0], 0, b[2]), t * 1.4, ground)) for b in bottoms]
    elif end == "caster":
        children += [caster(b, wheel_r, rng, heading=float(rng.uniform(0, np.pi))) for b in bottoms]
    if trestle:  # runners on the floor join the front and back legs of each side
        for i, j in ((0, 2), (1, 3)):
            a, b = bottoms[i], bottoms[j]
            children.append(leaf("runner", m.box((t * 1.2, ground, abs(a[2] - b[2]) + 2 * t),
                                                 ((a[0] + b[0]) / 2, ground / 2, 0))))
    level = rng.uniform(0.08, 0.4) * top_y
    bw = t * rng.uniform(0.4, 0.8)

    def at(i: int, height: float | None = None) -> np.ndarray:
        """The point of leg ``i``'s axis at ``height`` (default: the stretcher level)."""
        top, bottom = tops[i] + [0, top_y, 0], bottoms[i]
        return bottom + ((level if height is None else height) - bottom[1]) / (top[1] - bottom[1]) * (top - bottom)

    room = 10 - len(children)  # at least 2: 6 legs have no feet
    if c["round"] and n >= 3 and rng.random() < 0.3 and room:
        r = np.mean([np.hypot(*at(i)[[0, 2]]) for i in range(n)])
        a = np.linspace(0, 2 * np.pi, 33)
        path = np.stack([r * np.sin(a), np.full_like(a, level), r * np.cos(a)], 1)
        children.append(leaf("circular_stretcher", m.sweep(path, m.circle(bw / 2, 8), hint=(0, 1, 0))))
    elif rng.random() < 0.6 and room:
        if c["round"] or n == 3:
            pairs = [(i, (i + 1) % n) for i in range(n)] if rng.random() < 0.5 else []
            bars = [m.bar(at(i), at(j), bw, round_=True) for i, j in pairs]
            if not bars:  # spokes to a middle hub
                hub = np.array([0, level, 0])
                bars = [m.bar(at(i), hub, bw, round_=True) for i in range(n)]
        else:
            pairs = {"left": (0, 2), "right": (1, 3), "front": (0, 1), "back": (2, 3)}
            chosen = [k for k in pairs if rng.random() < 0.5] or ["left", "right"]
            bars = [m.bar(at(pairs[k][0]), at(pairs[k][1]), bw) for k in chosen]
            if "left" in chosen and "right" in chosen and "front" not in chosen and "back" not in chosen:
                bars.append(m.bar((at(0) + at(2)) / 2, (at(1) + at(3)) / 2, bw))
            if rng.random() < 0.25:  # a second, upper ring of rails
                high = top_y * rng.uniform(0.6, 0.85)
                bars += [m.bar(at(pairs[k][0], high), at(pairs[k][1], high), bw) for k in pairs if rng.random() < 0.6]
        children += [leaf("bar_stretcher", b) for b in bars[:room]]
    if rng.random() < 0.1 and len(children) + n <= 10:  # mounting blocks under the top
        children += [leaf("tabletop_connector", m.box((t * 1.6, 0.02, t * 1.6), p + [0, top_y - 0.01, 0]))
                     for p in tops]
    return group("regular_leg_base", children)


def _star_base(c: dict, rng: np.random.Generator) -> Node:
    top_y = c["H"] - c["tt"]
    n = int(rng.integers(3, 7))
    reach = min(c["W"], c["D"]) / 2 * rng.uniform(0.5, 0.9)
    hub_y = rng.uniform(0.03, 0.15)
    t = rng.uniform(0.03, 0.06)
    col_r = rng.uniform(0.03, 0.08)
    legs = []
    for i in range(n):
        a = 2 * np.pi * i / n + np.pi / n
        zz = np.linspace(0, reach, 8)
        drop = (hub_y - t / 2) * (zz / reach) ** rng.uniform(1, 3)
        path = np.stack([np.zeros_like(zz), hub_y - drop, zz], 1)
        legs.append(leaf("leg", m.sweep(path, m.rect(t, t), hint=(0, 1, 0), scales=np.linspace(1, 0.6, 8),
                                       rotation=m.rot_y(a))))
    column = m.frustum(col_r * rng.uniform(0.8, 1.3), col_r, top_y - hub_y + t / 2, 24,
                       centre=(0, (top_y + hub_y - t / 2) / 2, 0))
    return group("star_leg_base", [group("star_leg_set", legs), leaf("central_support", column)])


def _pedestal_base(c: dict, rng: np.random.Generator) -> Node:
    """One column on a disc or dome foot, or two under a long rectangular top; optional plates
    (tabletop_connector) under the top."""
    top_y = c["H"] - c["tt"]
    two = not c["round"] and c["W"] > 1.1 and rng.random() < 0.5
    r_foot = (c["D"] if two else min(c["W"], c["D"])) / 2 * rng.uniform(0.4, 0.8)
    h_foot = rng.uniform(0.02, 0.08)
    dome = rng.random() < 0.4
    scale = (1.0, 1.0) if c["round"] or two else (1.0, c["D"] / c["W"])
    connector = rng.uniform(0.015, 0.04) if rng.random() < 0.4 else 0.0
    r_col = rng.uniform(0.04, 0.12)
    profile = str(rng.choice(("cylinder", "taper", "vase")))
    columns, feet, plates = [], [], []
    for x in ((-c["W"] / 2 + r_foot * 1.1, c["W"] / 2 - r_foot * 1.1) if two else (0.0,)):
        if dome:
            feet.append(leaf("pedestal", m.revolved([(0, 0), (r_foot, 0), (r_foot * 0.9, h_foot), (0.25 * r_foot, 2 * h_foot),
                                                     (0, 2 * h_foot)], 32, centre=(x, 0, 0))))
        else:
            feet.append(leaf("pedestal", m.disc(r_foot, h_foot, centre=(x, h_foot / 2, 0), scale_xz=scale)))
        y0 = 2 * h_foot if dome else h_foot
        if connector:
            plates.append(leaf("tabletop_connector", m.disc(r_foot * 0.6, connector, centre=(x, top_y - connector / 2, 0))))
        col_h = top_y - connector - y0
        if profile == "vase":
            column = m.revolved([(0, 0), (r_col * 1.4, 0), (r_col * 0.7, col_h * 0.3), (r_col * 1.1, col_h * 0.7),
                                 (r_col * 0.8, col_h), (0, col_h)], 24, centre=(x, y0, 0))
        else:
            column = m.frustum(r_col * (1.6 if profile == "taper" else 1.0), r_col, col_h, 24, centre=(x, y0 + col_h / 2, 0))
        columns.append(leaf("central_support", column))
    return group("pedestal_base", columns + feet + plates)


def _drawer_base(c: dict, rng: np.random.Generator) -> Node:
    """A desk or console: legs or side panels, drawers under the top or in a side stack, a shelf."""
    W, D = c["W"], c["D"]
    top_y = c["H"] - c["tt"]
    t = rng.uniform(0.02, 0.05)
    inset = rng.uniform(0.0, 0.05)
    x, zf, zb = W / 2 - inset, D / 2 - inset, -D / 2 + inset
    children: list[Node] = []
    sides = rng.random() < 0.45
    handle_style = str(rng.choice(HANDLE_STYLES))
    if sides:
        children += [leaf("vertical_side_panel", panel([s * x - t / 2, 0, zb], [s * x + t / 2, top_y, zf])) for s in (-1, 1)]
        if rng.random() < 0.6:
            children.append(leaf("back_panel", panel([-x + t / 2, top_y * rng.uniform(0.3, 0.6), zb],
                                                     [x - t / 2, top_y, zb + t])))
    else:
        lt = rng.uniform(0.03, 0.07)
        style = str(rng.choice(LEG_STYLES[:4]))
        ends = str(rng.choice(("none", "none", "foot", "caster")))
        wheel_r = rng.uniform(0.02, 0.03)
        ground = {"none": 0.0, "foot": rng.uniform(0.01, 0.03), "caster": 2.2 * wheel_r}[ends]
        for px, pz in ((-x + lt / 2, zf - lt / 2), (x - lt / 2, zf - lt / 2), (-x + lt / 2, zb + lt / 2), (x - lt / 2, zb + lt / 2)):
            children.append(leaf("leg", leg(style, (px, top_y, pz), (px, ground, pz), lt, rng=rng)))
            if ends == "foot":
                children.append(leaf("foot", foot("cylinder", (px, 0, pz), lt * 1.2, ground)))
            elif ends == "caster":
                children.append(caster((px, ground, pz), wheel_r, rng))
        if rng.random() < 0.15:  # a modesty panel between the front legs
            children.append(leaf("vertical_front_panel", panel([-x + lt, top_y * 0.45, zf - lt / 2 - 0.01],
                                                               [x - lt, top_y * 0.8, zf - lt / 2])))
    if sides and rng.random() < 0.3:
        children.append(leaf("bottom_panel", panel([-x + t / 2, 0, zb], [x - t / 2, 0.03, zf])))
    if rng.random() < 0.1 and len(children) < 8:  # mounting rails under the top
        children.append(leaf("tabletop_connector", panel([-x, top_y - 0.02, zb + 0.05], [x, top_y, zb + 0.1])))
    inner = x - t / 2 if sides else x - 0.07
    layout = str(rng.choice(("row", "stack", "none")))
    room = 10 - len(children) - 2  # keep room for a shelf and one more part
    if room < 2:
        layout = "none"
    if layout == "row":
        n = int(min(rng.integers(1, 4), room))
        h = rng.uniform(0.08, 0.16)
        w = 2 * inner / n
        for i in range(n):
            lo = [-inner + i * w + 0.004, top_y - h, zb + 0.05]
            hi = [-inner + (i + 1) * w - 0.004, top_y - 0.004, zf]
            children.append(drawer(lo, hi, rng, int(rng.integers(0, 3)) if w > 0.3 else 1, handle_style, rng.random() < 0.3))
    elif layout == "stack":  # a drawer stack or a door at one side, closed by an inner panel
        sw = min(rng.uniform(0.3, 0.5), inner)
        side = 1 if rng.random() < 0.5 else -1
        x_in = side * (inner - sw)
        lo_x, hi_x = sorted((x_in, side * inner))
        children.append(leaf("vertical_divider_panel" if sides else "vertical_side_panel",
                             panel([x_in - t / 2, 0.02 if sides else 0.1, zb], [x_in + t / 2, top_y, zf])))
        bottom = 0.02 if sides else 0.1
        if rng.random() < 0.3:
            door = panel([lo_x, bottom, zf - 0.02], [hi_x, top_y - 0.004, zf])
            hx = hi_x - 0.04 if side < 0 else lo_x + 0.04
            children.append(group("cabinet_door", [leaf("cabinet_door_surface", door),
                                                   leaf("handle", handle(handle_style, (hx, top_y * 0.7, zf), 0.12, rng,
                                                                         vertical=True))]))
        else:
            n = int(min(rng.integers(2, 5), room - 1))
            h = (top_y - bottom) / n
            for i in range(n):
                lo = [lo_x, bottom + i * h + 0.004, zb + 0.05]
                hi = [hi_x, bottom + (i + 1) * h - 0.004, zf]
                children.append(drawer(lo, hi, rng, 1, handle_style, rng.random() < 0.3))
    if len(children) < 10 and rng.random() < 0.5:
        sy = rng.uniform(0.08, 0.3)
        children.append(leaf("shelf", panel([-inner, sy, zb + 0.02], [inner, sy + t * 0.7, zf - 0.02])))
    if sides and len(children) < 10 and rng.random() < 0.2:
        children.append(leaf("bar_stretcher", m.bar((-x, 0.08, 0), (x, 0.08, 0), 0.04)))
    if len(children) < 10 and rng.random() < 0.12 and layout != "row":
        tray = m.box((inner * 1.2, 0.015, D * 0.5), (0, top_y - 0.08, zf - D * 0.25))
        children.append(group("keyboard_tray", [leaf("keyboard_tray_surface", tray)]))
    return group("drawer_base", children)
