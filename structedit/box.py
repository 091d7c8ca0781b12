"""Oriented boxes: the 12-d file form, the 10-d inner form, and points on their surfaces.

A box is ``[cx, cy, cz, sx, sy, sz, qw, qx, qy, qz]`` (10-d): centre, full edge lengths along the
box's own axes, and the unit quaternion rotating the world axes onto the box axes. Files store
``[center(3), size(3), xdir(3), ydir(3)]`` (12-d) with ``zdir = xdir x ydir``.
"""
from __future__ import annotations

import numpy as np
import torch

from .quaternion import matrix_to_quat, quat_canonical, quat_rotate, quat_to_matrix

ORTHO_TOLERANCE = 0.05  # axes further than this from orthonormal are an error, closer are repaired


class BoxError(ValueError):
    """A box that cannot be read: non-finite numbers, negative sizes, or degenerate axes."""


def box12_to_box10(box12) -> np.ndarray:
    """(12,) file box -> (10,) box with canonical quaternion; near-orthonormal axes are repaired."""
    b = np.asarray(box12, dtype=np.float64)
    if b.shape != (12,):
        raise BoxError(f"a box has 12 numbers, got {b.size}")
    if not np.isfinite(b).all():
        raise BoxError("box holds NaN or infinite numbers")
    if (b[3:6] < 0).any():
        raise BoxError(f"box has negative size {b[3:6].tolist()}")
    x, y = b[6:9], b[9:12]
    nx, ny = np.linalg.norm(x), np.linalg.norm(y)
    if abs(nx - 1) > ORTHO_TOLERANCE or abs(ny - 1) > ORTHO_TOLERANCE or abs(x @ y) > ORTHO_TOLERANCE:
        raise BoxError(f"box axes are far from orthonormal (|x|={nx:.3f}, |y|={ny:.3f}, x.y={x @ y:.3f})")
    x = x / nx
    y = y - (y @ x) * x
    y = y / np.linalg.norm(y)
    z = np.cross(x, y)
    quat = matrix_to_quat(np.stack([x, y, z], axis=1))
    return np.concatenate([b[:3], b[3:6], quat])


def box10_to_box12(box10) -> np.ndarray:
    """(10,) box -> (12,) file box ``[center, size, xdir, ydir]``."""
    b = np.asarray(box10, dtype=np.float64)
    m = quat_to_matrix(b[6:10] / np.linalg.norm(b[6:10]))
    return np.concatenate([b[:3], b[3:6], m[:, 0], m[:, 1]])


def _unit_cube_grid(n: int = 5) -> tuple[np.ndarray, np.ndarray]:
    """``6 n^2`` points on the faces of the cube [-0.5, 0.5]^3 and the axis each face is normal to."""
    t = (np.arange(n) + 0.5) / n - 0.5
    u, v = np.meshgrid(t, t, indexing="ij")
    u, v = u.ravel(), v.ravel()
    points, normal_axis = [], []
    for axis in range(3):
        a, b = [k for k in range(3) if k != axis]
        for side in (-0.5, 0.5):
            p = np.zeros((n * n, 3))
            p[:, axis], p[:, a], p[:, b] = side, u, v
            points.append(p)
            normal_axis.append(np.full(n * n, axis))
    return np.concatenate(points), np.concatenate(normal_axis)


CUBE_POINTS, CUBE_FACE_AXIS = _unit_cube_grid()  # (150, 3), (150,)


def box_points(boxes: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """The 150 face-grid points of each box and their area weights.

    boxes: (B, 10) -> points (B, 150, 3), weights (B, 150) summing to 1 per box.
    """
    cube = torch.as_tensor(CUBE_POINTS, dtype=boxes.dtype, device=boxes.device)
    axis = torch.as_tensor(CUBE_FACE_AXIS, device=boxes.device)
    size = boxes[:, 3:6]
    quat = boxes[:, 6:10] / boxes[:, 6:10].norm(dim=-1, keepdim=True).clamp_min(1e-12)
    local = cube[None] * size[:, None, :]  # (B, 150, 3)
    points = quat_rotate(quat[:, None, :], local) + boxes[:, None, :3]
    face_area = torch.stack([size[:, 1] * size[:, 2], size[:, 0] * size[:, 2], size[:, 0] * size[:, 1]], 1)
    weights = face_area[:, axis]  # (B, 150)
    weights = weights / weights.sum(dim=1, keepdim=True).clamp_min(1e-12)
    return points, weights


def box_surface_area(boxes: np.ndarray) -> np.ndarray:
    """boxes: (M, 10) -> (M,) total surface area."""
    s = np.asarray(boxes)[:, 3:6]
    return 2 * (s[:, 0] * s[:, 1] + s[:, 1] * s[:, 2] + s[:, 0] * s[:, 2])


def sample_box_surfaces(boxes: np.ndarray, n: int, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """Area-weighted uniform points on the surfaces of a set of boxes, deterministic for a seed.

    boxes: (M, 10) -> points (n, 3), box index (n,) of each point.
    """
    boxes = np.asarray(boxes, dtype=np.float64).reshape(-1, 10)
    rng = np.random.default_rng(seed)
    s = boxes[:, 3:6]
    face_area = np.stack([s[:, 1] * s[:, 2], s[:, 0] * s[:, 2], s[:, 0] * s[:, 1]], 1)  # (M, 3)
    face_area = np.repeat(face_area, 2, axis=1)  # (M, 6): -x, +x, -y, +y, -z, +z
    p = face_area.ravel()
    total = p.sum()
    p = np.full_like(p, 1 / p.size) if total <= 0 else p / total
    face = rng.choice(p.size, size=n, p=p)
    box_idx, face_idx = face // 6, face % 6
    axis, side = face_idx // 2, (face_idx % 2) - 0.5
    local = rng.random((n, 3)) - 0.5
    local[np.arange(n), axis] = side
    local *= s[box_idx]
    points = quat_rotate(boxes[box_idx, 6:10], local) + boxes[box_idx, :3]
    return points, box_idx


def canonical_box(box10: np.ndarray) -> np.ndarray:
    """The same box with a canonical (w >= 0) quaternion. box10: (..., 10)."""
    b = np.array(box10, dtype=np.float64)
    b[..., 6:10] = quat_canonical(b[..., 6:10] / np.linalg.norm(b[..., 6:10], axis=-1, keepdims=True))
    return b
