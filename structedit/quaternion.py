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
    """The sign of q with w >= 0 (q and -q are the same rotation). q: (..., 4)."""
    sign = (q[..., :1] >= 0) * 2.0 - 1.0
    if isinstance(q, torch.Tensor):
        sign = sign.to(q.dtype)
    return q * sign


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
    # Shepperd's method: pick the largest of 4 candidate denominators for stability.
    trace = np.trace(m, axis1=1, axis2=2)
    cand = np.stack([trace, m[:, 0, 0], m[:, 1, 1], m[:, 2, 2]], axis=1)
    pick = cand.argmax(axis=1)
    q = np.empty((len(m), 4))
    for i, (r, k) in enumerate(zip(m, pick)):
        if k == 0:
            s = np.sqrt(1.0 + trace[i]) * 2
            q[i] = [0.25 * s, (r[2, 1] - r[1, 2]) / s, (r[0, 2] - r[2, 0]) / s, (r[1, 0] - r[0, 1]) / s]
        elif k == 1:
            s = np.sqrt(max(1.0 + r[0, 0] - r[1, 1] - r[2, 2], 1e-300)) * 2
            q[i] = [(r[2, 1] - r[1, 2]) / s, 0.25 * s, (r[0, 1] + r[1, 0]) / s, (r[0, 2] + r[2, 0]) / s]
        elif k == 2:
            s = np.sqrt(max(1.0 + r[1, 1] - r[0, 0] - r[2, 2], 1e-300)) * 2
            q[i] = [(r[0, 2] - r[2, 0]) / s, (r[0, 1] + r[1, 0]) / s, 0.25 * s, (r[1, 2] + r[2, 1]) / s]
        else:
            s = np.sqrt(max(1.0 + r[2, 2] - r[0, 0] - r[1, 1], 1e-300)) * 2
            q[i] = [(r[1, 0] - r[0, 1]) / s, (r[0, 2] + r[2, 0]) / s, (r[1, 2] + r[2, 1]) / s, 0.25 * s]
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    return quat_canonical(q).reshape(*batch, 4)


def quat_rotate(q, v):
    """Rotate vectors v (..., 3) by unit quaternions q (..., 4) (broadcasting)."""
    m = quat_to_matrix(q)
    if isinstance(v, torch.Tensor):
        return (m @ v.unsqueeze(-1)).squeeze(-1)
    return (m @ v[..., None])[..., 0]
