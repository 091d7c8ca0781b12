"""Part shapes the three categories share: legs, feet, casters, handles and panels.

Frame (as the project's synthetic shapes and the ShapeAssembly import): y up with the floor at
y = 0, x across the piece, the front facing +z. Sizes are in metres before normalisation. Every
function draws its continuous choices from the ``rng`` it is given, so a builder's stream of draws
fixes the piece.
"""
from __future__ import annotations

import numpy as np

from . import meshes as m
from .assembly import Node, group, leaf

LEG_STYLES = ("square", "round", "tapered_square", "tapered_round", "curved_round", "curved_square")
FOOT_STYLES = ("cylinder", "cone", "bun", "block")
HANDLE_STYLES = ("bar", "round_bar", "knob", "arch")


def _bezier(p0, p1, p2, n: int = 9) -> np.ndarray:
    """(n, 3) points of the quadratic Bezier curve p0 -> p2 pulled towards p1."""
    t = np.linspace(0, 1, n)[:, None]
    return (1 - t) ** 2 * p0 + 2 * t * (1 - t) * p1 + t ** 2 * p2


def leg(style: str, top, bottom, thickness: float, outward=(0.0, 0.0), rng: np.random.Generator | None = None) -> m.Solid:
    """A leg from ``top`` to ``bottom`` (3,); ``outward`` (x, z) is the direction a curved leg bows to.

    tapered legs thin towards the floor to 45-80 % of their top; curved legs bow by 5-15 % of their
    length, built in their own bending plane (own y up, own z the bow) for a tight box.
    """
    rng = rng or np.random.default_rng(0)
    top, bottom = np.asarray(top, float), np.asarray(bottom, float)
    if style in ("square", "round"):
        return m.bar(top, bottom, thickness, round_=style == "round")
    if style in ("tapered_square", "tapered_round"):
        return m.bar(top, bottom, thickness, round_=style == "tapered_round", taper=float(rng.uniform(0.45, 0.8)))
    out = np.asarray(outward, float)
    yaw = float(np.arctan2(out[0], out[1])) if np.linalg.norm(out) > 1e-9 else 0.0
    rotation = m.rot_y(yaw)
    local_top, local_bottom = np.zeros(3), rotation.T @ (bottom - top)
    length = float(np.linalg.norm(bottom - top))
    mid = (local_top + local_bottom) / 2 + np.array([0, 0, rng.uniform(0.05, 0.15) * length])
    path = _bezier(local_top, mid, local_bottom)
    section = m.circle(thickness / 2) if style == "curved_round" else m.rect(thickness, thickness)
    scales = np.linspace(1.0, rng.uniform(0.55, 0.9), len(path))
    return m.sweep(path, section, hint=(1, 0, 0), scales=scales, rotation=rotation, origin=top)


def foot(style: str, centre_bottom, size: float, height: float) -> m.Solid:
    """A short foot or glide standing on ``centre_bottom`` (3,), ``size`` across, ``height`` tall."""
    c = np.asarray(centre_bottom, float) + [0, height / 2, 0]
    r = size / 2
    if style == "cylinder":
        return m.cylinder(r, height, 16, centre=c)
    if style == "cone":
        return m.frustum(0.55 * r, r, height, 16, centre=c)
    if style == "bun":
        h = height / 2
        return m.revolved([(0, -h), (0.7 * r, -h), (r, -0.2 * h), (0.9 * r, 0.5 * h), (0.6 * r, h), (0, h)], 16,
                          centre=c)
    return m.box((size, height, size), centre=c)


def caster(top, wheel_radius: float, rng: np.random.Generator, heading: float = 0.0) -> Node:
    """A caster hanging from ``top`` (3,): a ``caster_stem`` and a ``wheel`` whose axle is turned by
    ``heading`` about y; the wheel touches the floor when ``top`` is at 2.2 wheel radii."""
    top = np.asarray(top, float)
    stem_h = max(top[1] - 2 * wheel_radius, 0.2 * wheel_radius)
    stem = m.cylinder(wheel_radius * rng.uniform(0.25, 0.4), stem_h, 12, centre=top - [0, stem_h / 2, 0])
    width = wheel_radius * rng.uniform(0.6, 1.0)
    wheel = m.wheel(wheel_radius, width, centre=top - [0, stem_h + wheel_radius, 0], rotation=m.rot_y(heading))
    return group("caster", [leaf("wheel", wheel), leaf("caster_stem", stem)])


def handle(style: str, centre, length: float, rng: np.random.Generator, vertical: bool = False) -> m.Solid:
    """A handle on a front face (facing +z) whose back touches ``centre`` (3,); ``length`` along x
    (or y when ``vertical``)."""
    c = np.asarray(centre, float)
    t = length * rng.uniform(0.08, 0.16)
    reach = t * rng.uniform(1.0, 2.0)
    if style == "knob":
        r = min(length / 2, 0.025)
        return m.revolved([(0, 0), (0.5 * r, 0), (0.45 * r, 0.5 * reach), (r, 0.8 * reach), (r, reach), (0, reach)],
                          16, centre=c, rotation=m.rot_x(np.pi / 2))
    along = np.array([0, 1.0, 0]) if vertical else np.array([1.0, 0, 0])
    if style == "arch":  # a bow: half an ellipse out of the face
        across = np.array([1.0, 0, 0]) if vertical else np.array([0, 1.0, 0])
        a = np.linspace(0, np.pi, 9)[:, None]
        path = c - along * (length / 2) * np.cos(a) + np.array([0, 0, reach]) * np.sin(a)
        return m.sweep(path, m.circle(t / 2, 8), hint=across)
    p = c + [0, 0, reach / 2]
    return m.bar(p - along * length / 2, p + along * length / 2, t, reach, round_=style == "round_bar")


def panel(lo, hi) -> m.Solid:
    """An axis-aligned board between corners ``lo`` and ``hi`` (3,)."""
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    return m.box(hi - lo, centre=(lo + hi) / 2)


def drawer(lo, hi, rng: np.random.Generator, handles: int, handle_style: str, box_parts: bool) -> Node:
    """A ``drawer`` filling the opening ``lo``..``hi`` (3,; the front face at ``hi[2]``): its
    ``drawer_box`` (a ``drawer_front``, and when ``box_parts`` the sides, bottom and back behind it)
    and ``handles`` (0-2) ``handle`` leaves on the front."""
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    t = float(rng.uniform(0.012, 0.025))
    front = panel([lo[0], lo[1], hi[2] - t], hi)
    box_children = [leaf("drawer_front", front)]
    if box_parts:
        depth = (hi[2] - lo[2]) * rng.uniform(0.6, 0.95)
        back_z = hi[2] - t - depth
        h_side = (hi[1] - lo[1]) * rng.uniform(0.5, 0.85)
        inset = 0.01
        for x0, x1 in ((lo[0] + inset, lo[0] + inset + t), (hi[0] - inset - t, hi[0] - inset)):
            box_children.append(leaf("drawer_side", panel([x0, lo[1] + inset, back_z], [x1, lo[1] + inset + h_side, hi[2] - t])))
        box_children.append(leaf("drawer_bottom", panel([lo[0] + inset, lo[1] + inset, back_z],
                                                        [hi[0] - inset, lo[1] + inset + t, hi[2] - t])))
        box_children.append(leaf("drawer_back", panel([lo[0] + inset, lo[1] + inset, back_z - t],
                                                      [hi[0] - inset, lo[1] + inset + h_side, back_z])))
    children = [group("drawer_box", box_children)]
    width, height = hi[0] - lo[0], hi[1] - lo[1]
    mid_y = (lo[1] + hi[1]) / 2 + height * rng.uniform(0, 0.25)
    length = min(width * rng.uniform(0.15, 0.45), 0.3)
    xs = [(lo[0] + hi[0]) / 2] if handles == 1 else [lo[0] + width / 4, hi[0] - width / 4]
    for x in xs[:handles]:
        children.append(leaf("handle", handle(handle_style, [x, mid_y, hi[2]], min(length, width / 2.5), rng)))
    return group("drawer", children)
