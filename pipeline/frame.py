"""The similarity between a cloud's own frame and the unit-sphere frame the models work in.

Choice (as ``segmentation.clouds.normalize_points`` and the synthetic shapes): the centre is the
middle of the axis-aligned bounding box, the scale the largest distance of a point to it, so
``unit = (points - center) / scale``. Edits are made in the unit frame and mapped back, so every
output is in the input's frame.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from structedit.shape import Shape


@dataclass(frozen=True)
class Frame:
    """center : (3,) float; scale : float > 0."""

    center: np.ndarray
    scale: float

    @classmethod
    def fit(cls, points: np.ndarray) -> "Frame":
        """The unit-sphere frame of (N, 3) points."""
        from segmentation.clouds import normalize_points

        _, center, scale = normalize_points(points)
        return cls(np.asarray(center, dtype=np.float64), float(scale))

    def to_unit(self, points: np.ndarray) -> np.ndarray:
        """(N, 3) input-frame points -> (N, 3) unit-frame points (float64)."""
        return (np.asarray(points, dtype=np.float64) - self.center) / self.scale

    def from_unit(self, points: np.ndarray) -> np.ndarray:
        """(N, 3) unit-frame points -> (N, 3) input-frame points."""
        return np.asarray(points, dtype=np.float64) * self.scale + self.center

    def shape_from_unit(self, shape: Shape) -> Shape:
        """A copy of a unit-frame shape in the input frame (centres mapped, sizes scaled)."""
        return _map_boxes(shape, self.from_unit, self.scale)

    def shape_to_unit(self, shape: Shape) -> Shape:
        """A copy of an input-frame shape in the unit frame."""
        return _map_boxes(shape, self.to_unit, 1.0 / self.scale)

    def to_dict(self) -> dict:
        return {"center": self.center.tolist(), "scale": self.scale}


def _map_boxes(shape: Shape, move, scale: float) -> Shape:
    out = shape.copy()
    for _, part in out.walk():
        box = part.box.copy()
        box[:3] = move(box[None, :3])[0]
        box[3:6] *= scale
        part.box = box
    return out
