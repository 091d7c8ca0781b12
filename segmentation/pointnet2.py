"""PointNet++ building blocks in batched torch (no compiled extensions).

Farthest point sampling, k-nearest-neighbour grouping (kNN instead of ball query: every group has
exactly k members, no padding), shared MLPs with max pooling (set abstraction) and feature
propagation by inverse-distance interpolation from the 3 nearest coarse points.

Speed on a CPU: everything that carries gradients is batched torch; the neighbour *indices* (no
gradient) come from scipy's k-d tree per cloud, several times faster than a dense ``cdist`` + top-k
on one CPU thread. A set abstraction may take the first ``centres`` points instead of FPS
(``sampling="first"``): the clouds arrive in random order, so that is a uniform random subsample at
no cost, used for the large first level; FPS serves the small second level.
"""
from __future__ import annotations

import numpy as np
import torch
from scipy.spatial import cKDTree
from torch import nn


def farthest_point_sample(xyz: torch.Tensor, m: int) -> torch.Tensor:
    """Indices of ``m`` farthest-point samples, starting from point 0 (deterministic).

    xyz: (B, N, 3) -> (B, m) long.
    """
    b, n, _ = xyz.shape
    coords = xyz.detach().permute(2, 0, 1).contiguous()  # (3, B, N)
    idx = torch.zeros(b, m, dtype=torch.long, device=xyz.device)
    dist = torch.full((b, n), float("inf"), device=xyz.device, dtype=xyz.dtype)
    last = torch.zeros(b, 1, dtype=torch.long, device=xyz.device)
    for i in range(1, m):
        centre = coords.gather(2, last[None].expand(3, -1, -1))  # (3, B, 1)
        torch.minimum(dist, (coords - centre).pow(2).sum(0), out=dist)
        last = dist.argmax(dim=1, keepdim=True)
        idx[:, i] = last[:, 0]
    return idx


def gather(x: torch.Tensor, idx: torch.Tensor) -> torch.Tensor:
    """Rows of ``x`` by per-batch indices. x: (B, N, C), idx: (B, ...) -> (B, ..., C).
    (``index_select`` on the rows of all clouds: about twice as fast as ``torch.gather`` on a CPU.)"""
    b, n, c = x.shape
    flat = idx.reshape(b, -1) + n * torch.arange(b, device=idx.device)[:, None]  # (B, P) rows of (B * N, C)
    return x.reshape(b * n, c).index_select(0, flat.reshape(-1)).reshape(*idx.shape, c)


def knn(query: torch.Tensor, ref: torch.Tensor, k: int) -> tuple[torch.Tensor, torch.Tensor]:
    """The k nearest ``ref`` points of each query point.

    query: (B, M, 3), ref: (B, N, 3) -> (squared distances (B, M, k), indices (B, M, k)), nearest
    first; no gradient.
    """
    k = min(k, ref.shape[1])
    q = query.detach().cpu().numpy()
    r = ref.detach().cpu().numpy()
    dist = np.empty((len(q), q.shape[1], k), dtype=np.float32)
    idx = np.empty((len(q), q.shape[1], k), dtype=np.int64)
    for b in range(len(q)):
        d, i = cKDTree(r[b]).query(q[b], k)
        dist[b], idx[b] = np.reshape(d, (-1, k)) ** 2, np.reshape(i, (-1, k))
    return torch.from_numpy(dist).to(query.device), torch.from_numpy(idx).to(query.device)


class SharedMLP(nn.Module):
    """Linear -> BatchNorm -> ReLU layers applied to the last dimension of any (..., C) tensor."""

    def __init__(self, widths: list[int]):
        super().__init__()
        layers = []
        for c_in, c_out in zip(widths[:-1], widths[1:]):
            layers += [nn.Linear(c_in, c_out, bias=False), nn.BatchNorm1d(c_out), nn.ReLU(inplace=True)]
        self.layers = nn.Sequential(*layers)
        self.out_channels = widths[-1]

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """x: (..., C) -> (..., C'). In eval mode each BatchNorm is folded into its Linear (one
        ``addmm`` per layer; the same result, less memory traffic)."""
        shape = x.shape
        y = x.reshape(-1, shape[-1])  # (prod(...), C)
        if self.training:
            y = self.layers(y)
        else:
            for linear, norm, _ in zip(*[iter(self.layers)] * 3):
                scale = norm.weight * torch.rsqrt(norm.running_var + norm.eps)  # (C',)
                y = torch.addmm(norm.bias - norm.running_mean * scale, y, (linear.weight * scale[:, None]).t()).relu_()
        return y.reshape(*shape[:-1], self.out_channels)


class SetAbstraction(nn.Module):
    """Sample ``centres`` points (FPS, or the first ones), group ``k`` neighbours, MLP, max-pool.

    Inputs to the MLP: neighbour offsets divided by ``radius`` (3) and the neighbour features (C).
    """

    def __init__(self, centres: int, k: int, radius: float, in_channels: int, widths: list[int],
                 sampling: str = "fps"):
        super().__init__()
        if sampling not in ("fps", "first"):
            raise ValueError(f"sampling must be 'fps' or 'first', got {sampling!r}")
        self.centres, self.k, self.radius, self.sampling = centres, k, radius, sampling
        self.mlp = SharedMLP([3 + in_channels] + widths)
        self.out_channels = widths[-1]

    def forward(self, xyz: torch.Tensor, feats: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """xyz: (B, N, 3), feats: (B, N, C) -> centres (B, M, 3), features (B, M, C')."""
        if self.centres >= xyz.shape[1]:
            new_xyz = xyz
        elif self.sampling == "first":
            new_xyz = xyz[:, :self.centres]  # (B, M, 3)
        else:
            new_xyz = gather(xyz, farthest_point_sample(xyz, self.centres))  # (B, M, 3)
        _, nbr = knn(new_xyz, xyz, self.k)  # (B, M, k)
        offsets = (gather(xyz, nbr) - new_xyz[:, :, None, :]) / self.radius  # (B, M, k, 3)
        grouped = torch.cat([offsets, gather(feats, nbr)], dim=-1)  # (B, M, k, 3 + C)
        return new_xyz, self.mlp(grouped).amax(dim=2)


class LocalGeometry(nn.Module):
    """The shape of the cloud right around each query point: its ``k`` nearest cloud points'
    offsets divided by ``radius``, MLP, max-pooled. At the finest scale there is (the centres of
    the set abstractions are coarser), so that the points on either side of a junction of two
    parts can tell which surface they lie on."""

    def __init__(self, k: int, radius: float, widths: list[int]):
        super().__init__()
        self.k, self.radius = k, radius
        self.mlp = SharedMLP([3] + widths)
        self.out_channels = widths[-1]

    def forward(self, query: torch.Tensor, cloud: torch.Tensor) -> torch.Tensor:
        """query: (B, Q, 3), cloud: (B, N, 3) -> (B, Q, C')."""
        _, nbr = knn(query, cloud, self.k)  # (B, Q, k)
        offsets = (gather(cloud, nbr) - query[:, :, None, :]) / self.radius  # (B, Q, k, 3)
        return self.mlp(offsets).amax(dim=2)


class GlobalAbstraction(nn.Module):
    """MLP on [xyz, features] of all points, max-pooled to one vector per cloud."""

    def __init__(self, in_channels: int, widths: list[int]):
        super().__init__()
        self.mlp = SharedMLP([3 + in_channels] + widths)
        self.out_channels = widths[-1]

    def forward(self, xyz: torch.Tensor, feats: torch.Tensor) -> torch.Tensor:
        """xyz: (B, M, 3), feats: (B, M, C) -> (B, C')."""
        return self.mlp(torch.cat([xyz, feats], dim=-1)).amax(dim=1)


class FeaturePropagation(nn.Module):
    """Interpolate coarse features onto fine points (inverse squared distance, 3 nearest), concat the
    fine points' skip features, MLP."""

    def __init__(self, coarse_channels: int, skip_channels: int, widths: list[int]):
        super().__init__()
        self.mlp = SharedMLP([coarse_channels + skip_channels] + widths)
        self.out_channels = widths[-1]

    def forward(self, fine_xyz: torch.Tensor, coarse_xyz: torch.Tensor | None, coarse: torch.Tensor,
                skip: torch.Tensor) -> torch.Tensor:
        """fine_xyz: (B, N, 3); coarse_xyz: (B, M, 3), or None for one global vector coarse: (B, C);
        coarse: (B, M, C); skip: (B, N, S) -> (B, N, C')."""
        if coarse_xyz is None:
            interp = coarse[:, None, :].expand(-1, fine_xyz.shape[1], -1)  # (B, N, C)
        else:
            dist, idx = knn(fine_xyz, coarse_xyz, 3)  # (B, N, 3)
            w = 1.0 / (dist + 1e-8)
            w = w / w.sum(dim=-1, keepdim=True)
            interp = (gather(coarse, idx) * w[..., None]).sum(dim=2)  # (B, N, C)
        return self.mlp(torch.cat([interp, skip], dim=-1))
