"""Randomised renders of shapes for training the image encoder (domain randomisation).

Every sample draws, from one ``numpy.random.Generator``: a viewpoint from a ``ViewRange``, the part
geometry (boxes, or leaves drawn as cylinders / rounded boxes), the part colours (semantic palette,
one colour, one colour per label, one per part), a low-frequency texture on the object, the light
and ambient level, outlines, a background (plain, gradient or texture), a jittered crop around the
object and then blur, sensor noise and JPEG compression. The crop follows the object's true mask
with the margin ``image_io.crop_to_foreground`` uses at prediction time, so training images and
cropped photos are framed alike.
"""
from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from structedit.shape import Shape

from .camera import Camera
from .image_io import CROP_MARGIN, square_crop
from .render import BOX, CYLINDER, ROUNDED, rasterize_boxes, shade, shape_colors


@dataclass(frozen=True)
class ViewRange:
    """Uniform ranges (lo, hi) of the camera parameters (degrees, shape units)."""

    azimuth: tuple[float, float] = (-180.0, 180.0)
    elevation: tuple[float, float] = (-5.0, 35.0)
    distance: tuple[float, float] = (2.6, 4.0)
    fov: tuple[float, float] = (30.0, 50.0)

    def sample(self, rng: np.random.Generator) -> Camera:
        return Camera(*(float(rng.uniform(*r)) for r in (self.azimuth, self.elevation, self.distance, self.fov)))


TRAIN_VIEWS = ViewRange()
# Unseen at training: views from higher up than any training view.
TEST_VIEWS = ViewRange(elevation=(40.0, 50.0), distance=(2.8, 3.6), fov=(35.0, 45.0))


def random_part_kinds(shape: Shape, rng: np.random.Generator) -> np.ndarray:
    """(L,) geometry kinds of the leaves: all boxes half of the time, else a mix per leaf."""
    n = len(shape.leaves())
    if rng.random() < 0.5:
        return np.full(n, BOX)
    weights = rng.dirichlet([1.0, 1.0, 1.0])
    return rng.choice([BOX, CYLINDER, ROUNDED], size=n, p=weights)


def random_part_colors(shape: Shape, rng: np.random.Generator) -> np.ndarray:
    """(L, 3) float leaf colours in one of four styles."""
    leaves = [path for path, p in shape.walk() if p.is_leaf]
    style = rng.choice(4, p=[0.2, 0.35, 0.3, 0.15])
    if style == 0:
        colors = shape_colors(shape, "semantic")
    elif style == 1:
        colors = np.tile(_random_color(rng), (len(leaves), 1))
    elif style == 2:
        palette = {label: _random_color(rng) for label in sorted(set(leaves))}
        colors = np.stack([palette[label] for label in leaves])
    else:
        colors = np.stack([_random_color(rng) for _ in leaves])
    return np.clip(colors * rng.uniform(0.85, 1.15, size=3), 0, 255)


def _random_color(rng: np.random.Generator) -> np.ndarray:
    return rng.uniform(20, 250, size=3)


def random_background(rng: np.random.Generator, size: int) -> np.ndarray:
    """(size, size, 3) uint8: plain (mostly light), a vertical gradient, or a coloured texture."""
    style = rng.choice(3, p=[0.5, 0.25, 0.25])
    base = rng.uniform(150, 255, size=3) if rng.random() < 0.7 else rng.uniform(0, 255, size=3)
    if style == 0:
        image = np.broadcast_to(base, (size, size, 3))
    elif style == 1:
        other = rng.uniform(0, 255, size=3)
        t = np.linspace(0, 1, size)[:, None, None]
        image = np.broadcast_to(base * (1 - t) + other * t, (size, size, 3))
    else:
        image = base * (1 + rng.uniform(0.1, 0.5) * low_frequency_noise(rng, size)[..., None])
    return np.clip(image, 0, 255).astype(np.uint8)


def low_frequency_noise(rng: np.random.Generator, size: int) -> np.ndarray:
    """(size, size) float noise in about [-1, 1], smooth over 1/4 to 1/32 of the image."""
    cells = int(rng.integers(4, 33))
    grid = rng.uniform(-1, 1, size=(cells, cells)).astype(np.float32)
    return cv2.resize(grid, (size, size), interpolation=cv2.INTER_CUBIC).astype(np.float64)


def random_light(rng: np.random.Generator) -> np.ndarray:
    """(3,) direction towards the light in camera axes, from the viewer's side."""
    return np.array([rng.uniform(-0.8, 0.8), rng.uniform(-0.2, 1.0), rng.uniform(-1.0, -0.3)])


def degrade(image: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """Blur, Gaussian noise and JPEG compression, each with some probability. (H, W, 3) uint8."""
    if rng.random() < 0.5:
        image = cv2.GaussianBlur(image, (0, 0), float(rng.uniform(0.3, 1.2)))
    if rng.random() < 0.5:
        noise = rng.normal(0, rng.uniform(1, 8), size=image.shape)
        image = np.clip(image + noise, 0, 255).astype(np.uint8)
    if rng.random() < 0.3:
        ok, data = cv2.imencode(".jpg", image, [cv2.IMWRITE_JPEG_QUALITY, int(rng.integers(30, 90))])
        image = cv2.imdecode(data, cv2.IMREAD_UNCHANGED)
    return image


def render_augmented(shape: Shape, rng: np.random.Generator, size: int = 96, render_size: int = 128,
                     views: ViewRange = TRAIN_VIEWS) -> np.ndarray:
    """One randomised, cropped (size, size, 3) uint8 RGB image of ``shape``."""
    camera = views.sample(rng)
    boxes = shape.leaf_boxes()
    fragments = rasterize_boxes(boxes, camera, render_size, random_part_kinds(shape, rng))
    colors = random_part_colors(shape, rng)
    background = random_background(rng, render_size)
    image = shade(fragments, colors, camera, background, random_light(rng), float(rng.uniform(0.2, 0.6)),
                  edges=bool(rng.random() < 0.3))
    mask = fragments.mask
    if rng.random() < 0.5:
        texture = 1 + rng.uniform(0.05, 0.3) * low_frequency_noise(rng, render_size)
        textured = np.clip(image * texture[..., None], 0, 255).astype(np.uint8)
        image = np.where(mask[..., None], textured, image)
    return degrade(_jittered_crop(image, mask, size, rng), rng)


def _jittered_crop(image: np.ndarray, mask: np.ndarray, size: int, rng: np.random.Generator) -> np.ndarray:
    """Square crop around the mask's bounding box, its centre and margin jittered a little."""
    rows, cols = np.flatnonzero(mask.any(1)), np.flatnonzero(mask.any(0))
    if len(rows) == 0:
        return cv2.resize(image, (size, size), interpolation=cv2.INTER_AREA)
    top, bottom, left, right = rows[0], rows[-1] + 1, cols[0], cols[-1] + 1
    side = max(bottom - top, right - left)
    dy, dx = rng.uniform(-0.04, 0.04, size=2) * side
    margin = CROP_MARGIN + rng.uniform(-0.05, 0.05)
    return square_crop(image, (top + dy, bottom + dy, left + dx, right + dx), size, margin)
