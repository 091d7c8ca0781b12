"""Oriented boxes: the 12-d file form, the 10-d inner form, and points on their surfaces.

A box is ``[cx, cy, cz, sx, sy, sz, qw, qx, qy, qz]`` (10-d): centre, full edge lengths along the
box's own axes, and the unit quaternion rotating the world axes onto the box axes. Files store
``[center(3), size(3), xdir(3), ydir(3)]`` (12-d) with ``zdir = xdir x ydir``.
"""
from __future__ import annotations

import itertools
import math

import numpy as np
import torch

from .quaternion import matrix_to_quat, quat_canonical, quat_rotate, quat_to_matrix

ORTHO_TOLERANCE = 0.05  # axes further than this from orthonormal are an error, closer are repaired


class BoxError(ValueError):
    """A box that cannot be read: non-finite numbers, negative sizes, or degenerate axes."""


def box12_to_box10(box12) -> np.ndarray:
    """File boxes -> boxes with canonical quaternions. box12: (..., 12) -> (..., 10).

    ``zdir = xdir x ydir`` always, so any right-handed frame round-trips exactly. Axes within
    ``ORTHO_TOLERANCE`` of orthonormal (lengths, and the cosine between x and y) are repaired by
    Gram-Schmidt (x kept, y made orthogonal to it); further ones raise ``BoxError``.
    """
    try:
        b = np.asarray(box12, dtype=np.float64)
    except (TypeError, ValueError, OverflowError):
        raise BoxError("a box must be 12 numbers") from None
    if b.shape[-1:] != (12,):
        raise BoxError(f"a box has 12 numbers, got {b.shape[-1] if b.ndim else 0}")
    if not np.isfinite(b).all():
        raise BoxError("box holds NaN or infinite numbers")
    if (b[..., 3:6] < 0).any():
        raise BoxError(f"box has negative size {b[..., 3:6].min():.6g}")
    x, y = b[..., 6:9], b[..., 9:12]
    nx, ny = np.linalg.norm(x, axis=-1), np.linalg.norm(y, axis=-1)
    cos = (x * y).sum(-1) / np.maximum(nx * ny, 1e-300)
    far = (np.abs(nx - 1) > ORTHO_TOLERANCE) | (np.abs(ny - 1) > ORTHO_TOLERANCE) | (np.abs(cos) > ORTHO_TOLERANCE)
    if far.any():
        k = np.flatnonzero(far.ravel())[0]
        raise BoxError(f"box axes are far from orthonormal (|x|={nx.ravel()[k]:.3f}, "
                       f"|y|={ny.ravel()[k]:.3f}, cos(x,y)={cos.ravel()[k]:.3f})")
    x = x / nx[..., None]
    y = y - (y * x).sum(-1, keepdims=True) * x
    y = y / np.linalg.norm(y, axis=-1, keepdims=True)
    z = np.cross(x, y)
    quat = matrix_to_quat(np.stack([x, y, z], axis=-1))
    return np.concatenate([b[..., :6], quat], axis=-1)


def box10_to_box12(box10) -> np.ndarray:
    """Boxes -> file boxes ``[center, size, xdir, ydir]``. box10: (..., 10) -> (..., 12)."""
    b = np.asarray(box10, dtype=np.float64)
    q = b[..., 6:10]
    m = quat_to_matrix(q / np.linalg.norm(q, axis=-1, keepdims=True))  # (..., 3, 3)
    return np.concatenate([b[..., :6], m[..., :, 0], m[..., :, 1]], axis=-1)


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


def box_points(boxes):
    """The 150 face-grid points of each box and their area weights.

    boxes: (B, 10) torch tensor or numpy array -> points (B, 150, 3), weights (B, 150) summing to 1
    per box, of the same kind (numpy is much cheaper for the few boxes of a matching problem).
    """
    if isinstance(boxes, torch.Tensor):
        cube, floor = torch.as_tensor(CUBE_POINTS, dtype=boxes.dtype, device=boxes.device), torch.clamp_min
    else:
        boxes, cube, floor = np.asarray(boxes, dtype=np.float64), CUBE_POINTS, np.maximum
    size, quat = boxes[:, 3:6], boxes[:, 6:10]
    quat = quat / floor((quat * quat).sum(-1)[:, None] ** 0.5, 1e-12)
    local = cube[None] * size[:, None, :]  # (B, 150, 3)
    points = quat_rotate(quat[:, None, :], local) + boxes[:, None, :3]
    face_area = size[:, [1, 0, 0]] * size[:, [2, 2, 1]]  # (B, 3): area of the faces normal to x, y, z
    weights = face_area[:, CUBE_FACE_AXIS]  # (B, 150)
    return points, weights / floor(weights.sum(1)[:, None], 1e-12)


def box_surface_area(boxes: np.ndarray) -> np.ndarray:
    """boxes: (M, 10) -> (M,) total surface area."""
    s = np.asarray(boxes)[:, 3:6]
    return 2 * (s[:, 0] * s[:, 1] + s[:, 1] * s[:, 2] + s[:, 0] * s[:, 2])


def sample_box_surfaces(boxes: np.ndarray, n: int, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """Area-weighted uniform points on the surfaces of a set of boxes, deterministic for a seed.

    Each point picks a face with probability proportional to its area (inverse CDF of one uniform
    number), then a uniform position on it. Boxes of zero total area get points on their faces
    uniformly by face count.
    boxes: (M, 10) -> points (n, 3) float64, box index (n,) int of each point.
    """
    boxes = np.asarray(boxes, dtype=np.float64).reshape(-1, 10)
    rng = np.random.default_rng(seed)
    s = boxes[:, 3:6]
    face_area = np.stack([s[:, 1] * s[:, 2], s[:, 0] * s[:, 2], s[:, 0] * s[:, 1]], 1)  # (M, 3)
    face_area = np.repeat(face_area, 2, axis=1).ravel()  # (M * 6,): -x, +x, -y, +y, -z, +z
    if face_area.sum() <= 0:
        face_area = np.ones_like(face_area)
    cdf = np.cumsum(face_area)
    face = np.searchsorted(cdf, rng.random(n) * cdf[-1], side="right").clip(max=len(cdf) - 1)
    box_idx, face_idx = face // 6, face % 6
    local = rng.random((n, 3)) - 0.5
    local[np.arange(n), face_idx // 2] = (face_idx % 2) - 0.5
    local *= s[box_idx]
    rot = quat_to_matrix(boxes[:, 6:10] / np.linalg.norm(boxes[:, 6:10], axis=1, keepdims=True))  # (M, 3, 3)
    points = np.einsum("nij,nj->ni", rot[box_idx], local) + boxes[box_idx, :3]
    return points, box_idx


def canonical_box(box10: np.ndarray) -> np.ndarray:
    """A float64 copy of the box(es) with unit, canonical quaternions (``quat_canonical``).

    box10: (..., 10). A single box takes a scalar fast path (every ``Part`` calls this).
    """
    b = np.array(box10, dtype=np.float64)
    if b.shape == (10,):
        q = b[6:10].tolist()
        norm = math.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
        lead = next((v for v in q if v != 0), 1.0)
        b[6:10] /= norm if lead > 0 else -norm
        return b
    b[..., 6:10] = quat_canonical(b[..., 6:10] / np.linalg.norm(b[..., 6:10], axis=-1, keepdims=True))
    return b


# The 24 proper signed permutations of a box's axes: (3, 3) matrices P with det +1; a box with
# rotation R P and sizes |P^T| s is the same box as one with R and s, its axes renamed.
_AXIS_RENAMINGS = np.array([np.eye(3)[:, list(p)] * s for p in itertools.permutations(range(3))
                            for s in itertools.product((1, -1), repeat=3)
                            if np.linalg.det(np.eye(3)[:, list(p)] * s) > 0])
ALIGN_ANGLE_WEIGHT = 0.1  # aligned_box: size misfit (sum of squared log ratios) per radian of rotation


def axis_renaming(box: np.ndarray, like: np.ndarray) -> np.ndarray:
    """The renaming of the axes of ``box`` that makes them correspond to those of ``like``: the
    long axis to the long axis and so on (least ``sum log(size / like's size)^2``), then the least
    rotation between the two frames (``ALIGN_ANGLE_WEIGHT``). box, like: (10,) -> P (3, 3), a
    signed permutation with det +1: the renamed box has rotation ``R P`` and sizes ``|P|^T s``,
    and a point at box-local ``u`` of the renamed box lies at ``P u`` in the box's own frame."""
    box, like = canonical_box(box), canonical_box(like)
    frames = quat_to_matrix(box[6:10]) @ _AXIS_RENAMINGS  # (24, 3, 3)
    sizes = np.abs(_AXIS_RENAMINGS.transpose(0, 2, 1)) @ box[3:6]  # (24, 3)
    tiny = 1e-9 * max(box[3:6].max(), like[3:6].max(), 1e-12)
    misfit = np.square(np.log(np.maximum(sizes, tiny) / np.maximum(like[3:6], tiny))).sum(axis=1)
    cos = (np.einsum("ij,kij->k", quat_to_matrix(like[6:10]), frames) - 1) / 2
    return _AXIS_RENAMINGS[int(np.argmin(misfit + ALIGN_ANGLE_WEIGHT * np.arccos(np.clip(cos, -1, 1))))]


def aligned_box(box: np.ndarray, like: np.ndarray) -> np.ndarray:
    """The same box as ``box`` with its axes renamed after those of ``like`` (``axis_renaming``),
    so that the affine map from ``like`` onto it (``pipeline.backproject.box_maps``) does not
    squash a part along one axis and stretch it along another. box, like: (10,) -> (10,) float64."""
    box = canonical_box(box)
    renaming = axis_renaming(box, like)
    return np.concatenate([box[:3], np.abs(renaming.T) @ box[3:6], matrix_to_quat(quat_to_matrix(box[6:10]) @ renaming)])
