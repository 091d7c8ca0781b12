"""Chairs in PartNet's chair hierarchy (``structedit/taxonomies/partnet_chair.txt``).

chair -> chair_seat (seat_surface: one surface (board, cushion, dished shell) or 3-9 slats;
optional seat_frame bars or one holistic tube frame, and a seat_support plate), chair_back (back_surface: one surface (board,
curved shell, cushion), 2-7 vertical or 2-6 horizontal slats; back_frame: side posts and rails or one
bent-tube holistic frame; back_connector bars or a back_support spine on office backs), optional chair_head (headrest +
head_connector), 0 or 2 chair_arm (bars: horizontal + 1-2 near-vertical, sometimes an arm_connector to the
back and a writing tablet on the right; sofa-style blocks; bent-tube holistic frames), chair_base of one subtype, optional footrest (chair_seat/seat_surface [+ seat_support] + chair_base). Bases: regular_leg_base (4 legs of any ``parts.LEG_STYLES``, splayed or not, with
0-4 bar_stretchers or feet, runners (sled) or rockers), star_leg_base (4-6 spokes with or
without casters, a central_support, sometimes a mechanical_control lever and knob), pedestal_base
(a column on a disc or dome) and foot_base (4 short feet under a low seat). The back tilts back by
0-17 degrees about the rear edge of the seat. A share ``STOOL_SHARE`` of the chairs on regular, star
and pedestal bases are stools: no back, head or arms (PartNet's chairs hold such backless ones, most on
regular legs), ``BAR_STOOL_SHARE`` of them bar stools. The front faces +z.
"""
from __future__ import annotations

import numpy as np

from . import meshes as m
from .assembly import Node, group, leaf
from .parts import FOOT_STYLES, LEG_STYLES, caster, foot, leg

BASES = ("regular", "star", "pedestal", "sled", "rocker", "foot")
BASE_WEIGHTS = (0.42, 0.2, 0.12, 0.1, 0.06, 0.1)
STOOL_SHARE = 0.15  # of the chairs on regular, star and pedestal bases: about 11% of all chairs
BAR_STOOL_SHARE = 0.4  # of the stools: seat 0.6-0.82 high, taller than wide (a fifth of PartNet's stools are)


def build_chair(rng: np.random.Generator) -> Node:
    """One random chair (see the module docstring); the floor is y = 0."""
    base_kind = str(rng.choice(BASES, p=BASE_WEIGHTS))
    c = {
        "W": rng.uniform(0.42, 0.66), "D": rng.uniform(0.4, 0.6), "H": rng.uniform(0.38, 0.52),
        "ts": rng.uniform(0.02, 0.1), "base": base_kind,
    }
    if base_kind == "foot":  # a low, thick seat block on short feet
        c["foot_h"] = rng.uniform(0.015, 0.04)
        c["ts"] = c["H"] - c["foot_h"]
    children = [build_seat(c, rng)]
    back = build_back(c, rng)
    children.insert(0, back)
    if base_kind in ("star", "pedestal") and rng.random() < 0.35:
        children.insert(0, build_head(c, rng))
    if rng.random() < (0.75 if base_kind == "foot" else 0.4):
        children += build_arms(c, rng)
    children.append(build_base(c, rng))
    if base_kind in ("regular", "pedestal") and rng.random() < 0.08:
        children.append(build_footrest(c, rng))
    if base_kind in ("regular", "star", "pedestal") and rng.random() < STOOL_SHARE:  # drawn last: chairs stay the same
        children = [child for child in children if child.label not in ("chair_back", "chair_head", "chair_arm")]
        if rng.random() < BAR_STOOL_SHARE:  # a bar stool: a small seat high up, seat and base built again
            c.update(W=rng.uniform(0.3, 0.45), D=rng.uniform(0.3, 0.45), H=rng.uniform(0.6, 0.82),
                     ts=rng.uniform(0.03, 0.08))
            c.pop("support_h", None)
            children = [build_seat(c, rng), build_base(c, rng)]
    return group("chair", children)


def _seat_surface(c: dict, rng: np.random.Generator) -> list[Node]:
    W, D, H, ts = c["W"], c["D"], c["H"], c["ts"]
    centre = np.array([0, H - ts / 2, 0])
    style = rng.choice(("board", "cushion", "shell", "slats"), p=(0.3, 0.4, 0.15, 0.15))
    if c["base"] == "foot":
        style = "cushion"
    c["seat_style"] = style
    if style == "board":
        return [leaf("seat_single_surface", m.box((W, ts, D), centre))]
    if style == "cushion":
        return [leaf("seat_single_surface", m.rounded_box((W, ts, D), ts * rng.uniform(0.2, 0.5), centre))]
    if style == "shell":  # dished: a slab bent along z, its front and rear raised
        sag = rng.uniform(0.02, 0.06)
        z = np.linspace(-D / 2, D / 2, 9)
        path = np.stack([np.zeros_like(z), H - ts / 2 + sag * (2 * z / D) ** 2 - sag, z], 1)
        return [leaf("seat_single_surface", m.sweep(path, m.rect(W, ts), hint=(1, 0, 0)))]
    n = int(rng.integers(3, 10))
    gap = rng.uniform(0.1, 0.5)
    along_z = rng.random() < 0.5
    span = W if along_z else D
    w = span / (n + (n - 1) * gap)
    bars = []
    for i in range(n):
        o = -span / 2 + w / 2 + i * w * (1 + gap)
        size, at = ((w, ts, D), (o, H - ts / 2, 0)) if along_z else ((W, ts, w), (0, H - ts / 2, o))
        bars.append(leaf("seat_surface_bar", m.box(size, at)))
    return bars


def build_seat(c: dict, rng: np.random.Generator) -> Node:
    W, D, H, ts = c["W"], c["D"], c["H"], c["ts"]
    children = [group("seat_surface", _seat_surface(c, rng))]
    if c["base"] in ("regular", "rocker") and (c["seat_style"] == "slats" or rng.random() < 0.3):
        h, t = rng.uniform(0.04, 0.1), rng.uniform(0.015, 0.03)
        y = H - ts - h / 2
        sides = [((-W / 2 + t / 2, y, 0), (t, h, D)), ((W / 2 - t / 2, y, 0), (t, h, D)),
                 ((0, y, D / 2 - t / 2), (W - 2 * t, h, t)), ((0, y, -D / 2 + t / 2), (W - 2 * t, h, t))]
        if rng.random() < 0.25:  # one bent tube round the seat
            r = t / 2
            x, z = W / 2 - r, D / 2 - r
            loop = np.array([(-x, y, -z), (-x, y, z), (x, y, z), (x, y, -z), (-x, y, -z)])
            path = np.concatenate([np.linspace(loop[i], loop[i + 1], 4)[:-1] for i in range(4)] + [loop[:1]])
            children.append(group("seat_frame", [leaf("seat_holistic_frame", m.sweep(path, m.circle(r, 8), hint=(0, 1, 0)))]))
        else:
            keep = sides if rng.random() < 0.7 else sides[2:]
            children.append(group("seat_frame", [leaf("seat_frame_bar", m.box(s, p)) for p, s in keep]))
    if c["base"] in ("star", "pedestal") and rng.random() < 0.6:
        h = rng.uniform(0.02, 0.05)
        c["support_h"] = h
        children.append(leaf("seat_support", m.box((W * rng.uniform(0.3, 0.6), h, D * rng.uniform(0.3, 0.6)),
                                                   (0, H - ts - h / 2, 0))))
    return group("chair_seat", children)


def _curved_slab(width: float, height: float, thickness: float, bow: float, bottom_y: float, z: float) -> m.Solid:
    """A back shell: a slab ``width`` x ``height`` bent about y so its sides come forward by ``bow``."""
    x = np.linspace(-width / 2, width / 2, 11)
    path = np.stack([x, np.full_like(x, bottom_y + height / 2), z + bow * (2 * x / width) ** 2], 1)
    return m.sweep(path, m.rect(height, thickness), hint=(0, 1, 0))


def build_back(c: dict, rng: np.random.Generator) -> Node:
    W, D, H = c["W"], c["D"], c["H"]
    wb = W * rng.uniform(0.75, 1.0)
    hb = rng.uniform(0.3, 0.6)
    tb = rng.uniform(0.02, 0.08)
    gap = rng.uniform(0.05, 0.12) if c["base"] in ("star", "pedestal") and rng.random() < 0.5 else 0.0
    y0 = H + gap
    zc = -D / 2 + tb / 2
    c.update(back_w=wb, back_h=hb, back_top=y0 + hb, back_z=zc, back_t=tb)
    style = str(rng.choice(("solid", "framed", "vertical", "horizontal", "holistic"), p=(0.35, 0.15, 0.2, 0.15, 0.15)))
    children = []
    post = rng.uniform(0.025, 0.05)
    round_posts = rng.random() < 0.4
    if style == "solid":
        kind = rng.choice(("board", "shell", "cushion"))
        if kind == "board":
            solid = m.box((wb, hb, tb), (0, y0 + hb / 2, zc))
        elif kind == "shell":
            solid = _curved_slab(wb, hb, tb, rng.uniform(0.03, 0.1), y0, zc)
        else:
            solid = m.rounded_box((wb, hb, tb * 1.5), tb * 0.6, (0, y0 + hb / 2, zc))
        children.append(group("back_surface", [leaf("back_single_surface", solid)]))
    elif style == "holistic":  # a bent tube round the sides and the top, a panel inside
        r = post / 2
        path = [(-wb / 2 + r, y0, zc), (-wb / 2 + r, y0 + hb - 2 * r, zc), (-wb / 2 + 3 * r, y0 + hb - r, zc),
                (wb / 2 - 3 * r, y0 + hb - r, zc), (wb / 2 - r, y0 + hb - 2 * r, zc), (wb / 2 - r, y0, zc)]
        path = np.concatenate([np.linspace(path[i], path[i + 1], 4)[:-1] for i in range(5)] + [np.array(path[-1:])])
        frame = m.sweep(path, m.circle(r, 10), hint=(0, 0, 1))
        inner = m.box((wb - 2 * post, hb * rng.uniform(0.5, 0.85), tb * 0.5), (0, y0 + hb * 0.5, zc))
        children += [group("back_surface", [leaf("back_single_surface", inner)]),
                     group("back_frame", [leaf("back_holistic_frame", frame)])]
    else:
        xs = (-wb / 2 + post / 2, wb / 2 - post / 2)
        frame = [leaf("back_frame_vertical_bar", m.bar((x, y0, zc), (x, y0 + hb, zc), post, round_=round_posts))
                 for x in xs]
        rail = rng.uniform(0.04, 0.12) * hb / 0.45
        top_rail = style != "horizontal" or rng.random() < 0.5
        if top_rail:
            frame.append(leaf("back_frame_horizontal_bar", m.box((wb - 2 * post, rail, post), (0, y0 + hb - rail / 2, zc))))
        bottom_rail = style == "vertical" and rng.random() < 0.5
        if bottom_rail:
            frame.append(leaf("back_frame_horizontal_bar", m.box((wb - 2 * post, rail * 0.7, post), (0, y0 + rail * 0.35, zc))))
        inner_lo = y0 + (rail * 0.7 if bottom_rail else 0.0)
        inner_hi = y0 + hb - (rail if top_rail else 0.0)
        if style == "framed":
            surface = [leaf("back_single_surface",
                            m.box((wb - 2 * post, inner_hi - inner_lo, tb * 0.6), (0, (inner_lo + inner_hi) / 2, zc)))]
        elif style == "vertical":
            n = int(rng.integers(2, 8))
            span = wb - 2 * post
            w = min(span / (n * 1.6), rng.uniform(0.012, 0.06))
            step = (span - n * w) / (n + 1)
            surface = [leaf("back_surface_vertical_bar",
                            m.box((w, inner_hi - inner_lo, post * 0.6),
                                  (-span / 2 + step + w / 2 + i * (w + step), (inner_lo + inner_hi) / 2, zc)))
                       for i in range(n)]
        else:
            n = int(rng.integers(2, 7))
            lo, hi = inner_lo + 0.05 * hb, inner_hi - 0.02 * hb
            h = min((hi - lo) / (n * 1.3), rng.uniform(0.02, 0.08))
            step = (hi - lo - n * h) / max(n - 1, 1)
            surface = [leaf("back_surface_horizontal_bar",
                            m.box((wb - 2 * post, h, post * 0.6), (0, lo + h / 2 + i * (h + step), zc)))
                       for i in range(n)]
        children += [group("back_surface", surface), group("back_frame", frame)]
    if gap > 0:  # the back floats above the seat on connector bars
        n = 1 if rng.random() < 0.5 else 2
        xs = [0.0] if n == 1 else [-wb / 3, wb / 3]
        if rng.random() < 0.3:  # a spine from under the seat up the back
            z0 = zc - tb / 2 - 0.015
            spine = m.sweep([(0, H - c["ts"] - 0.01, -D / 4), (0, H - c["ts"] - 0.01, z0 + 0.01), (0, H + gap, z0),
                             (0, H + gap + hb * 0.4, z0)], m.rect(0.05, 0.02), hint=(1, 0, 0))
            children.append(leaf("back_support", spine))
        else:
            children += [leaf("back_connector", m.box((0.04, gap + 0.04, 0.015), (x, H + gap / 2 - 0.02, zc - tb / 2 - 0.01)))
                         for x in xs]
    c["back_tilt"] = m.rot_x(-rng.uniform(0, 0.3))
    return group("chair_back", children).rotated_about(c["back_tilt"], (0, H, -D / 2))


def build_head(c: dict, rng: np.random.Generator) -> Node:
    """A headrest cushion above the back on one or two connector bars, tilted with the back."""
    gap = rng.uniform(0.03, 0.1)
    top = c["back_top"] + gap
    h = rng.uniform(0.1, 0.2)
    w = c["back_w"] * rng.uniform(0.4, 0.8)
    z = c["back_z"] - 0.02
    head = m.rounded_box((w, h, 0.07), 0.03, (0, top + h / 2, z))
    n = 1 if rng.random() < 0.5 else 2
    xs = [0.0] if n == 1 else [-w / 3, w / 3]
    connectors = [leaf("head_connector", m.bar((x, c["back_top"] - 0.05, z - 0.02), (x, top + 0.02, z - 0.02), 0.025,
                                               round_=True)) for x in xs]
    return group("chair_head", [leaf("headrest", head)] + connectors).rotated_about(c["back_tilt"],
                                                                                  (0, c["H"], -c["D"] / 2))


def build_arms(c: dict, rng: np.random.Generator) -> list[Node]:
    """Two mirrored ``chair_arm`` nodes (left then right)."""
    W, D, H, ts = c["W"], c["D"], c["H"], c["ts"]
    style = "sofa" if c["base"] == "foot" else str(rng.choice(("bar", "sofa", "holistic"), p=(0.6, 0.2, 0.2)))
    rise = rng.uniform(0.15, 0.28)
    top = H + rise
    arms = []
    if style == "sofa":
        w = rng.uniform(0.06, 0.18)
        bottom = 0.0 if c["base"] == "foot" else H - ts - rng.uniform(0.0, 0.1)
        d = D * rng.uniform(0.85, 1.0)
        r = w * rng.uniform(0.1, 0.45)
        for s in (-1, 1):
            solid = m.rounded_box((w, top - bottom, d), r, (s * (W / 2 + w / 2), (top + bottom) / 2, D / 2 - d / 2))
            arms.append(group("chair_arm", [leaf("arm_sofa_style", solid)]))
        return arms
    t = rng.uniform(0.02, 0.05)
    front = D / 2 - rng.uniform(0.0, 0.08)
    rear = -D / 2 + c["back_t"]
    x = W / 2 - t / 2 + rng.uniform(0, 0.03)
    connect, writing = rng.random() < 0.25, rng.random() < 0.08
    for s in (-1, 1):
        if style == "holistic":  # a tube from the seat's rear side up, forward and down to the seat front
            r = t / 2
            pts = [(s * x, H, rear + 0.05), (s * x, top - r, rear + 0.02), (s * x, top - r, front - 0.04),
                   (s * x, H - 0.02, front)]
            path = np.concatenate([np.linspace(pts[i], pts[i + 1], 4)[:-1] for i in range(3)] + [np.array(pts[-1:])])
            arms.append(group("chair_arm", [leaf("arm_holistic_frame", m.sweep(path, m.circle(r, 10), hint=(1, 0, 0)))]))
            continue
        rest_w = t * rng.uniform(1.2, 2.5)
        rest = m.bar((s * x, top - t / 2, rear), (s * x, top - t / 2, front), rest_w, t, round_=rng.random() < 0.3)
        n = 1 if rng.random() < 0.6 else 2
        zs = [front - 0.03] if n == 1 else [front - 0.03, rear + (front - rear) * 0.4]
        lean = rng.uniform(-0.05, 0.05)
        supports = [leaf("arm_near_vertical_bar", m.bar((s * x, H - ts, z + lean), (s * x, top - t, z), t * 0.9,
                                                        round_=rng.random() < 0.5)) for z in zs]
        parts = [leaf("arm_horizontal_bar", rest)] + supports
        if connect:  # a block joining the armrest to the back
            parts.append(leaf("arm_connector", m.box((t, t * 1.5, 0.04), (s * x, top - t * 0.75, rear - 0.02))))
        if s > 0 and writing:  # a tablet on the right arm
            parts.append(leaf("arm_writing_table", m.rounded_box((0.3, 0.015, 0.35), 0.006,
                                                                 (x - 0.1, top + 0.008, front - 0.2))))
        arms.append(group("chair_arm", parts))
    return arms


def _leg_tops(c: dict, inset: float) -> list[np.ndarray]:
    W, D = c["W"], c["D"]
    x, z = W / 2 - inset, D / 2 - inset
    return [np.array(p) for p in ((-x, 0, z), (x, 0, z), (-x, 0, -z), (x, 0, -z))]  # FL, FR, BL, BR


def build_base(c: dict, rng: np.random.Generator) -> Node:
    kind = c["base"]
    if kind == "star":
        return group("chair_base", [_star_base(c, rng)])
    if kind == "pedestal":
        return group("chair_base", [_pedestal_base(c, rng)])
    if kind == "foot":
        style = str(rng.choice(FOOT_STYLES))
        size = rng.uniform(0.03, 0.07)
        h = c["foot_h"]
        tops = _leg_tops(c, size)
        c_feet = [leaf("foot", foot(style, (p[0], 0, p[2]), size, h)) for p in tops]
        return group("chair_base", [group("foot_base", c_feet)])
    return group("chair_base", [_leg_base(c, rng)])


def _leg_base(c: dict, rng: np.random.Generator) -> Node:
    kind = c["base"]
    seat_bottom = c["H"] - c["ts"]
    t = rng.uniform(0.025, 0.06)
    style = str(rng.choice(LEG_STYLES))
    if kind == "sled":
        style = "round"
    splay = rng.uniform(0, 0.06) if rng.random() < 0.5 or kind == "sled" else 0.0
    tops = _leg_tops(c, t / 2 + rng.uniform(0, 0.04))
    children: list[Node] = []
    ground = 0.0
    if kind == "rocker":
        ground = rng.uniform(0.04, 0.08)
        length = c["D"] * rng.uniform(1.2, 1.6)
        for s in (-1, 1):
            x = s * (abs(tops[0][0]) + splay)
            zz = np.linspace(-length / 2, length / 2, 13)
            rise = rng.uniform(0.04, 0.1)
            yy = ground / 2 + rise * (2 * zz / length) ** 2
            path = np.stack([np.full_like(zz, x), yy, zz], 1)
            children.append(leaf("rocker", m.sweep(path, m.rect(t, ground), hint=(1, 0, 0))))
    feet_style = None
    if kind == "regular" and rng.random() < 0.2:
        feet_style = str(rng.choice(FOOT_STYLES))
        ground = rng.uniform(0.01, 0.03)
    bottoms = []
    for p in tops:
        out = np.array([np.sign(p[0]), 0, np.sign(p[2])]) * splay
        bottoms.append(p + out + [0, ground, 0])
    legs = [leaf("leg", leg(style, p + [0, seat_bottom, 0], b, t, (np.sign(p[0]), np.sign(p[2])), rng))
            for p, b in zip(tops, bottoms)]
    children = legs + children
    if feet_style:
        children += [leaf("foot", foot(feet_style, (b[0], 0, b[2]), t * 1.3, ground)) for b in bottoms]
    if kind == "sled":
        r = t / 2
        for s in (0, 1):
            f, b = bottoms[s], bottoms[s + 2]
            zz = np.linspace(b[2] - 0.03, f[2] + 0.06, 10)
            yy = r + np.where(zz > f[2], (zz - f[2]) * 0.8, 0.0)
            path = np.stack([np.full_like(zz, f[0]), yy, zz], 1)
            children.append(leaf("runner", m.sweep(path, m.circle(r, 10), hint=(1, 0, 0))))
    max_bars = 10 - len(children)
    if kind in ("regular", "rocker") and not feet_style and rng.random() < 0.55:
        level = rng.uniform(0.1, 0.3)
        bw = t * rng.uniform(0.4, 0.8)

        def at(i: int) -> np.ndarray:
            top, bottom = tops[i] + [0, seat_bottom, 0], bottoms[i]
            f = (level - bottom[1]) / (top[1] - bottom[1])
            return bottom + f * (top - bottom)

        pairs = {"left": (0, 2), "right": (1, 3), "front": (0, 1), "back": (2, 3)}
        chosen = [k for k in pairs if rng.random() < 0.6] or ["left", "right"]
        bars = [m.bar(at(i), at(j), bw, round_=style.endswith("round")) for i, j in (pairs[k] for k in chosen)]
        if "left" in chosen and "right" in chosen and "front" not in chosen and rng.random() < 0.5:
            mid_l, mid_r = (at(0) + at(2)) / 2, (at(1) + at(3)) / 2
            bars.append(m.bar(mid_l, mid_r, bw, round_=style.endswith("round")))
        children += [leaf("bar_stretcher", b) for b in bars[:max_bars]]
    return group("regular_leg_base", children)


def _star_base(c: dict, rng: np.random.Generator) -> Node:
    seat_bottom = c["H"] - c["ts"] - c.get("support_h", 0.0)
    with_casters = rng.random() < 0.7
    n = int(rng.integers(4, 6)) if with_casters else int(rng.integers(4, 7))
    reach = rng.uniform(0.22, 0.34)
    wheel_r = rng.uniform(0.02, 0.035)
    hub_y = (2.2 * wheel_r if with_casters else 0.02) + rng.uniform(0.02, 0.08)
    end_y = 2.2 * wheel_r if with_casters else 0.0
    col_r = rng.uniform(0.02, 0.04)
    t = rng.uniform(0.025, 0.05)
    phase = rng.uniform(0, 2 * np.pi / n) if rng.random() < 0.3 else 0.0
    legs, casters = [], []
    for i in range(n):
        a = phase + 2 * np.pi * i / n
        d = np.array([np.sin(a), 0, np.cos(a)])
        rotation = m.rot_y(a)  # own z along the spoke
        zz = np.linspace(0, reach, 8)
        drop = (hub_y - end_y - t / 2) * (zz / reach) ** rng.uniform(1, 2.5)
        path = np.stack([np.zeros_like(zz), hub_y - drop, zz], 1)
        scales = np.linspace(1.0, rng.uniform(0.5, 0.9), len(zz))
        legs.append(leaf("leg", m.sweep(path, m.rect(t, t * rng.uniform(0.6, 1.2)), hint=(0, 1, 0), scales=scales,
                                       rotation=rotation)))
        if with_casters:
            casters.append(caster(d * reach + [0, end_y, 0], wheel_r, rng, heading=a))
    central = m.cylinder(col_r, seat_bottom - hub_y + t, 20, centre=(0, (seat_bottom + hub_y - t) / 2, 0))
    children = [group("star_leg_set", legs + casters), leaf("central_support", central)]
    if rng.random() < 0.3:
        y = seat_bottom - 0.02
        lever = m.bar((0, y, 0), (c["W"] / 2 * rng.uniform(0.7, 1.0), y - 0.02, 0.05), 0.012, round_=True)
        parts = [leaf("lever", lever)]
        if rng.random() < 0.5:
            parts.append(leaf("knob", m.cylinder(0.02, 0.015, 16, centre=(-c["W"] / 4, y, 0.1), rotation=m.rot_z(np.pi / 2))))
        children.append(group("mechanical_control", parts))
    return group("star_leg_base", children)


def _pedestal_base(c: dict, rng: np.random.Generator) -> Node:
    seat_bottom = c["H"] - c["ts"] - c.get("support_h", 0.0)
    r_foot = rng.uniform(0.18, 0.3)
    h_foot = rng.uniform(0.015, 0.05)
    if rng.random() < 0.5:
        pedestal = m.disc(r_foot, h_foot, centre=(0, h_foot / 2, 0))
    else:  # a low dome
        pedestal = m.revolved([(0, 0), (r_foot, 0), (r_foot, h_foot * 0.3), (0.3 * r_foot, h_foot * 1.5),
                               (0, h_foot * 1.5)], 32)
        h_foot *= 1.5
    r_col = rng.uniform(0.025, 0.07)
    col_h = seat_bottom - h_foot
    column = m.frustum(r_col * rng.uniform(1.0, 1.8), r_col, col_h, 24, centre=(0, h_foot + col_h / 2, 0))
    return group("pedestal_base", [leaf("central_support", column), leaf("pedestal", pedestal)])


def build_footrest(c: dict, rng: np.random.Generator) -> Node:
    """A pad in front of the seat on a block (PartNet's footrest: chair_seat/seat_surface + chair_base)."""
    W, D = c["W"], c["D"]
    h = rng.uniform(0.2, 0.35)
    pad_t = rng.uniform(0.04, 0.1)
    d = D * rng.uniform(0.4, 0.7)
    z = D / 2 + rng.uniform(0.1, 0.3) + d / 2
    pad = m.rounded_box((W * rng.uniform(0.6, 1.0), pad_t, d), pad_t * 0.4, (0, h + pad_t / 2, z))
    stand = m.box((W * 0.3, h, d * 0.3), (0, h / 2, z))
    seat = [leaf("seat_surface", pad)]
    if rng.random() < 0.5:
        seat.append(leaf("seat_support", m.box((W * 0.4, 0.02, d * 0.6), (0, h - 0.01, z))))
        stand = m.box((W * 0.3, h - 0.02, d * 0.3), (0, (h - 0.02) / 2, z))
    return group("footrest", [group("chair_seat", seat), leaf("chair_base", stand)])
