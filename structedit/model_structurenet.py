"""StructureNet box VAE / AE without edges: the baseline, and the tree encoder/decoder StructEdit reuses.

Encoder (bottom-up, one depth level at a time): every node gets a box feature ``f_box(box)``; a
leaf's subtree feature is its box feature, an internal node's is ``f_tree`` (a max-pooled PointNet,
``nn.SetPool``) over its children's ``[subtree feature || semantic one-hot]``. The root feature
goes through the sampler to the latent code (latent size = feature size, as the original).

Decoder (top-down, one level at a time): the code becomes the root feature; every node's feature
gives its absolute box, a leaf logit and, for internal nodes, 10 child slots (exists logit,
semantic logits, child feature). Training is teacher-forced: at each internal node the ground-truth
children are matched to the slots by the Hungarian method on box distance (``nn.match_slots``).
Losses per tree, summed over its nodes and averaged over the batch: box (area-weighted squared
box Chamfer; unmatched slots add 0.01 sum(size^2)), leaf BCE, exists BCE, semantic CE (over all
classes), KL for the VAE. At inference a slot exists if its logit is > 0, its label is the argmax
over the labels the taxonomy allows under the parent, and a node whose label has no allowed
children is a leaf.

Choices where the original differs or the paper is silent: no edges and no GNN rounds (the
original's no-edge variant); every block is a two-layer MLP with a skip from its input (the
supplementary's design; the original's root decoder is two plain layers); GroupNorm with 8
channels per group (32 groups at 256, the original's; small test models keep 8 per group); the KL has the standard 0.5 factor; box
distances come from ``nn.box_loss`` / ``nn.slot_costs``, which compute ``chamfer.box_distance``
exactly but in closed form.

``loss_reference`` runs the same modules tree by tree, node by node (recursively, as the original
code does); it exists for the equality tests and the throughput benchmark.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch
import torch.nn.functional as F
from torch import nn

from .batch import TreeBatch, parts_from_flat
from .nn import BoxDecoder, ChildSlotDecoder, Sampler, SetPool, SkipMLP, box_loss, kl_divergence, match_slots
from .pretrained import ConfigDict, PretrainedMixin
from .shape import MAX_CHILDREN, MAX_DEPTH, Part, Shape
from .taxonomy import Taxonomy, check_vocabulary, load_taxonomy


@dataclass
class StructureNetConfig(ConfigDict):
    """Settings of the StructureNet box model (defaults: the original's)."""

    taxonomy: str = "synthetic"  # bundled taxonomy name or taxonomy file
    feature_size: int = 256  # node features and the latent code
    hidden_size: int = 256  # hidden width of every two-layer MLP
    variational: bool = True  # VAE; False gives the AE (no KL term, z = mu)
    box_weight: float = 20.0  # box Chamfer of every decoded node (incl. the unmatched-slot term)
    leaf_weight: float = 1.0  # leaf / internal BCE
    exists_weight: float = 1.0  # slot existence BCE
    semantic_weight: float = 0.1  # semantic CE of matched slots
    kl_weight: float = 0.05  # KL (with the standard 0.5 factor the original omits)
    unmatched_size_weight: float = 0.01  # unmatched slots: this times sum(size^2), in the box term
    learning_rate: float = 1e-3  # Adam (used by the trainer)
    weight_decay: float = 1e-5  # Adam weight decay (used by the trainer, unlike the original)


def one_hot(sem: torch.Tensor, num_sem: int) -> torch.Tensor:
    """(n,) long -> (n, num_sem) float."""
    return F.one_hot(sem, num_sem).float()


def allowed_children(taxonomy: Taxonomy) -> torch.Tensor:
    """(num_sem, num_sem) bool: [p, c] if label c may be a child of label p."""
    allowed = torch.zeros(taxonomy.num_sem, taxonomy.num_sem, dtype=torch.bool)
    for p, path in enumerate(taxonomy.paths):
        allowed[p, list(taxonomy.child_ids(path))] = True
    return allowed


class TreeEncoder(nn.Module):
    """Source-shape encoder: ``f_box`` for every node, ``f_tree`` pooled bottom-up."""

    def __init__(self, num_sem: int, feature: int, hidden: int):
        super().__init__()
        self.num_sem = num_sem
        self.box = SkipMLP(10, hidden, feature)
        self.tree = SetPool(feature + num_sem, hidden, feature)

    def forward(self, trees: TreeBatch) -> tuple[torch.Tensor, torch.Tensor]:
        """-> box features (N, F), subtree features (N, F)."""
        box_feat = self.box(trees.boxes)
        feat = box_feat
        onehot = one_hot(trees.sem, self.num_sem)
        for idx in reversed(trees.levels[1:]):  # children at depth d pooled into depth d-1
            parents, local = torch.unique_consecutive(trees.parent[idx], return_inverse=True)
            pooled = self.tree(torch.cat([feat[idx], onehot[idx]], 1), local, len(parents))  # (P, F)
            feat = feat.index_copy(0, parents, pooled)
        return box_feat, feat

    def encode_reference(self, part: Part, path: str, taxonomy: Taxonomy,
                         out: list | None = None) -> tuple[torch.Tensor, torch.Tensor]:
        """One subtree, node by node: -> box feature (1, F), subtree feature (1, F).

        ``out`` collects (box feature, subtree feature) of every node in pre-order.
        """
        box_feat = self.box(torch.tensor(part.box, dtype=torch.float32)[None])
        slot = None
        if out is not None:
            slot = len(out)
            out.append(None)
        feat = box_feat
        if part.children:
            inputs = []
            for c in part.children:
                cpath = f"{path}/{c.label}"
                _, cfeat = self.encode_reference(c, cpath, taxonomy, out)
                inputs.append(torch.cat([cfeat, one_hot(torch.tensor([taxonomy.id(cpath)]), self.num_sem)], 1))
            inputs = torch.cat(inputs)
            feat = self.tree(inputs, torch.zeros(len(inputs), dtype=torch.long), 1)
        if out is not None:
            out[slot] = (box_feat, feat)
        return box_feat, feat


class TreeDecoder(nn.Module):
    """StructureNet's node decoder: box, leaf logit and 10 child slots per node feature."""

    def __init__(self, num_sem: int, feature: int, hidden: int):
        super().__init__()
        self.feature = feature
        self.box = BoxDecoder(feature, hidden)
        self.leaf = SkipMLP(feature, hidden, 1, relu_out=False)
        self.children_slots = ChildSlotDecoder(feature, hidden, num_sem, MAX_CHILDREN)

    def tree_loss(self, root_feat: torch.Tensor, trees: TreeBatch, unmatched_size_weight: float,
                  root_box: torch.Tensor | None = None) -> dict[str, torch.Tensor]:
        """Teacher-forced losses of whole trees, summed over nodes and trees.

        root_feat: (T, F) feature of each tree's root; root_box: (T, 10) their decoded boxes if
        already known. -> {"box", "leaf", "exists", "semantic"} scalars.
        """
        zero = root_feat.new_zeros(())
        terms = {"box": zero, "leaf": zero, "exists": zero, "semantic": zero}
        feat = root_feat
        pred_box = self.box(feat) if root_box is None else root_box
        for d, idx in enumerate(trees.levels):
            terms["box"] = terms["box"] + box_loss(pred_box, trees.boxes[idx]).sum()
            leaf_logit = self.leaf(feat)[:, 0]
            terms["leaf"] = terms["leaf"] + F.binary_cross_entropy_with_logits(
                leaf_logit, trees.is_leaf[idx].float(), reduction="sum")
            if d + 1 == len(trees.levels):
                break
            counts = trees.num_children[idx]
            internal = counts > 0
            counts = counts[internal]
            exists, sem_logits, slot_feat = self.children_slots(feat[internal])  # (P, S), (P, S, C), (P, S, F)
            p, s = exists.shape
            slot_box = self.box(slot_feat.reshape(p * s, self.feature)).view(p, s, 10)
            child = trees.levels[d + 1]
            gt_parent = torch.repeat_interleave(torch.arange(p, device=feat.device), counts)  # (C,) row of each child's parent
            slot = match_slots(trees.boxes[child], slot_box, gt_parent, counts.tolist())
            matched = torch.zeros(p, s, device=feat.device)
            matched[gt_parent, slot] = 1.0
            terms["exists"] = terms["exists"] + F.binary_cross_entropy_with_logits(exists, matched, reduction="sum")
            terms["semantic"] = terms["semantic"] + F.cross_entropy(
                sem_logits[gt_parent, slot], trees.sem[child], reduction="sum")
            unmatched = (slot_box[..., 3:6].pow(2).sum(-1) * (1 - matched)).sum()
            terms["box"] = terms["box"] + unmatched_size_weight * unmatched
            feat, pred_box = slot_feat[gt_parent, slot], slot_box[gt_parent, slot]
        return terms

    def tree_loss_reference(self, feat: torch.Tensor, part: Part, path: str, taxonomy: Taxonomy,
                            unmatched_size_weight: float) -> dict[str, torch.Tensor]:
        """``tree_loss`` of one subtree from its root feature (1, F), recursively node by node."""
        box = self.box(feat)
        terms = {
            "box": box_loss(box, torch.tensor(part.box, dtype=torch.float32)[None]).sum(),
            "leaf": F.binary_cross_entropy_with_logits(self.leaf(feat)[:, 0], torch.tensor([float(part.is_leaf)]),
                                                       reduction="sum"),
            "exists": feat.new_zeros(()), "semantic": feat.new_zeros(()),
        }
        if part.is_leaf:
            return terms
        exists, sem_logits, slot_feat = self.children_slots(feat)
        slot_box = self.box(slot_feat[0])  # (S, 10)
        gt = torch.tensor(np.stack([c.box for c in part.children]), dtype=torch.float32)
        n = len(part.children)
        slot = match_slots(gt, slot_box[None], torch.zeros(n, dtype=torch.long), [n])
        matched = torch.zeros(len(slot_box))
        matched[slot] = 1.0
        paths = [f"{path}/{c.label}" for c in part.children]
        terms["exists"] = F.binary_cross_entropy_with_logits(exists[0], matched, reduction="sum")
        terms["semantic"] = F.cross_entropy(sem_logits[0, slot], torch.tensor([taxonomy.id(p) for p in paths]),
                                            reduction="sum")
        terms["box"] = terms["box"] + unmatched_size_weight * (slot_box[:, 3:6].pow(2).sum(-1) * (1 - matched)).sum()
        for c, cpath, k in zip(part.children, paths, slot.tolist()):
            sub = self.tree_loss_reference(slot_feat[:, k], c, cpath, taxonomy, unmatched_size_weight)
            terms = {key: terms[key] + sub[key] for key in terms}
        return terms

    @torch.no_grad()
    def decode(self, root_feat: torch.Tensor, root_sem: torch.Tensor, allowed: torch.Tensor,
               taxonomy: Taxonomy, max_depth: int = MAX_DEPTH) -> list[Part]:
        """Decode whole subtrees, one level at a time. root_feat: (T, F), root_sem: (T,) -> T parts.

        A node is internal if its leaf logit is <= 0, its label allows children and it is above
        ``max_depth``; its children are the slots with exists logit > 0.
        """
        if len(root_feat) == 0:
            return []
        feats, sems = root_feat, root_sem
        parent = torch.arange(len(root_feat), device=root_feat.device)
        out_boxes, out_sem, out_parent = [], [], []
        offset = 0
        for depth in range(max_depth + 1):
            n = len(feats)
            if n == 0:
                break
            out_boxes.append(self.box(feats))
            out_sem.append(sems)
            out_parent.append(parent)
            internal = (self.leaf(feats)[:, 0] <= 0) & allowed[sems].any(1) & (depth < max_depth)
            ids = torch.arange(offset, offset + n, device=feats.device)[internal]
            offset += n
            if len(ids) == 0:
                break
            exists, sem_logits, slot_feat = self.children_slots(feats[internal])
            sem_logits = sem_logits.masked_fill(~allowed[sems[internal]][:, None, :], float("-inf"))
            p, s = (exists > 0).nonzero(as_tuple=True)
            feats, sems, parent = slot_feat[p, s], sem_logits[p, s].argmax(-1), ids[p]
        return parts_from_flat(torch.cat(out_boxes), torch.cat(out_sem), torch.cat(out_parent), taxonomy)


class StructureNet(PretrainedMixin, nn.Module):
    """StructureNet box VAE/AE without edges (see the module docstring)."""

    config_class = StructureNetConfig
    default_weights = "structurenet_vae"

    def __init__(self, config: StructureNetConfig | None = None):
        super().__init__()
        self.config = config = config or StructureNetConfig()
        self.taxonomy = load_taxonomy(config.taxonomy)
        num_sem, f, h = self.taxonomy.num_sem, config.feature_size, config.hidden_size
        self.encoder = TreeEncoder(num_sem, f, h)
        self.sampler = Sampler(f, config.variational)
        self.root_decoder = SkipMLP(f, h, f)
        self.decoder = TreeDecoder(num_sem, f, h)
        self.register_buffer("allowed", allowed_children(self.taxonomy), persistent=False)

    @property
    def device(self) -> torch.device:
        return self.allowed.device

    @staticmethod
    def collate(shapes: list[Shape]) -> TreeBatch:
        """Pack a list of shapes (CPU; safe in DataLoader workers)."""
        return TreeBatch.from_shapes(shapes)

    def weighted_total(self, terms: dict[str, torch.Tensor]) -> torch.Tensor:
        """The weighted sum of the loss terms (the one place the weights apply)."""
        c = self.config
        weights = {"box": c.box_weight, "leaf": c.leaf_weight, "exists": c.exists_weight,
                   "semantic": c.semantic_weight, "kl": c.kl_weight}
        return sum(weights[k] * v for k, v in terms.items())

    def _finish(self, terms: dict[str, torch.Tensor], batch_size: int) -> dict[str, torch.Tensor]:
        terms = {k: v / batch_size for k, v in terms.items()}
        terms["total"] = self.weighted_total(terms)
        return terms

    def loss(self, batch: TreeBatch) -> dict[str, torch.Tensor]:
        """Loss terms averaged over the trees, and their weighted ``"total"``."""
        _, tree_feat = self.encoder(batch)
        z, mu, logvar = self.sampler(tree_feat[batch.roots], sample=self.training)
        terms = self.decoder.tree_loss(self.root_decoder(z), batch, self.config.unmatched_size_weight)
        if logvar is not None:
            terms["kl"] = kl_divergence(mu, logvar).sum()
        return self._finish(terms, batch.num_trees)

    def loss_reference(self, shapes: list[Shape]) -> dict[str, torch.Tensor]:
        """``loss`` computed tree by tree, node by node (for tests and benchmarks)."""
        totals: dict[str, torch.Tensor] = {}
        for shape in shapes:
            _, root_feat = self.encoder.encode_reference(shape.root, shape.root.label, shape.taxonomy)
            z, mu, logvar = self.sampler(root_feat, sample=self.training)
            terms = self.decoder.tree_loss_reference(self.root_decoder(z), shape.root, shape.root.label,
                                                     shape.taxonomy, self.config.unmatched_size_weight)
            if logvar is not None:
                terms["kl"] = kl_divergence(mu, logvar).sum()
            totals = {k: totals.get(k, 0) + v for k, v in terms.items()}
        return self._finish(totals, len(shapes))

    @torch.no_grad()
    def encode(self, shapes: list[Shape]) -> torch.Tensor:
        """Latent codes (the means): (B, D)."""
        check_vocabulary(shapes, self.taxonomy)
        batch = self.collate(shapes).to(self.device)
        _, tree_feat = self.encoder(batch)
        return self.sampler(tree_feat[batch.roots], sample=False)[1]

    @torch.no_grad()
    def decode(self, z: torch.Tensor) -> list[Shape]:
        """Shapes from latent codes z: (B, D), their node ids in pre-order (0 the root)."""
        z = torch.as_tensor(z, dtype=torch.float32, device=self.device)
        root_sem = torch.full((len(z),), self.taxonomy.id(self.taxonomy.root), dtype=torch.long, device=z.device)
        roots = self.decoder.decode(self.root_decoder(z), root_sem, self.allowed, self.taxonomy)
        shapes = [Shape(r, self.taxonomy) for r in roots]
        for shape in shapes:
            for k, part in enumerate(shape.parts()):
                part.id = k
        return shapes

    @torch.no_grad()
    def reconstruct(self, shapes: list[Shape]) -> list[Shape]:
        """decode(encode(shapes))."""
        return self.decode(self.encode(shapes))
