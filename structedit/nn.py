"""Building blocks shared by the StructureNet and StructEdit models.

Every block works on flat row batches (any number of nodes at once); pooling over the children of
many parents is one ``scatter_reduce``. The shape of each block follows the paper's supplementary
(two layers plus a skip from the block input to its output) with the original's sizes.
"""
from __future__ import annotations

import numpy as np
import torch
import torch.nn.functional as F
from torch import nn

from .box import CUBE_POINTS, box_points
from .quaternion import quat_mul, quat_to_matrix

CHANNELS_PER_GROUP = 8  # the original's GroupNorm(32, 256)
IDENTITY_QUAT = (1.0, 0.0, 0.0, 0.0)
GRID_SIZE = round((len(CUBE_POINTS) // 6) ** 0.5)  # box_points: a 5 x 5 grid on each face


class GroupNorm(nn.GroupNorm):
    """``nn.GroupNorm`` for (n, C) rows, computed as a layer norm over each group (2x faster on CPU)."""

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        n, c = x.shape
        y = F.layer_norm(x.view(n, self.num_groups, c // self.num_groups), (c // self.num_groups,), eps=self.eps)
        return torch.addcmul(self.bias, y.view(n, c), self.weight)


def group_norm(channels: int) -> GroupNorm:
    """GroupNorm with 8 channels per group (one group if ``channels`` is not a multiple of 8)."""
    groups = channels // CHANNELS_PER_GROUP if channels % CHANNELS_PER_GROUP == 0 else 1
    return GroupNorm(groups, channels)


def scatter_max(src: torch.Tensor, index: torch.Tensor, size: int) -> torch.Tensor:
    """Max of the rows of ``src`` (n, C) per target ``index`` (n,) -> (size, C); empty targets are 0."""
    out = src.new_zeros(size, src.shape[1])
    return out.scatter_reduce(0, index[:, None].expand_as(src), src, "amax", include_self=False)


def nearest_grid_point(points: torch.Tensor, boxes: torch.Tensor,
                       with_index: bool = True) -> tuple[torch.Tensor, torch.Tensor | None]:
    """The nearest of the 150 face-grid points of ``box_points(boxes)`` to each point, in closed form.

    points: (B, P, 3), boxes: (B, 10) -> squared distance (B, P) and, if ``with_index``, the index
    into the 150 points (B, P). In the box frame a face's 5x5 grid is separable, so the nearest grid
    point of a face comes from rounding each in-face coordinate, and of the two faces normal to an
    axis the one on the point's side is nearer. O(P) per box instead of a (P, 150) distance table;
    the same values up to rounding.
    """
    rotation = quat_to_matrix(F.normalize(boxes[:, 6:10], dim=-1))  # (B, 3, 3), columns = box axes
    local = torch.einsum("bpj,bjk->kbp", points - boxes[:, None, :3], rotation)  # (3, B, P) box-frame coords
    size = boxes[:, 3:6].t()[:, :, None]  # (3, B, 1)
    n = GRID_SIZE
    grid = torch.round(local / size.clamp_min(1e-12) * n + (n - 1) / 2).clamp_(0, n - 1)  # (3, B, P)
    in_face = (local - (grid + 0.5 - n / 2) * (size / n)).square_()  # residual along an in-face axis
    normal = (local.abs() - 0.5 * size).square_()  # residual along the face normal, near side
    dx = normal[0] + in_face[1] + in_face[2]  # (B, P) to the nearest grid point on the faces normal to x
    dy = normal[1] + in_face[0] + in_face[2]
    dz = normal[2] + in_face[0] + in_face[1]
    d2 = torch.minimum(torch.minimum(dx, dy), dz)
    if not with_index:
        return d2, None
    axis = torch.where(dx == d2, 0, torch.where(dy == d2, 1, 2))
    # CUBE_POINTS layout: faces (axis, side -/+) in blocks of n*n, in-face (u, v) = the other axes in order
    positive = local >= 0
    side = torch.where(axis == 0, positive[0], torch.where(axis == 1, positive[1], positive[2])).long()
    grid = grid.long()
    u = torch.where(axis == 0, grid[1], grid[0])
    v = torch.where(axis == 2, grid[1], grid[2])
    return d2, (2 * axis + side) * n * n + u * n + v


def box_loss(a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
    """``chamfer.box_distance`` (same values and gradients), fast. a, b: (B, 10) -> (B,).

    Nearest neighbours come from ``nearest_grid_point`` without gradient; only those (B, 150)
    pairs are differentiated, instead of a (B, 150, 150) distance table.
    """
    pa, wa = box_points(a)  # (B, 150, 3), (B, 150)
    pb, wb = box_points(b)
    with torch.no_grad():
        nearest_b = nearest_grid_point(pa.detach(), b.detach())[1]  # (B, 150)
        nearest_a = nearest_grid_point(pb.detach(), a.detach())[1]
    da = (pa - pb.gather(1, nearest_b[..., None].expand_as(pa))).pow(2).sum(-1)  # (B, 150)
    db = (pb - pa.gather(1, nearest_a[..., None].expand_as(pb))).pow(2).sum(-1)
    return 0.5 * ((da * wa.detach()).sum(1) + (db * wb.detach()).sum(1))


@torch.no_grad()
def slot_costs(gt_boxes: torch.Tensor, slot_boxes: torch.Tensor, gt_parent: torch.Tensor) -> torch.Tensor:
    """``chamfer.box_distance`` of every ground-truth child to every slot of its parent, no gradient.

    gt_boxes: (C, 10), slot_boxes: (P, S, 10), gt_parent: (C,) in [0, P) -> (C, S), all C x S
    pairs in one batch.
    """
    c, s = len(gt_boxes), slot_boxes.shape[1]
    pairs = slot_boxes[gt_parent].reshape(c * s, 10)  # (C*S, 10): slot j of child i's parent
    pg, wg = box_points(gt_boxes)  # (C, 150, 3), (C, 150)
    ps, ws = box_points(pairs)  # (C*S, 150, 3), (C*S, 150)
    to_slot = nearest_grid_point(pg.repeat_interleave(s, 0), pairs, with_index=False)[0]  # (C*S, 150)
    to_gt = nearest_grid_point(ps, gt_boxes.repeat_interleave(s, 0), with_index=False)[0]
    return 0.5 * ((to_slot.view(c, s, -1) * wg[:, None]).sum(-1) + (to_gt * ws).sum(-1).view(c, s))


class SkipMLP(nn.Module):
    """Two-layer MLP with a linear skip from the input: ``act(norm(W2 relu(W1 x)) + Ws x)``.

    x: (n, in_dim) -> (n, out_dim). ``relu_out=False`` leaves the output linear (for logits).
    """

    def __init__(self, in_dim: int, hidden: int, out_dim: int, norm: bool = False, relu_out: bool = True):
        super().__init__()
        self.hidden = hidden
        self.fc_in = nn.Linear(in_dim, hidden + out_dim)  # first layer and skip fused: one matmul
        self.fc_out = nn.Linear(hidden, out_dim)
        self.norm = group_norm(out_dim) if norm else None
        self.relu_out = relu_out

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.finish(self.fc_in(x))

    def finish(self, first: torch.Tensor) -> torch.Tensor:
        """The rest of the block from ``fc_in(x)`` (n, hidden + out_dim), for callers that assemble
        the first layer from parts (a linear layer of a concatenation is a sum of linear layers)."""
        h, skip = first.split([self.hidden, self.fc_out.out_features], dim=-1)
        y = self.fc_out(F.relu(h))
        if self.norm is not None:
            y = self.norm(y)
        y = y + skip
        return F.relu(y) if self.relu_out else y


class SetPool(nn.Module):
    """A PointNet over the children of each parent (``f_tree`` / ``c_tree``).

    ``relu(max_c Ws x_c + GN(W relu(max_c Wc x_c)))``: the child layer and the skip are max-pooled
    over the children, so the result does not depend on their order.
    x: (n, in_dim) child inputs, index: (n,) parent of each child in [0, size) -> (size, out_dim).
    """

    def __init__(self, in_dim: int, hidden: int, out_dim: int):
        super().__init__()
        self.hidden = hidden
        self.fc_child = nn.Linear(in_dim, hidden + out_dim)  # child layer and skip fused
        self.fc_parent = nn.Linear(hidden, out_dim)
        self.norm = group_norm(out_dim)

    def forward(self, x: torch.Tensor, index: torch.Tensor, size: int) -> torch.Tensor:
        pooled = scatter_max(self.fc_child(x), index, size)  # (size, hidden + out)
        h, skip = pooled.split([self.hidden, self.fc_parent.out_features], dim=-1)
        return F.relu(self.norm(self.fc_parent(F.relu(h))) + skip)


class Sampler(nn.Module):
    """Root feature -> latent code (as the original: residual mu / logvar heads).

    x: (B, D) -> z, mu (B, D), logvar (B, D) or None for an autoencoder (then z = mu).
    """

    def __init__(self, dim: int, variational: bool):
        super().__init__()
        self.fc = nn.Linear(dim, dim)
        self.mu = nn.Linear(dim, dim)
        self.logvar = nn.Linear(dim, dim) if variational else None

    def forward(self, x: torch.Tensor, sample: bool) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor | None]:
        h = F.relu(self.fc(x))
        mu = x + self.mu(h)
        if self.logvar is None:
            return mu, mu, None
        logvar = x + self.logvar(h)
        z = mu + torch.randn_like(mu) * torch.exp(0.5 * logvar) if sample else mu
        return z, mu, logvar


def kl_divergence(mu: torch.Tensor, logvar: torch.Tensor) -> torch.Tensor:
    """KL(N(mu, e^logvar) || N(0, I)) per row: ``0.5 sum(mu^2 + e^logvar - 1 - logvar)``. (B, D) -> (B,).

    The original omits the 0.5 (so its KL weight 0.05 acts like 0.1 here).
    """
    return 0.5 * (mu.pow(2) + logvar.exp() - 1 - logvar).sum(-1)


def rotation_head(raw: torch.Tensor) -> torch.Tensor:
    """Unit quaternions from the last 4 of 10 raw outputs, offset so zero means identity. (n, 10) -> (n, 4)."""
    return F.normalize(raw[..., 6:] + raw.new_tensor(IDENTITY_QUAT), dim=-1)


class BoxDecoder(nn.Module):
    """Feature (n, F) -> absolute box (n, 10): centre tanh, size 2 sigmoid, quaternion normalised."""

    def __init__(self, feature: int, hidden: int):
        super().__init__()
        self.mlp = SkipMLP(feature, hidden, 10, relu_out=False)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        raw = self.mlp(x)
        return torch.cat([torch.tanh(raw[..., :3]), 2 * torch.sigmoid(raw[..., 3:6]), rotation_head(raw)], dim=-1)


class BoxDeltaDecoder(nn.Module):
    """Feature (n, F) -> box delta (n, 10): dc, ds linear, dq normalised around the identity."""

    def __init__(self, feature: int, hidden: int):
        super().__init__()
        self.mlp = SkipMLP(feature, hidden, 10, relu_out=False)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        raw = self.mlp(x)
        return torch.cat([raw[..., :6], rotation_head(raw)], dim=-1)


def apply_box_delta_torch(boxes: torch.Tensor, deltas: torch.Tensor) -> torch.Tensor:
    """Differentiable ``apply_box_delta``: (n, 10), (n, 10) -> (n, 10).

    Sizes are ``|s + ds|`` instead of clamped at 0: a box with a negative size is the same box
    mirrored, so the loss keeps a gradient and the area weights of ``box_distance`` stay positive.
    """
    quat = quat_mul(F.normalize(deltas[:, 6:], dim=-1), boxes[:, 6:])
    return torch.cat([boxes[:, :3] + deltas[:, :3], (boxes[:, 3:6] + deltas[:, 3:6]).abs(), quat], dim=-1)


class ChildSlotDecoder(nn.Module):
    """Parent feature -> a fixed number of child slots (``d_add``, StructureNet's child decoder).

    x: (P, F) -> exists logits (P, S), semantic logits (P, S, num_sem), child features (P, S, F).
    One layer expands the parent into S slot features, shared per-slot layers read them out.
    """

    def __init__(self, feature: int, hidden: int, num_sem: int, slots: int):
        super().__init__()
        self.slots, self.hidden = slots, hidden
        self.expand = nn.Linear(feature, slots * hidden)
        self.heads = nn.Linear(hidden, 1 + num_sem)  # exists logit and semantic logits together
        self.feature = nn.Linear(hidden, feature)
        self.norm = group_norm(feature)

    def forward(self, x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        p = x.shape[0]
        h = F.relu(self.expand(x)).view(p * self.slots, self.hidden)  # (P*S, H)
        heads = self.heads(h).view(p, self.slots, -1)
        feat = F.relu(self.norm(self.feature(h))).view(p, self.slots, -1)  # (P, S, F)
        return heads[..., 0], heads[..., 1:], feat


def match_slots(gt_boxes: torch.Tensor, slot_boxes: torch.Tensor, gt_parent: torch.Tensor,
                counts: list[int]) -> torch.Tensor:
    """Hungarian matching of ground-truth children to predicted slots, per parent (no gradient).

    gt_boxes: (C, 10) children grouped by parent; slot_boxes: (P, S, 10); gt_parent: (C,) parent
    row in [0, P) of each child; counts: children per parent in that order (sum C).
    All costs (``slot_costs``, the values of ``box_distance``) come from one batched call; scipy
    then runs per parent.
    Returns (C,) long slot of each child.
    """
    from scipy.optimize import linear_sum_assignment

    c = len(gt_boxes)
    if c == 0:
        return torch.zeros(0, dtype=torch.long, device=gt_boxes.device)
    cost = slot_costs(gt_boxes, slot_boxes.detach(), gt_parent).cpu().numpy()
    slot = cost.argmin(1)  # right for parents with one child
    start = 0
    for n in counts:
        if n > 1:
            rows, cols = linear_sum_assignment(cost[start:start + n])
            slot[start + rows] = cols
        start += n
    return torch.from_numpy(np.asarray(slot, dtype=np.int64)).to(gt_boxes.device)
