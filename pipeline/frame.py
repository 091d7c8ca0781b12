"""The similarity between a cloud's own frame and the upright unit-sphere frame the models work in.

``unit = R (points - center) / scale`` with ``R = yaw_matrix(yaw) @ up_matrix(up)``
(``segmentation.orientation``): the input's up axis turned to +y, then the turn about y that
faces the cloud as the training shapes (found by the segmenter, ``PartSegmenter.find_yaw``).
Choice (as ``segmentation.clouds.normalize_points`` and the synthetic shapes): ``center`` is the
middle of the axis-aligned bounding box of the turned cloud (kept in input coordinates) and
``scale`` the largest distance of a point to it. Edits are made in the unit frame and mapped
back, so every output is in the input's frame.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from segmentation.orientation import up_matrix, yaw_matrix
from structedit.quaternion import matrix_to_quat, quat_mul
from structedit.shape import Shape


@dataclass(frozen=True)
class Frame:
    """center : (3,) input coordinates; scale : float > 0; up : the input's up axis; yaw : radians."""

    center: np.ndarray
    scale: float
    up: str = "y"
    yaw: float = 0.0

    @classmethod
    def fit(cls, points: np.ndarray, up: str = "y", yaw: float = 0.0) -> "Frame":
        """The unit-sphere frame of (N, 3) points whose up axis is ``up``, turned by ``yaw``."""
        from segmentation.clouds import normalize_points

        rotation = yaw_matrix(yaw) @ up_matrix(up)
        _, center, scale = normalize_points(np.asarray(points, dtype=np.float64) @ rotation.T)
        return cls(rotation.T @ center, float(scale), up, float(yaw))

    @property
    def rotation(self) -> np.ndarray:
        """(3, 3) R: input directions -> unit-frame directions."""
        return yaw_matrix(self.yaw) @ up_matrix(self.up)

    def to_unit(self, points: np.ndarray) -> np.ndarray:
        """(N, 3) input-frame points -> (N, 3) unit-frame points (float64)."""
        return (np.asarray(points, dtype=np.float64) - self.center) @ self.rotation.T / self.scale

    def from_unit(self, points: np.ndarray) -> np.ndarray:
        """(N, 3) unit-frame points -> (N, 3) input-frame points."""
        return np.asarray(points, dtype=np.float64) * self.scale @ self.rotation + self.center

    def directions_to_unit(self, vectors: np.ndarray | None) -> np.ndarray | None:
        """(N, 3) input-frame directions (normals) -> unit-frame directions; None stays None."""
        return None if vectors is None else np.asarray(vectors, dtype=np.float64) @ self.rotation.T

    def directions_from_unit(self, vectors: np.ndarray | None) -> np.ndarray | None:
        """(N, 3) unit-frame directions -> input-frame directions; None stays None."""
        return None if vectors is None else np.asarray(vectors, dtype=np.float64) @ self.rotation

    def shape_from_unit(self, shape: Shape) -> Shape:
        """A copy of a unit-frame shape in the input frame (centres mapped, sizes scaled, boxes turned)."""
        return _map_boxes(shape, self.from_unit, self.scale, self.rotation.T)

    def shape_to_unit(self, shape: Shape) -> Shape:
        """A copy of an input-frame shape in the unit frame."""
        return _map_boxes(shape, self.to_unit, 1.0 / self.scale, self.rotation)

    def to_dict(self) -> dict:
        """What the summary JSON records: centre, scale, up axis, yaw (degrees) and the rotation."""
        return {"center": self.center.tolist(), "scale": self.scale, "up": self.up,
                "yaw_degrees": float(np.degrees(self.yaw)), "rotation": self.rotation.tolist()}


def _map_boxes(shape: Shape, move, scale: float, rotation: np.ndarray) -> Shape:
    out = shape.copy()
    turn = matrix_to_quat(rotation)
    for _, part in out.walk():
        box = part.box.copy()
        box[:3] = move(box[None, :3])[0]
        box[3:6] *= scale
        box[6:10] = quat_mul(turn, box[6:10])
        part.box = box
    return out
