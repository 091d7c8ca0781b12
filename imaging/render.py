"""Software rendering of part-box shapes and point clouds to RGB images and masks (numpy, CPU).

Shapes are drawn by ray casting their leaf boxes: every pixel's ray is intersected with each box
(slab test in the box's own frame, vectorised over the pixels of the box's screen rectangle) and a
z-buffer keeps the nearest hit, so interpenetrating parts (a leg through a seat) occlude correctly.
A part may instead be drawn as a cylinder or a rounded box inscribed in its box (for the image
encoder's augmentation): the box intersected with a quadric in the box's unit frame. Surfaces are
shaded Lambert + ambient by their normal against a light fixed to the camera, so every view is lit;
part boundaries and creases may be outlined. Point clouds are disk splats with a z-buffer.

Colours are uint8 RGB; images are (H, W, 3) uint8 with row 0 at the top.
"""
from __future__ import annotations

import colorsys
import zlib
from dataclasses import dataclass
from typing import Sequence, Union

import cv2
import numpy as np

from structedit.quaternion import quat_to_matrix
from structedit.shape import Shape
from structedit.synthetic.bounds import CORNER_SIGNS
from structedit.taxonomy import Taxonomy

from .camera import NEAR, Camera

BOX, CYLINDER, ROUNDED = 0, 1, 2  # part geometry kinds
ROUNDED_RADIUS = 1.3  # rounded box = box ∩ ellipsoid of this radius in the box's unit frame
MIN_HALF_SIZE = 2e-3  # flat boxes are drawn as thin slabs, not skipped
DEFAULT_LIGHT = (-0.35, 0.6, -0.7)  # towards the light in camera axes (right, up, forward)
SHADED_COLOR = (190, 190, 196)
POINT_COLOR = (70, 110, 180)
EDGE_DARKEN = 0.55  # outline pixels keep this fraction of their colour
CREASE_COS = 0.8  # neighbouring normals less aligned than this mark a crease

Color = Union[Sequence[float], np.ndarray]
Background = Union[Color, np.ndarray]


@dataclass
class Fragments:
    """Per-pixel result of rasterising boxes.

    depth : (H, W) distance along the ray to the nearest surface, inf where nothing was hit.
    normal : (H, W, 3) unit world-space normal facing the camera (zeros where nothing was hit).
    index : (H, W) int index of the box seen at each pixel, -1 for background.
    """

    depth: np.ndarray
    normal: np.ndarray
    index: np.ndarray

    @property
    def mask(self) -> np.ndarray:
        """(H, W) bool: pixels covered by a surface."""
        return self.index >= 0


def label_color(path: str, taxonomy: Taxonomy | None = None) -> np.ndarray:
    """Deterministic (3,) uint8 colour of a full label path.

    With a taxonomy that holds the path, its semantic id spreads hues by the golden ratio (so the
    labels of one taxonomy get distinct colours); otherwise a CRC32 of the path picks the id.
    """
    key = taxonomy.id(path) if taxonomy is not None and path in taxonomy else zlib.crc32(path.encode())
    hue = (0.12 + key * 0.618033988749895) % 1.0
    sat = (0.75, 0.5, 0.9)[key % 3]
    val = (0.92, 0.75)[(key // 3) % 2]
    return np.round(np.array(colorsys.hsv_to_rgb(hue, sat, val)) * 255).astype(np.uint8)


def rasterize_boxes(boxes: np.ndarray, camera: Camera, size: int,
                    kinds: np.ndarray | None = None) -> Fragments:
    """Ray-cast oriented boxes (or their inscribed cylinders / rounded boxes).

    boxes: (B, 10) centre, full sizes, quaternion; kinds: (B,) of BOX, CYLINDER, ROUNDED (default all
    BOX). A cylinder runs along the box's longest axis when the box is elongated (legs, bars), else
    along its shortest axis (a round seat or panel).
    """
    boxes = np.asarray(boxes, dtype=np.float64).reshape(-1, 10)
    kinds = np.zeros(len(boxes), dtype=np.int64) if kinds is None else np.asarray(kinds).reshape(-1)
    if len(kinds) != len(boxes):
        raise ValueError(f"got {len(kinds)} part kinds for {len(boxes)} boxes")
    depth = np.full((size, size), np.inf)
    normal = np.zeros((size, size, 3))
    index = np.full((size, size), -1, dtype=np.int64)
    rays = camera.ray_directions(size)  # (S, S, 3)
    eye = camera.position
    for b, (box, kind) in enumerate(zip(boxes, kinds)):
        rows, cols = _screen_rect(box, camera, size)
        if rows.start >= rows.stop or cols.start >= cols.stop:
            continue
        d = rays[rows, cols].reshape(-1, 3)  # (P, 3)
        t, n = _intersect(box, int(kind), eye, d)
        t = t.reshape(rows.stop - rows.start, cols.stop - cols.start)
        win = t < depth[rows, cols]
        depth[rows, cols] = np.where(win, t, depth[rows, cols])
        normal[rows, cols] = np.where(win[..., None], n.reshape(*t.shape, 3), normal[rows, cols])
        index[rows, cols] = np.where(win, b, index[rows, cols])
    return Fragments(depth, normal, index)


def _screen_rect(box: np.ndarray, camera: Camera, size: int) -> tuple[slice, slice]:
    """Pixel rows and columns the box can cover (the whole image if it reaches behind the camera)."""
    world = (CORNER_SIGNS * np.maximum(box[3:6], 2 * MIN_HALF_SIZE)) @ quat_to_matrix(box[6:10]).T + box[:3]
    uv, z = camera.project(world, size)
    if (z <= NEAR).any():
        return slice(0, size), slice(0, size)
    lo = np.clip(np.floor(uv.min(0) - 0.5), 0, size).astype(int)
    hi = np.clip(np.ceil(uv.max(0) + 0.5), 0, size).astype(int)
    return slice(lo[1], hi[1]), slice(lo[0], hi[0])


def _intersect(box: np.ndarray, kind: int, eye: np.ndarray, d: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Nearest entry distance (P,) (inf on a miss) and unit world normal (P, 3) of rays eye + t d."""
    rot = quat_to_matrix(box[6:10])  # columns: the box axes
    half = np.maximum(box[3:6] / 2, MIN_HALF_SIZE)
    o = (eye - box[:3]) @ rot / half  # (3,) eye in the unit-cube frame
    v = d @ rot / half  # (P, 3) ray directions in that frame (same t as in the world)
    v = np.where(np.abs(v) < 1e-12, 1e-12, v)
    t1, t2 = (-1 - o) / v, (1 - o) / v
    near_axis = np.minimum(t1, t2)  # (P, 3)
    t_in = near_axis.max(1)
    t_out = np.maximum(t1, t2).min(1)
    axis = near_axis.argmax(1)
    n_unit = np.zeros_like(v)
    n_unit[np.arange(len(v)), axis] = -np.sign(v[np.arange(len(v)), axis])
    if kind != BOX:
        weight, radius = _quadric(box, kind)
        a = (weight * v * v).sum(1)
        bq = 2 * (weight * o * v).sum(1)
        c = (weight * o * o).sum() - radius ** 2
        disc = bq * bq - 4 * a * c
        root = np.sqrt(np.maximum(disc, 0))
        q_in = np.where(disc >= 0, (-bq - root) / (2 * a), np.inf)
        q_out = np.where(disc >= 0, (-bq + root) / (2 * a), -np.inf)
        quad_first = q_in > t_in
        hit_point = o + np.where(np.isfinite(q_in), q_in, 0.0)[:, None] * v
        n_unit = np.where(quad_first[:, None], weight * hit_point, n_unit)
        t_in = np.maximum(t_in, q_in)
        t_out = np.minimum(t_out, q_out)
    hit = (t_in <= t_out) & (t_out > 0)
    t = np.where(hit, np.maximum(t_in, 0), np.inf)
    n = (n_unit / half) @ rot.T  # normals transform with the inverse transpose of the scaling
    n /= np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-12)
    n = np.where(((n * d).sum(1) > 0)[:, None], -n, n)  # face the camera
    return t, n


def _quadric(box: np.ndarray, kind: int) -> tuple[np.ndarray, float]:
    """(3,) axis weights and radius of the quadric ``sum w x^2 <= r^2`` cut from the unit cube."""
    if kind == ROUNDED:
        return np.ones(3), ROUNDED_RADIUS
    if kind != CYLINDER:
        raise ValueError(f"unknown part geometry kind {kind}")
    s = np.sort(box[3:6])
    elongated = s[2] > 1.5 * s[1]
    axis = int(np.argmax(box[3:6])) if elongated else int(np.argmin(box[3:6]))
    weight = np.ones(3)
    weight[axis] = 0.0
    return weight, 1.0


def shade(fragments: Fragments, colors: np.ndarray, camera: Camera, background: Background = (255, 255, 255),
          light: Sequence[float] = DEFAULT_LIGHT, ambient: float = 0.35, edges: bool = True) -> np.ndarray:
    """Colour fragments: per-box base colour (B, 3) times ambient + (1 - ambient) * max(0, n . l).

    light: direction towards the light in camera axes (right, up, forward). Returns (H, W, 3) uint8.
    """
    size = fragments.index.shape[0]
    light_world = np.asarray(light, dtype=np.float64) @ camera.axes
    light_world /= np.linalg.norm(light_world)
    intensity = ambient + (1 - ambient) * np.clip(fragments.normal @ light_world, 0, None)  # (H, W)
    if edges:
        intensity = np.where(_outline(fragments), intensity * EDGE_DARKEN, intensity)
    colors = np.asarray(colors, dtype=np.float64).reshape(-1, 3)
    mask = fragments.mask
    lit = colors[np.maximum(fragments.index, 0)] * intensity[..., None]
    image = np.where(mask[..., None], lit, background_image(background, size))
    return np.clip(np.round(image), 0, 255).astype(np.uint8)


def _outline(fragments: Fragments) -> np.ndarray:
    """(H, W) bool: both pixels of every neighbouring pair seen on different boxes or across a crease."""
    idx, n = fragments.index, fragments.normal
    out = np.zeros(idx.shape, dtype=bool)
    for axis in (0, 1):
        a = [slice(None)] * 2
        b = [slice(None)] * 2
        a[axis], b[axis] = slice(1, None), slice(None, -1)
        a, b = tuple(a), tuple(b)
        crease = (idx[a] >= 0) & (idx[b] >= 0) & ((n[a] * n[b]).sum(-1) < CREASE_COS)
        edge = (idx[a] != idx[b]) | crease
        out[a] |= edge
        out[b] |= edge
    return out


def background_image(background: Background, size: int) -> np.ndarray:
    """(size, size, 3) float background from an RGB colour or an (h, w, 3) uint8 image (resized)."""
    bg = np.asarray(background)
    if bg.ndim == 3:
        if bg.shape[2] != 3:
            raise ValueError(f"background image must be (H, W, 3), got {bg.shape}")
        if bg.shape[:2] != (size, size):
            bg = cv2.resize(bg, (size, size), interpolation=cv2.INTER_AREA)
        return bg.astype(np.float64)
    if bg.shape != (3,):
        raise ValueError(f"background must be an RGB colour or an (H, W, 3) image, got shape {bg.shape}")
    return np.broadcast_to(bg.astype(np.float64), (size, size, 3))


def shape_colors(shape: Shape, colors: str | Color | np.ndarray = "semantic") -> np.ndarray:
    """(L, 3) base colours of the shape's leaves (pre-order).

    colors: "semantic" (palette per label path), "shaded" (one neutral grey), one RGB colour, or
    (L, 3) colours, one per leaf.
    """
    leaves = [(path, p) for path, p in shape.walk() if p.is_leaf]
    if isinstance(colors, str):
        if colors == "semantic":
            return np.stack([label_color(path, shape.taxonomy) for path, _ in leaves]).astype(np.float64)
        if colors == "shaded":
            return np.tile(np.asarray(SHADED_COLOR, dtype=np.float64), (len(leaves), 1))
        raise ValueError(f"colors must be 'semantic', 'shaded' or RGB, got {colors!r}")
    c = np.asarray(colors, dtype=np.float64)
    if c.shape == (3,):
        return np.tile(c, (len(leaves), 1))
    if c.shape != (len(leaves), 3):
        raise ValueError(f"colors must be one RGB colour or one per leaf ({len(leaves)}, 3), got {c.shape}")
    return c


def render_boxes(boxes: np.ndarray, colors: np.ndarray, camera: Camera | None = None, size: int = 128,
                 background: Background = (255, 255, 255), *, kinds: np.ndarray | None = None,
                 light: Sequence[float] = DEFAULT_LIGHT, ambient: float = 0.35, edges: bool = True,
                 supersample: int = 2) -> np.ndarray:
    """boxes (B, 10), colors (B, 3) -> (size, size, 3) uint8, drawn ``supersample`` times larger
    and area-averaged down (anti-aliasing)."""
    camera = camera or Camera()
    big = size * supersample
    fragments = rasterize_boxes(boxes, camera, big, kinds)
    bg = background_image(background, big)
    image = shade(fragments, colors, camera, bg, light, ambient, edges)
    if supersample > 1:
        image = cv2.resize(image, (size, size), interpolation=cv2.INTER_AREA)
    return image


def render_shape(shape: Shape, camera: Camera | None = None, size: int = 128,
                 colors: str | Color | np.ndarray = "semantic", background: Background = (255, 255, 255),
                 **options) -> np.ndarray:
    """Draw the leaf boxes of a shape: (size, size, 3) uint8 RGB.

    colors: "semantic" | "shaded" | RGB | (L, 3) per leaf; background: RGB or an (h, w, 3) image.
    options: ``kinds`` (L,) part geometry, ``light``, ``ambient``, ``edges``, ``supersample``
    (see ``render_boxes``).
    """
    return render_boxes(shape.leaf_boxes(), shape_colors(shape, colors), camera, size, background, **options)


def render_mask(shape: Shape, camera: Camera | None = None, size: int = 128,
                kinds: np.ndarray | None = None) -> np.ndarray:
    """(size, size) bool: the pixels the shape's leaf boxes cover."""
    return rasterize_boxes(shape.leaf_boxes(), camera or Camera(), size, kinds).mask


def render_points(points: np.ndarray, colors: Color | np.ndarray | None = None, camera: Camera | None = None,
                  size: int = 128, background: Background = (255, 255, 255), radius: float | None = None,
                  supersample: int = 2) -> np.ndarray:
    """Draw a point cloud as depth-tested disk splats: (size, size, 3) uint8 RGB.

    points: (N, 3); colors: (N, 3) or (3,) RGB, uint8 or floats in [0, 1] (None: one blue shaded by
    depth, nearer brighter); radius: splat radius in output pixels (default size / 110).
    """
    camera = camera or Camera()
    points = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    big = size * supersample
    r = (size / 110 if radius is None else radius) * supersample
    uv, depth = camera.project(points, big)
    rgb = _point_colors(colors, len(points), depth)
    ok = np.isfinite(uv).all(1)
    nearest_first = np.argsort(depth[ok], kind="stable")
    uv, rgb = uv[ok][nearest_first], rgb[ok][nearest_first]
    reach = int(np.ceil(r))
    dy, dx = np.mgrid[-reach:reach + 1, -reach:reach + 1]
    disk = (dx ** 2 + dy ** 2) <= max(r, 0.5) ** 2
    dx, dy = dx[disk], dy[disk]  # (K,)
    col = np.floor(uv[:, 0])[:, None].astype(np.int64) + dx  # (N, K)
    row = np.floor(uv[:, 1])[:, None].astype(np.int64) + dy
    inside = (col >= 0) & (col < big) & (row >= 0) & (row < big)
    pixel = (row * big + col)[inside]
    owner = np.broadcast_to(np.arange(len(uv))[:, None], col.shape)[inside]
    nearest = np.full(big * big, len(uv))  # per pixel, the nearest point splatted on it (len(uv): none)
    np.minimum.at(nearest, pixel, owner)
    drawn = nearest < len(uv)
    image = background_image(background, big).reshape(-1, 3).copy()
    image[drawn] = rgb[nearest[drawn]]
    image = np.clip(np.round(image), 0, 255).astype(np.uint8).reshape(big, big, 3)
    if supersample > 1:
        image = cv2.resize(image, (size, size), interpolation=cv2.INTER_AREA)
    return image


def _point_colors(colors: Color | np.ndarray | None, n: int, depth: np.ndarray) -> np.ndarray:
    """(n, 3) float 0..255 point colours."""
    if colors is None:
        finite = depth[np.isfinite(depth)]
        lo, hi = (finite.min(), finite.max()) if len(finite) else (0.0, 1.0)
        near = 1 - (depth - lo) / max(hi - lo, 1e-9)
        return np.asarray(POINT_COLOR, dtype=np.float64) * (0.55 + 0.45 * near[:, None])
    c = np.asarray(colors)
    scale = 255.0 if np.issubdtype(c.dtype, np.floating) and c.size and c.max() <= 1.0 else 1.0
    c = c.astype(np.float64) * scale
    if c.shape == (3,):
        return np.tile(c, (n, 1))
    if c.shape != (n, 3):
        raise ValueError(f"point colours must be (3,) or ({n}, 3), got {c.shape}")
    return c
