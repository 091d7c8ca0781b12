"""Chamfer distances in pure torch (batched, differentiable, no compiled extension)."""
from __future__ import annotations

import torch

from .box import box_points


def squared_distances(x: torch.Tensor, y: torch.Tensor) -> torch.Tensor:
    """All-pairs squared Euclidean distances. x: (N, 3) or (B, N, 3), y: (M, 3) or (B, M, 3) -> (N, M) / (B, N, M).

    Computed as |x|^2 + |y|^2 - 2 x.y after moving both sets by the mean of ``x`` (which leaves
    the distances unchanged but keeps the cancellation error small), clamped at 0.
    """
    offset = x.detach().mean(dim=-2, keepdim=True)
    x, y = x - offset, y - offset
    x2, y2 = (x * x).sum(-1)[..., :, None], (y * y).sum(-1)[..., None, :]
    if x.dim() == 2:
        d2 = torch.addmm(y2, x, y.transpose(0, 1), alpha=-2)  # (N, M)
    else:
        d2 = torch.baddbmm(y2, x, y.transpose(-1, -2), alpha=-2)  # (B, N, M)
    return d2.add_(x2).clamp_min_(0)


def chamfer(x: torch.Tensor, y: torch.Tensor, squared: bool = False,
            wx: torch.Tensor | None = None, wy: torch.Tensor | None = None) -> torch.Tensor:
    """Symmetric Chamfer distance: the mean of the two directed (weighted) mean NN distances.

    x: (B, N, 3), y: (B, M, 3); optional point weights wx: (B, N), wy: (B, M) summing to 1.
    Returns (B,). ``squared`` uses squared distances (the original's loss form); otherwise
    Euclidean distances (the paper's evaluation form). Differentiable in x and y; the gradient of
    a zero distance is zero.
    """
    d2 = squared_distances(x, y)  # (B, N, M)
    dx, dy = d2.amin(dim=2), d2.amin(dim=1)  # (B, N), (B, M)
    if not squared:
        dx, dy = dx.clamp_min(1e-24).sqrt(), dy.clamp_min(1e-24).sqrt()
    mx = dx.mean(1) if wx is None else (dx * wx).sum(1)
    my = dy.mean(1) if wy is None else (dy * wy).sum(1)
    return 0.5 * (mx + my)


def box_distance(a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
    """Area-weighted squared Chamfer between the face-grid points of paired boxes.

    a, b: (B, 10) -> (B,). The box loss and the matching cost; the weights carry no gradient.
    Symmetric, zero for equal boxes and the same for q and -q. The 5x5 face grid is symmetric, so
    two parameterisations of one physical box (axes permuted or flipped together with their sizes)
    give the same points and distance 0; the box *delta* between them is not the identity.
    """
    pa, wa = box_points(a)
    pb, wb = box_points(b)
    return chamfer(pa, pb, squared=True, wx=wa.detach(), wy=wb.detach())


def box_distance_matrix(a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
    """All-pairs ``box_distance``. a: (N, 10), b: (M, 10) -> (N, M)."""
    n, m = len(a), len(b)
    if n == 0 or m == 0:
        return a.new_zeros((n, m))
    pa, wa = box_points(a)  # (N, 150, 3), (N, 150)
    pb, wb = box_points(b)
    d2 = squared_distances(pa.reshape(-1, 3), pb.reshape(-1, 3)).view(n, -1, m, pb.shape[1])  # (N, 150, M, 150)
    da = (d2.amin(dim=3) * wa.detach()[:, :, None]).sum(1)  # (N, M)
    db = (d2.amin(dim=1) * wb.detach()[None]).sum(-1)  # (N, M)
    return 0.5 * (da + db)
