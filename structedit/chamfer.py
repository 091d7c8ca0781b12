"""Chamfer distances in pure torch (batched, differentiable, no compiled extension)."""
from __future__ import annotations

import torch

from .box import box_points


def chamfer(x: torch.Tensor, y: torch.Tensor, squared: bool = False,
            wx: torch.Tensor | None = None, wy: torch.Tensor | None = None) -> torch.Tensor:
    """Symmetric Chamfer distance: the mean of the two directed (weighted) mean NN distances.

    x: (B, N, 3), y: (B, M, 3); optional point weights wx: (B, N), wy: (B, M) summing to 1.
    Returns (B,). ``squared`` uses squared distances (the original's loss form); otherwise
    Euclidean distances (the paper's evaluation form).
    """
    d = torch.cdist(x, y)  # (B, N, M)
    if squared:
        d = d * d
    dx = d.min(dim=2).values  # (B, N)
    dy = d.min(dim=1).values  # (B, M)
    mx = dx.mean(1) if wx is None else (dx * wx).sum(1)
    my = dy.mean(1) if wy is None else (dy * wy).sum(1)
    return 0.5 * (mx + my)


def box_distance(a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
    """Area-weighted squared Chamfer between the face-grid points of paired boxes.

    a, b: (B, 10) -> (B,). The box loss and the matching cost; the weights carry no gradient.
    """
    pa, wa = box_points(a)
    pb, wb = box_points(b)
    return chamfer(pa, pb, squared=True, wx=wa.detach(), wy=wb.detach())


def box_distance_matrix(a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
    """All-pairs ``box_distance``. a: (N, 10), b: (M, 10) -> (N, M)."""
    n, m = len(a), len(b)
    if n == 0 or m == 0:
        return a.new_zeros((n, m))
    return box_distance(a.repeat_interleave(m, 0), b.repeat(n, 1)).view(n, m)
