"""Turns between a cloud's own axes and the upright frame the models work in (y up, facing as the
training shapes): the up axis (``up_matrix``) and the yaw about y (``yaw_matrix``, ``footprint_yaw``).

A cloud given with ``--up z`` (the ModelNet / ShapeNet convention) is turned by ``up_matrix("z")``,
a proper rotation (no mirror) that takes +z to +y; its yaw is then found by
``PartSegmenter.find_yaw``. Every output is turned back with the transposes.
"""
from __future__ import annotations

import numpy as np

UP_AXES = ("x", "y", "z", "-x", "-y", "-z")
_UP_MATRICES = {  # proper rotations taking each axis to +y
    "y": np.eye(3),
    "-y": np.diag([1.0, -1.0, -1.0]),  # half a turn about x
    "z": np.array([[1.0, 0, 0], [0, 0, 1], [0, -1, 0]]),  # a quarter turn about x: z -> y, y -> -z
    "-z": np.array([[1.0, 0, 0], [0, 0, -1], [0, 1, 0]]),
    "x": np.array([[0.0, -1, 0], [1, 0, 0], [0, 0, 1]]),  # a quarter turn about z: x -> y, y -> -x
    "-x": np.array([[0.0, 1, 0], [-1, 0, 0], [0, 0, 1]]),
}


def opposite_axis(up: str) -> str:
    """The axis of ``UP_AXES`` pointing the other way ("x" -> "-x", "-z" -> "z")."""
    return up[1:] if up.startswith("-") else "-" + up


def up_matrix(up: str) -> np.ndarray:
    """(3, 3) proper rotation that takes the axis ``up`` (one of ``UP_AXES``) to +y."""
    from structedit.errors import InputError

    if up not in _UP_MATRICES:
        raise InputError(f"up axis {up!r}: use one of {', '.join(UP_AXES)}")
    return _UP_MATRICES[up].copy()


def yaw_matrix(yaw: float) -> np.ndarray:
    """(3, 3) rotation about y by ``yaw`` radians: a direction at angle phi in the x-z plane
    (``(cos phi, 0, sin phi)``) goes to angle phi - yaw."""
    c, s = np.cos(yaw), np.sin(yaw)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def rotate_shape(shape, rotation: np.ndarray):
    """A copy of a ``Shape`` turned about the origin by the (3, 3) proper rotation: centres and
    box orientations turned, sizes kept."""
    from structedit.quaternion import matrix_to_quat, quat_mul

    turn = matrix_to_quat(rotation)
    out = shape.copy()
    for _, part in out.walk():
        box = part.box.copy()
        box[:3] = rotation @ box[:3]
        box[6:10] = quat_mul(turn, box[6:10])
        part.box = box
    return out


def footprint_yaw(points: np.ndarray) -> float:
    """points (N, 3), y up -> the angle in (-pi/4, pi/4] of the smallest rectangle around their
    x-z footprint (``boxes.fit_obb``'s upright box): ``yaw_matrix`` of it lines the rectangle up
    with x and z, as the training shapes' seats, legs and backs are."""
    from structedit.quaternion import quat_to_matrix

    from .boxes import fit_obb

    axes = quat_to_matrix(fit_obb(points)[6:10])  # (3, 3) columns x', y, z'
    return float(np.arctan2(axes[2, 0], axes[0, 0]))
