"""PartNet's detection-by-segmentation network, small enough to train on a 2-core CPU.

Backbone: PointNet++ SSG with kNN grouping. Sizes (defaults of ``SegmenterConfig``) were chosen for
about 0.4 s per batch of 6 clouds of 2,048 points on two CPU threads, so that a session's training
sees ~90,000 clouds (PartNet used 10,000 points, 512/128 centres and widths up to 1,024). The first
level stays narrow (it runs on the most points); the width goes where the context is:

- SA1: 512 centres (the first points of the randomly ordered cloud), 16 neighbours, MLP [32, 32, 64];
- SA2: 128 FPS centres, 16 neighbours, MLP [128, 128, 256];
- global: MLP [256, 512], max-pooled;
- FP3 (global -> SA2) [256], FP2 (-> SA1) [128, 128], FP1 (-> points, skip = xyz) [128, 96].

The bundled checkpoint was trained at these sizes, then fine-tuned at twice every count: 4,096
points, 1,024 / 256 centres, 32 / 32 neighbours. Doubling all of them together keeps each
neighbourhood on the same share of the surface; a fine-tune that doubled the SA2 neighbours less
(32 / 16) also gained on synthetic clouds but lost the real PartNet chair (mIoU 0.67 -> 0.46).

FP1 can also be queried at points the network did not see (``point_features``), so that every point
of a larger cloud gets semantics of its own.

With ``local_k`` > 0, FP1's skip features are the point's position and its local geometry
(``LocalGeometry``: the offsets of its ``local_k`` nearest input points, MLP ``local_widths``,
max-pooled). The SA1 centres lie several point spacings apart, and nearly all wrongly labelled
points lie within 0.04 of another part (a leg's top under the seat, a bar where it meets the
frame): coarse features interpolated to a point cannot place it on the right side of such a
junction; the shape of the surface right around it can. The bundled network has 16 neighbours and
widths [32, 32], grown from the network without them (``segmentation.train --init --local-k``: its
FP1 weights on the new inputs start at zero) and fine-tuned: on 150 validation clouds mIoU 0.937 ->
0.942, mAP 0.966 -> 0.971 (clouds with covered surface, ``clouds``), then fine-tuned again on the
clouds without it: 0.958 -> 0.962, mAP 0.968 -> 0.971.

SA1 takes the neighbours' coordinates as features besides their offsets; the centres' positions in
the normalised frame (y up) also join the skip features of FP3 and FP2: which of two alike bars is
the back frame's top one, or an arm's support rather than a leg, depends on where the bar is in
the shape.
(The first bundled network, 64-d point features and no position skips, confused exactly those:
10% of back-surface horizontal bar points went to the frame's horizontal bar, 12% of arm-support
points to the armrest.)

Heads on the 96-d point features (PartNet, reference §C.1): semantic logits over C + 1 classes
(0 = other), instance logits over K + 1 masks (softmax per point: K disjoint soft masks and an
"other" mask) and, from the global feature, one confidence per mask (sigmoid).
"""
from __future__ import annotations

from dataclasses import asdict, dataclass, field, replace

import torch
from torch import nn

from .pointnet2 import FeaturePropagation, GlobalAbstraction, LocalGeometry, SetAbstraction, SharedMLP

QUERY_CHUNK = 8192  # query points per feature propagation (bounds its (B, chunk, features) tensors)


@dataclass
class SegmenterConfig:
    """Sizes of the network and of its input."""

    num_classes: int = 10  # C leaf classes; the semantic head has C + 1 outputs (0 = other)
    num_masks: int = 24  # K instance masks (synthetic shapes have at most 21 leaves)
    n_points: int = 2048  # points per input cloud
    centres: tuple[int, int] = (512, 128)  # centres of SA1 (first points), SA2 (FPS)
    k: tuple[int, int] = (16, 16)  # neighbours per centre
    radii: tuple[float, float] = (0.05, 0.15)  # offset normalisation of SA1, SA2 (unit-sphere clouds)
    sa_widths: tuple[list[int], list[int]] = ([32, 32, 64], [128, 128, 256])
    global_widths: list[int] = field(default_factory=lambda: [256, 512])
    fp_widths: tuple[list[int], list[int], list[int]] = ([256], [128, 128], [128, 96])
    head_width: int = 96
    local_k: int = 0  # neighbours of each point's local geometry, an FP1 skip (0: none, xyz alone)
    local_radius: float = 0.025  # its offset normalisation
    local_widths: list[int] = field(default_factory=lambda: [32, 32])

    def to_dict(self) -> dict:
        return asdict(self)

    def resized(self, n_points: int | None = None, centres: tuple[int, int] | None = None,
                k: tuple[int, int] | None = None) -> "SegmenterConfig":
        """A copy with the given input size, centre and neighbour counts (None keeps one); no weight
        depends on them, so a checkpoint runs at any of them."""
        given = {"n_points": n_points, "centres": centres, "k": k}
        return replace(self, **{name: tuple(v) if isinstance(v, (list, tuple)) else v
                                for name, v in given.items() if v is not None})

    @classmethod
    def from_dict(cls, data: dict) -> "SegmenterConfig":
        return cls(**{k: (tuple(v) if isinstance(v, list) and k in ("centres", "k", "radii", "sa_widths", "fp_widths")
                          else v) for k, v in data.items()})


class PartSegNet(nn.Module):
    """points (B, N, 3) -> {"sem_logits" (B, N, C+1), "mask_logits" (B, N, K+1), "conf" (B, K)}."""

    def __init__(self, config: SegmenterConfig):
        super().__init__()
        c = self.config = config
        self.sa1 = SetAbstraction(c.centres[0], c.k[0], c.radii[0], 3, c.sa_widths[0], sampling="first")
        self.sa2 = SetAbstraction(c.centres[1], c.k[1], c.radii[1], self.sa1.out_channels, c.sa_widths[1])
        self.glob = GlobalAbstraction(self.sa2.out_channels, c.global_widths)
        self.fp3 = FeaturePropagation(self.glob.out_channels, self.sa2.out_channels + 3, c.fp_widths[0])  # + xyz
        self.fp2 = FeaturePropagation(self.fp3.out_channels, self.sa1.out_channels + 3, c.fp_widths[1])
        self.local = LocalGeometry(c.local_k, c.local_radius, c.local_widths) if c.local_k else None
        local_channels = self.local.out_channels if self.local else 0
        self.fp1 = FeaturePropagation(self.fp2.out_channels, 3 + local_channels, c.fp_widths[2])  # skip: xyz (+ local)
        width = self.fp1.out_channels
        self.sem_head = nn.Sequential(SharedMLP([width, c.head_width]), nn.Linear(c.head_width, c.num_classes + 1))
        self.mask_head = nn.Sequential(SharedMLP([width, c.head_width]), nn.Linear(c.head_width, c.num_masks + 1))
        self.conf_head = nn.Sequential(SharedMLP([self.glob.out_channels, c.head_width]),
                                       nn.Linear(c.head_width, c.num_masks))

    def encode(self, points: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """points (B, N, 3) in random order -> the SA1 centres (B, M, 3), their propagated features
        (B, M, F) and the global feature (B, G): all that ``point_features`` needs."""
        xyz1, f1 = self.sa1(points, points)  # (B, 512, 3), (B, 512, 64)
        xyz2, f2 = self.sa2(xyz1, f1)  # (B, 128, 3), (B, 128, 256)
        g = self.glob(xyz2, f2)  # (B, 512)
        f1, f2 = torch.cat([f1, xyz1], dim=-1), torch.cat([f2, xyz2], dim=-1)  # skips with positions (B, 512, 67), (B, 128, 259)
        h2 = self.fp3(xyz2, None, g, f2)  # (B, 128, 256)
        return xyz1, self.fp2(xyz1, xyz2, h2, f1), g  # ..., (B, 512, 128), (B, 512)

    def point_features(self, cloud: torch.Tensor, xyz1: torch.Tensor, h1: torch.Tensor, xyz: torch.Tensor) -> torch.Tensor:
        """The last feature propagation at any points xyz (B, Q, 3) of the encoded clouds (B, N, 3),
        seen by the network or not, QUERY_CHUNK at a time -> (B, Q, 96); each point's features
        depend on its position alone (and with ``local_k`` on its nearest points of ``cloud``)."""
        def skip(q: torch.Tensor) -> torch.Tensor:
            return torch.cat([q, self.local(q, cloud)], dim=-1) if self.local else q

        return torch.cat([self.fp1(q, xyz1, h1, skip(q)) for q in xyz.split(QUERY_CHUNK, dim=1)], dim=1)

    def forward(self, points: torch.Tensor) -> dict[str, torch.Tensor]:
        """points (B, N, 3) in random order -> the three heads' outputs on those points."""
        xyz1, h1, g = self.encode(points)
        h0 = self.point_features(points, xyz1, h1, points)  # (B, N, 96)
        return {
            "sem_logits": self.sem_head(h0),  # (B, N, C+1)
            "mask_logits": self.mask_head(h0),  # (B, N, K+1)
            "conf": torch.sigmoid(self.conf_head(g)),  # (B, K)
        }
