"""Part geometry: ``Solid`` (a trimesh mesh in the part's own frame, placed in the shape) and the
primitives the furniture builders use.

A solid's oriented box is the axis-aligned box of its mesh in its own frame, mapped into the shape
(``Solid.box``): the frames are chosen so that it is tight (a bar's own axes run along and across
it, a turned leg's axis is its own y). Primitives, all centred on their own origin unless said:

- ``box``, ``rounded_box`` (a cushion: a box with rounded edges), ``tapered_box`` (a square frustum);
- ``cylinder``, ``frustum`` (round, axis y), ``disc`` (a flat cylinder), ``revolved`` (any profile
  turned about y: pedestal feet, knobs, bun feet);
- ``wheel`` (a tyre-like cylinder, axis x);
- ``sweep`` (a convex section swept along a polyline: curved and splayed legs, runners, rockers, tube
  frames, bent slabs such as curved backs), with ``circle`` and ``rect`` sections;
- ``bar(p, q, ...)``: a straight square or round bar between two points, optionally tapered.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import trimesh

from ...quaternion import matrix_to_quat

IDENTITY = np.eye(3)
IDENTITY.setflags(write=False)  # the default rotation of every solid: shared, so never written


@dataclass(frozen=True, eq=False)
class Solid:
    """A mesh in its own frame and the frame's placement: ``x_shape = rotation @ x_own + origin``.

    mesh : trimesh.Trimesh, vertices in the own frame.
    rotation : (3, 3) proper rotation, columns = own axes in the shape frame.
    origin : (3,) the own origin in the shape frame.
    """

    mesh: trimesh.Trimesh
    rotation: np.ndarray = field(default_factory=lambda: IDENTITY)
    origin: np.ndarray = field(default_factory=lambda: np.zeros(3))

    def vertices(self) -> np.ndarray:
        """(V, 3) vertices in the shape frame."""
        return np.asarray(self.mesh.vertices) @ self.rotation.T + self.origin

    def triangles(self) -> np.ndarray:
        """(F, 3, 3) triangles in the shape frame."""
        return self.vertices()[np.asarray(self.mesh.faces)]

    def box(self) -> np.ndarray:
        """(10,) the oriented box: the own-frame bounds of the mesh, placed in the shape."""
        lo, hi = np.asarray(self.mesh.vertices).min(0), np.asarray(self.mesh.vertices).max(0)
        centre = self.rotation @ ((lo + hi) / 2) + self.origin
        return np.concatenate([centre, hi - lo, matrix_to_quat(self.rotation)])

    def moved(self, rotation: np.ndarray = IDENTITY, translation=(0.0, 0.0, 0.0)) -> "Solid":
        """The solid after ``x -> rotation @ x + translation`` of the shape frame."""
        return Solid(self.mesh, rotation @ self.rotation, rotation @ self.origin + np.asarray(translation, float))

    def scaled(self, centre: np.ndarray, scale: float) -> "Solid":
        """The solid after ``x -> (x - centre) * scale`` (the mesh is scaled in its own frame)."""
        mesh = trimesh.Trimesh(np.asarray(self.mesh.vertices) * scale, self.mesh.faces, process=False)
        return Solid(mesh, self.rotation, (self.origin - centre) * scale)


def rot_x(angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[1.0, 0, 0], [0, c, -s], [0, s, c]])


def rot_y(angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, 0, s], [0, 1.0, 0], [-s, 0, c]])


def rot_z(angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]])


def _mesh(vertices: np.ndarray, faces: np.ndarray) -> trimesh.Trimesh:
    return trimesh.Trimesh(np.asarray(vertices, float), np.asarray(faces, np.int64), process=False)


def _placed(mesh: trimesh.Trimesh, centre, rotation) -> Solid:
    return Solid(mesh, np.asarray(rotation, float), np.asarray(centre, float))


def box(size, centre=(0, 0, 0), rotation=IDENTITY) -> Solid:
    """A box of full sizes ``size`` (3,)."""
    return _placed(trimesh.creation.box(extents=np.asarray(size, float)), centre, rotation)


def tapered_box(size, top_scale: float, centre=(0, 0, 0), rotation=IDENTITY) -> Solid:
    """A square frustum along own y: the bottom face (-y) is ``size`` x and z, the top face
    ``top_scale`` times that."""
    mesh = trimesh.creation.box(extents=np.asarray(size, float))
    v = np.array(mesh.vertices)
    factor = 1 + (top_scale - 1) * (v[:, 1] / size[1] + 0.5)  # 1 at the bottom, top_scale at the top
    v[:, 0] *= factor
    v[:, 2] *= factor
    return _placed(_mesh(v, mesh.faces), centre, rotation)


def rounded_box(size, radius: float, centre=(0, 0, 0), rotation=IDENTITY) -> Solid:
    """A box of full sizes ``size`` with edges and corners rounded by ``radius`` (a cushion)."""
    size = np.asarray(size, float)
    radius = float(min(radius, 0.49 * size.min()))
    sphere = trimesh.creation.icosphere(subdivisions=2)
    v = np.asarray(sphere.vertices)
    inner = size / 2 - radius
    verts = np.sign(v) * inner + radius * v  # Minkowski sum of the inner box and a sphere
    return _placed(_mesh(verts, sphere.faces), centre, rotation)


def revolved(profile, sections: int = 24, centre=(0, 0, 0), rotation=IDENTITY) -> Solid:
    """A solid of revolution about own y. profile: (K, 2) (radius, y) from bottom to top; points
    with radius 0 close the ends."""
    profile = np.asarray(profile, float)
    mesh = trimesh.creation.revolve(profile, sections=int(sections))  # about z
    v = np.asarray(mesh.vertices)[:, [0, 2, 1]] * [1, 1, -1]  # z -> y (a proper rotation)
    return _placed(_mesh(v, mesh.faces), centre, rotation)


def frustum(r_bottom: float, r_top: float, height: float, sections: int = 24, centre=(0, 0, 0),
            rotation=IDENTITY) -> Solid:
    """A closed cone frustum along own y, centred on its middle."""
    h = height / 2
    return revolved([(0, -h), (r_bottom, -h), (r_top, h), (0, h)], sections, centre, rotation)


def cylinder(radius: float, height: float, sections: int = 24, centre=(0, 0, 0), rotation=IDENTITY) -> Solid:
    """A closed cylinder along own y."""
    return frustum(radius, radius, height, sections, centre, rotation)


def disc(radius: float, thickness: float, centre=(0, 0, 0), rotation=IDENTITY, sections: int = 40,
         scale_xz=(1.0, 1.0)) -> Solid:
    """A flat cylinder (a round top, a pedestal foot); ``scale_xz`` makes it elliptic."""
    solid = cylinder(radius, thickness, sections)
    v = np.asarray(solid.mesh.vertices) * [scale_xz[0], 1, scale_xz[1]]
    return _placed(_mesh(v, solid.mesh.faces), centre, rotation)


def wheel(radius: float, width: float, centre=(0, 0, 0), rotation=IDENTITY) -> Solid:
    """A wheel: a rounded cylinder whose axle is own x."""
    r, w = radius, width / 2
    profile = [(0, -w), (0.8 * r, -w), (r, -0.5 * w), (r, 0.5 * w), (0.8 * r, w), (0, w)]
    solid = revolved(profile, 16)
    v = np.asarray(solid.mesh.vertices)[:, [1, 0, 2]] * [1, -1, 1]  # y -> x
    return _placed(_mesh(v, solid.mesh.faces), centre, rotation)


def circle(radius: float, n: int = 12) -> np.ndarray:
    """(n, 2) a round section."""
    a = np.arange(n) * 2 * np.pi / n
    return radius * np.stack([np.cos(a), np.sin(a)], 1)


def rect(a: float, b: float) -> np.ndarray:
    """(4, 2) a rectangular section, ``a`` along the sweep's normal, ``b`` along its binormal."""
    return np.array([[-a, -b], [a, -b], [a, b], [-a, b]]) / 2


def sweep(path, section, hint=(0, 1, 0), scales=None, rotation=IDENTITY, origin=(0, 0, 0)) -> Solid:
    """A convex ``section`` (M, 2) swept along ``path`` (K, 3, own frame), with closed ends.

    The section's first axis follows the normal: ``hint`` made perpendicular to the first tangent,
    then carried along by parallel transport. scales : (K,) section scale per path point (taper).
    """
    path = np.asarray(path, float)
    section = np.asarray(section, float)
    k, m = len(path), len(section)
    scales = np.ones(k) if scales is None else np.asarray(scales, float)
    tangents = np.gradient(path, axis=0)
    tangents /= np.linalg.norm(tangents, axis=1, keepdims=True)
    normal = np.asarray(hint, float) - np.dot(hint, tangents[0]) * tangents[0]
    if np.linalg.norm(normal) < 1e-6:
        normal = np.cross(tangents[0], [1.0, 0, 0] if abs(tangents[0][0]) < 0.9 else [0, 0, 1.0])
    rings = []
    for i in range(k):
        normal = normal - np.dot(normal, tangents[i]) * tangents[i]
        normal /= np.linalg.norm(normal)
        binormal = np.cross(tangents[i], normal)
        rings.append(path[i] + scales[i] * (section[:, :1] * normal + section[:, 1:] * binormal))
    verts = np.concatenate(rings + [path[:1], path[-1:]])  # (K*M + 2, 3)
    faces = []
    for i in range(k - 1):
        for j in range(m):
            a, b = i * m + j, i * m + (j + 1) % m
            faces += [[a, b, b + m], [a, b + m, a + m]]
    start, end = k * m, k * m + 1
    for j in range(m):
        faces += [[start, (j + 1) % m, j], [end, (k - 1) * m + j, (k - 1) * m + (j + 1) % m]]
    return _placed(_mesh(verts, faces), origin, rotation)


def frame_along(direction) -> np.ndarray:
    """(3, 3) the rotation turning the world axis nearest ``direction`` onto it by the smallest
    angle, so that a bar along a world axis keeps the identity frame."""
    d = np.asarray(direction, float)
    d = d / np.linalg.norm(d)
    k = int(np.argmax(np.abs(d)))
    e = np.zeros(3)
    e[k] = np.sign(d[k])
    axis = np.cross(e, d)
    s, c = np.linalg.norm(axis), float(np.dot(e, d))
    if s < 1e-12:
        return np.eye(3)
    axis /= s
    kx = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    return np.eye(3) + s * kx + (1 - c) * kx @ kx


def bar(p, q, width: float, depth: float | None = None, round_: bool = False, taper: float = 1.0,
        sections: int = 16) -> Solid:
    """A straight bar from ``p`` to ``q`` (3,), ``width`` x ``depth`` across (``width`` the diameter
    when ``round_``); ``taper``: the end at ``q`` is that many times the size of the end at ``p``."""
    p, q = np.asarray(p, float), np.asarray(q, float)
    d = q - p
    length = float(np.linalg.norm(d))
    rotation = frame_along(d)
    k = int(np.argmax(np.abs(d)))
    depth = width if depth is None else depth
    toward_q = d[k] > 0  # own +axis k points from p to q
    if round_:
        r_p, r_q = width / 2, width / 2 * taper
        mesh = (frustum(r_p, r_q, length, sections) if toward_q else frustum(r_q, r_p, length, sections)).mesh
    elif toward_q:
        mesh = tapered_box((width, length, depth), taper).mesh
    else:
        mesh = tapered_box((width * taper, length, depth * taper), 1 / taper).mesh
    v = np.asarray(mesh.vertices)
    order = {0: [1, 0, 2], 1: [0, 1, 2], 2: [0, 2, 1]}[k]  # own y -> own axis k
    v = v[:, order]
    faces = np.asarray(mesh.faces)
    if k != 1:
        faces = faces[:, ::-1]  # a swap of two axes mirrors: keep the faces outward
    return _placed(_mesh(v, faces), (p + q) / 2, rotation)
