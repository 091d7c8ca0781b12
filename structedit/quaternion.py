"""Unit quaternions (w, x, y, z) on numpy arrays or torch tensors of shape (..., 4)."""
from __future__ import annotations

import numpy as np
import torch


def _stack(parts, like):
    if isinstance(like, torch.Tensor):
        return torch.stack(parts, dim=-1)
    return np.stack(parts, axis=-1)


def quat_mul(a, b):
    """Hamilton product a*b. a, b: (..., 4) -> (..., 4)."""
    aw, ax, ay, az = a[..., 0], a[..., 1], a[..., 2], a[..., 3]
    bw, bx, by, bz = b[..., 0], b[..., 1], b[..., 2], b[..., 3]
    return _stack([
        aw * bw - ax * bx - ay * by - az * bz,
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
    ], a)


def quat_conj(q):
    """Conjugate (the inverse of a unit quaternion). q: (..., 4)."""
    return _stack([q[..., 0], -q[..., 1], -q[..., 2], -q[..., 3]], q)


def quat_canonical(q):
    """The sign of q whose first non-zero component (w, then x, y, z) is positive: w >= 0, and
    for w == 0 (half turns) the tie is broken too, so a rotation has one canonical form.
    q and -q are the same rotation. q: (..., 4)."""
    if isinstance(q, torch.Tensor):
        first = (q != 0).to(torch.uint8).argmax(dim=-1, keepdim=True)
        lead = torch.gather(q, -1, first)
        return q * torch.where(lead < 0, -1.0, 1.0).to(q.dtype)
    q = np.asarray(q)
    first = (q != 0).argmax(axis=-1)[..., None]
    lead = np.take_along_axis(q, first, axis=-1)
    return q * np.where(lead < 0, -1.0, 1.0)


def quat_to_matrix(q):
    """Rotation matrices whose columns are the rotated x, y, z axes. q: (..., 4) -> (..., 3, 3)."""
    w, x, y, z = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    rows = [
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ]
    stacked = [_stack(r, q) for r in rows]  # 3 x (..., 3)
    if isinstance(q, torch.Tensor):
        return torch.stack(stacked, dim=-2)
    return np.stack(stacked, axis=-2)


def matrix_to_quat(m: np.ndarray) -> np.ndarray:
    """Canonical unit quaternion of proper rotation matrices. m: (..., 3, 3) -> (..., 4)."""
    m = np.asarray(m, dtype=np.float64)
    batch = m.shape[:-2]
    m = m.reshape(-1, 3, 3)
    m00, m01, m02 = m[:, 0, 0], m[:, 0, 1], m[:, 0, 2]
    m10, m11, m12 = m[:, 1, 0], m[:, 1, 1], m[:, 1, 2]
    m20, m21, m22 = m[:, 2, 0], m[:, 2, 1], m[:, 2, 2]
    trace = m00 + m11 + m22
    # Shepperd's method: of the 4 candidate denominators use the largest, for stability.
    pick = np.stack([trace, m00, m11, m22], axis=1).argmax(axis=1)
    s = 2 * np.sqrt(np.maximum(np.stack([1 + trace, 1 + m00 - m11 - m22, 1 + m11 - m00 - m22,
                                         1 + m22 - m00 - m11], axis=1), 1e-300))  # (K, 4)
    s0, s1, s2, s3 = s[:, 0], s[:, 1], s[:, 2], s[:, 3]
    candidates = np.stack([
        np.stack([0.25 * s0, (m21 - m12) / s0, (m02 - m20) / s0, (m10 - m01) / s0], axis=1),
        np.stack([(m21 - m12) / s1, 0.25 * s1, (m01 + m10) / s1, (m02 + m20) / s1], axis=1),
        np.stack([(m02 - m20) / s2, (m01 + m10) / s2, 0.25 * s2, (m12 + m21) / s2], axis=1),
        np.stack([(m10 - m01) / s3, (m02 + m20) / s3, (m12 + m21) / s3, 0.25 * s3], axis=1),
    ], axis=1)  # (K, 4 candidates, 4)
    q = candidates[np.arange(len(m)), pick]
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    return quat_canonical(q).reshape(*batch, 4)


def quat_rotate(q, v):
    """Rotate vectors v (..., 3) by unit quaternions q (..., 4) (broadcasting)."""
    m = quat_to_matrix(q)
    if isinstance(v, torch.Tensor):
        return (m @ v.unsqueeze(-1)).squeeze(-1)
    return (m @ v[..., None])[..., 0]
