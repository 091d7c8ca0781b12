"""A pinhole camera on a sphere around the origin, looking at the origin, y up.

``azimuth`` turns the camera about the y axis (0 degrees: on the +z axis, 90: on the +x axis),
``elevation`` lifts it above the xz plane, ``distance`` is its distance to the origin and ``fov``
the full vertical and horizontal field of view (images are square). Shapes are unit-sphere
normalised, so the default distance frames a whole shape with a small margin.

Pixel ``(u, v)`` = (column, row), row 0 at the top; pixel centres at ``i + 0.5``.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

NEAR = 1e-3  # points closer to the camera plane than this are not projected


@dataclass(frozen=True)
class Camera:
    """Viewpoint in degrees and shape units."""

    azimuth: float = 35.0
    elevation: float = 20.0
    distance: float = 3.2
    fov: float = 40.0

    def __post_init__(self):
        if not -90.0 < self.elevation < 90.0:
            raise ValueError(f"camera elevation must be in (-90, 90) degrees, got {self.elevation}")
        if not self.distance > 0:
            raise ValueError(f"camera distance must be positive, got {self.distance}")
        if not 0.0 < self.fov < 180.0:
            raise ValueError(f"camera fov must be in (0, 180) degrees, got {self.fov}")

    @property
    def position(self) -> np.ndarray:
        """(3,) the eye in world coordinates."""
        az, el = np.radians(self.azimuth), np.radians(self.elevation)
        return self.distance * np.array([np.cos(el) * np.sin(az), np.sin(el), np.cos(el) * np.cos(az)])

    @property
    def axes(self) -> np.ndarray:
        """(3, 3) rows: the camera's right, up and forward (viewing) directions in world coordinates."""
        forward = -self.position / self.distance
        right = np.cross(forward, [0.0, 1.0, 0.0])
        right /= np.linalg.norm(right)
        up = np.cross(right, forward)
        return np.stack([right, up, forward])

    def focal(self, size: int) -> float:
        """Focal length in pixels for a ``size`` x ``size`` image."""
        return 0.5 * size / np.tan(np.radians(self.fov) / 2)

    def to_camera(self, points: np.ndarray) -> np.ndarray:
        """points: (N, 3) world -> (N, 3) camera coordinates (x right, y up, z = depth forward)."""
        return (np.asarray(points, dtype=np.float64) - self.position) @ self.axes.T

    def project(self, points: np.ndarray, size: int) -> tuple[np.ndarray, np.ndarray]:
        """points: (N, 3) -> pixel coordinates (N, 2) as (u, v) floats and depth (N,).

        Points at depth <= NEAR get NaN pixel coordinates.
        """
        cam = self.to_camera(points)
        depth = cam[:, 2]
        with np.errstate(divide="ignore", invalid="ignore"):
            scale = np.where(depth > NEAR, self.focal(size) / depth, np.nan)
        uv = np.stack([size / 2 + cam[:, 0] * scale, size / 2 - cam[:, 1] * scale], axis=1)
        return uv, depth

    def ray_directions(self, size: int) -> np.ndarray:
        """(size, size, 3) unit world-space directions of the rays through each pixel centre."""
        t = (np.arange(size) + 0.5 - size / 2) / self.focal(size)
        x, y = np.meshgrid(t, -t)  # (size, size): column u -> x, row v -> -y
        d = x[..., None] * self.axes[0] + y[..., None] * self.axes[1] + self.axes[2]
        return d / np.linalg.norm(d, axis=-1, keepdims=True)
