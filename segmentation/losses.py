"""The training losses of PartNet's detection-by-segmentation (reference §C.1), as a named dict.

- ``sem``: per-point cross-entropy over C + 1 classes (0 = other).
- ``ins``: -mean soft IoU of the Hungarian-matched (prediction, ground truth) mask pairs; the
  matching runs in scipy on the detached 1 - IoU costs.
- ``other``: -soft IoU of the "other" mask with the ground-truth unlabelled points.
- ``l21``: sum over masks of each mask's L2 norm, over N (few active masks).
- ``conf``: squared error of each mask's confidence to its matched IoU (0 when unmatched), the
  positive (target > 0.1) and negative terms averaged separately.

``total`` = sem + ins + other + 0.1 l21 + conf (``WEIGHTS``).
"""
from __future__ import annotations

import numpy as np
import torch
import torch.nn.functional as F
from scipy.optimize import linear_sum_assignment

WEIGHTS = {"sem": 1.0, "ins": 1.0, "other": 1.0, "l21": 0.1, "conf": 1.0}
EPS = 1e-6


def soft_iou(pred: torch.Tensor, gt: torch.Tensor) -> torch.Tensor:
    """All-pairs soft IoU. pred: (B, K, N) probabilities, gt: (B, G, N) in {0, 1} -> (B, G, K)."""
    inter = gt @ pred.transpose(1, 2)  # (B, G, K)
    union = gt.sum(-1)[:, :, None] + pred.sum(-1)[:, None, :] - inter
    return inter / (union + EPS)


def gt_masks(instance: torch.Tensor, max_instances: int) -> tuple[torch.Tensor, torch.Tensor]:
    """One-hot instance masks. instance: (B, N) ids in -1..max_instances-1 (-1 = none)
    -> masks (B, G, N) float, valid (B, G) bool (the instance has points)."""
    onehot = F.one_hot(instance.clamp_min(-1) + 1, max_instances + 1)[..., 1:]  # (B, N, G)
    masks = onehot.transpose(1, 2).float()  # (B, G, N)
    return masks, masks.sum(-1) > 0


def segmentation_losses(out: dict[str, torch.Tensor], semantic: torch.Tensor,
                        instance: torch.Tensor) -> dict[str, torch.Tensor]:
    """out: the network's outputs for B clouds of N points; semantic: (B, N) class ids (0 = other);
    instance: (B, N) ids (-1 = other). Returns the named terms and ``total``."""
    mask_logits = out["mask_logits"]  # (B, N, K+1)
    k = mask_logits.shape[-1] - 1
    prob = mask_logits.softmax(dim=-1).transpose(1, 2)  # (B, K+1, N)
    masks, other_prob = prob[:, :k], prob[:, k]  # (B, K, N), (B, N)
    gt, valid = gt_masks(instance, int(instance.max().item()) + 1 if instance.numel() else 1)
    if gt.shape[1] > k:
        raise ValueError(f"a cloud has {gt.shape[1]} instances, more than the {k} masks")
    iou = soft_iou(masks, gt)  # (B, G, K)
    cost = (1 - iou).detach().cpu().numpy()
    valid_np = valid.cpu().numpy()
    matched_iou, conf_target = [], torch.zeros_like(out["conf"])
    for b in range(len(cost)):
        rows = np.flatnonzero(valid_np[b])
        if len(rows) == 0:
            continue
        r, c = linear_sum_assignment(cost[b][rows])
        pair = iou[b, rows[r], c]  # (n_matched,)
        matched_iou.append(pair)
        conf_target[b, c] = pair.detach()
    ins = -torch.cat(matched_iou).mean() if matched_iou else mask_logits.sum() * 0
    gt_other = (instance < 0).float()  # (B, N)
    inter = (other_prob * gt_other).sum(-1)
    other = -(inter / (other_prob.sum(-1) + gt_other.sum(-1) - inter + EPS)).mean()
    l21 = (masks.pow(2).sum(-1) + EPS).sqrt().sum(-1).div(masks.shape[-1]).mean()
    err = (out["conf"] - conf_target).pow(2)
    pos = conf_target > 0.1
    conf = sum(err[m].mean() for m in (pos, ~pos) if m.any())
    terms = {
        "sem": F.cross_entropy(out["sem_logits"].flatten(0, 1), semantic.flatten()),
        "ins": ins,
        "other": other,
        "l21": l21,
        "conf": conf if torch.is_tensor(conf) else err.sum() * 0,
    }
    terms["total"] = sum(WEIGHTS[name] * value for name, value in terms.items())
    return terms
