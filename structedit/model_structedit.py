"""StructEdit: a conditional VAE (or AE) of shape deltas given the source shape (paper §3).

Source encoder: StructureNet's ``TreeEncoder`` gives every source node a box feature v_box and a
subtree feature v_tree (bottom-up, one depth level at a time).

Delta encoder (bottom-up over the source tree extended by the added subtrees): each child entry is
``[y || v_box || y_dbox || semantic one-hot || type one-hot]``, type KEEP, DELETE or ADD:

- kept node: y = its pooled delta-subtree feature (zeros without children), y_dbox = c_dbox(box delta);
- deleted node: y = its source v_tree, y_dbox = 0;
- added subtree: y = its v_tree from the source encoder, v_box slot = 0, y_dbox slot = f_box of its
  root box (the original's layout).

``c_tree`` (``nn.SetPool``, c_part and the max-pool in one block) pools the entries of a node's
children. The root's own entry, with its box delta, is pooled once more into the code fed to the
sampler (the original never encodes the root's delta).

Decoder (top-down, one level at a time): ``x_root = MLP([z || v_tree(root)])``; for every source
child ``x_k = d_tree([x_parent || z || v_box_k || v_tree_k || semantic_k])``; a type classifier
(keep / delete) per child; a box-delta decoder for every kept node, the root included (the original
decodes but never supervises the root's delta); and, for every kept node whose label admits
children in the taxonomy, an add decoder with 10 slots (exists logit, semantic logits restricted
at inference to the labels allowed under the node, feature). Added parts are decoded
StructureNet-style by a second, separate ``TreeDecoder`` (absolute box, leaf logit and its own 10
child slots), i.e. two add decoders: under kept parts and under added parts.

Differences from the original, on purpose:
- Two component types, not four: the original's LEAF ("keep the part, drop its children") is a
  kept node whose children are all deleted in our ``ShapeDelta``, and ADD is not a source node's
  type. So the add decoder runs on every kept node that may have children (the original ran it on
  SAME nodes only, which left source leaves unable to grow parts).
- The skips of every block take the block input; the KL has the standard 0.5 factor.
- In the loss a predicted size ``s + ds`` below 0 counts as ``|s + ds|`` (the same box mirrored),
  ``apply_delta`` clamps it at 0.

Loss (§3.4), per pair summed over nodes and averaged over the batch: ``type`` CE of every source
child whose parent is kept; ``diff_box`` = box_distance(apply(src, predicted delta), apply(src,
true delta)) of every kept node incl. the root; the added parts matched to the slots by the
Hungarian method on box distance, with ``exists`` BCE, ``semantic`` CE and StructureNet's subtree
losses (``box`` incl. 0.01 sum(size^2) of unmatched slots, ``leaf``, nested ``exists`` and
``semantic``); ``kl`` for the VAE. ``loss_reference`` computes the same loss pair by pair, node by
node, recursively (as the original runs), for the tests and the throughput benchmark.
"""
from __future__ import annotations

import numbers
from dataclasses import dataclass

import numpy as np
import torch
import torch.nn.functional as F
from torch import nn

from .batch import DeltaBatch, TreeBatch
from .delta import DELETE, IDENTITY_BOX_DELTA, KEEP, ShapeDelta, apply_delta, compute_delta
from .errors import InputError
from .model_structurenet import TreeDecoder, TreeEncoder, allowed_children, one_hot
from .nn import (BoxDeltaDecoder, ChildSlotDecoder, Sampler, SetPool, SkipMLP, apply_box_delta_torch, box_loss,
                 kl_divergence, match_slots)
from .pretrained import ConfigDict, PretrainedMixin
from .quaternion import quat_canonical
from .shape import MAX_CHILDREN, Part, Shape
from .taxonomy import check_vocabulary, load_taxonomy

ADD = 2  # the encoder's third component type (KEEP = 0, DELETE = 1 come from structedit.delta)
NUM_TYPES = 3


@dataclass
class StructEditConfig(ConfigDict):
    """Settings of the StructEdit cVAE (defaults: the original's)."""

    taxonomy: str = "synthetic"  # bundled taxonomy name or taxonomy file
    feature_size: int = 256  # node features and the latent code z
    hidden_size: int = 256  # hidden width of every two-layer MLP
    variational: bool = True  # cVAE; False gives the AE (no KL term, z = mu)
    type_weight: float = 1.0  # keep / delete CE of source nodes
    diff_box_weight: float = 10.0  # box distance of the edited source boxes (lambda of the paper)
    box_weight: float = 20.0  # box distance of added parts, incl. the unmatched-slot term (mu)
    leaf_weight: float = 1.0  # leaf BCE of added parts
    exists_weight: float = 1.0  # slot existence BCE
    semantic_weight: float = 0.1  # semantic CE of matched added parts
    kl_weight: float = 0.05  # KL (with the standard 0.5 factor the original omits; beta)
    unmatched_size_weight: float = 0.01  # unmatched slots: this times sum(size^2), in the box term
    learning_rate: float = 1e-3  # Adam (used by the trainer)
    weight_decay: float = 1e-5  # Adam weight decay (used by the trainer, unlike the original)


@dataclass
class PairBatch:
    """A collated training batch: packed sources and their packed deltas."""

    source: TreeBatch
    delta: DeltaBatch

    def to(self, device: torch.device | str) -> "PairBatch":
        return PairBatch(self.source.to(device), self.delta.to(device))


def without_size_bias(box_deltas: torch.Tensor, bias: torch.Tensor) -> torch.Tensor:
    """Box deltas (N, 10) less a node's size ``bias`` (N, 10): the size change the model decodes for
    "no edit" (its error on that box: a table editor decodes thin stretchers 3x thicker). Centres and
    rotations stay as decoded: their bias does not carry over to other codes."""
    out = box_deltas.clone()
    out[:, 3:6] -= bias[:, 3:6]
    return out


class StructEdit(PretrainedMixin, nn.Module):
    """The StructEdit shape-delta cVAE (see the module docstring)."""

    config_class = StructEditConfig
    default_weights = "structedit_vae"

    def __init__(self, config: StructEditConfig | None = None):
        super().__init__()
        self.config = config = config or StructEditConfig()
        self.taxonomy = load_taxonomy(config.taxonomy)
        self.num_sem = s = self.taxonomy.num_sem
        f, h = config.feature_size, config.hidden_size
        self.encoder = TreeEncoder(s, f, h)  # f_box, f_tree
        self.delta_box_encoder = SkipMLP(10, h, f)  # c_dbox
        self.delta_tree = SetPool(3 * f + s + NUM_TYPES, h, f)  # c_part + c_tree
        self.sampler = Sampler(f, config.variational)
        self.root_decoder = SkipMLP(2 * f, h, f)  # [z || v_tree(root)] -> x_root
        self.node_decoder = SkipMLP(4 * f + s, h, f)  # d_tree
        self.type_classifier = SkipMLP(f, h, 2, relu_out=False)  # d_type: keep / delete
        self.box_delta_decoder = BoxDeltaDecoder(f, h)  # d_dbox
        self.add_decoder = ChildSlotDecoder(f, h, s, MAX_CHILDREN)  # d_add under kept parts
        self.added_decoder = TreeDecoder(s, f, h)  # d_box, leaf, d_add under added parts
        self.register_buffer("allowed", allowed_children(self.taxonomy), persistent=False)
        self.debias = False  # True: decoded sizes less those of the code of "no edit" (``without_size_bias``)

    # ----------------------------------------------------------------------------------- training

    @property
    def device(self) -> torch.device:
        return self.allowed.device

    @staticmethod
    def collate(pairs: list[tuple[Shape, ShapeDelta]]) -> PairBatch:
        """Pack (source, delta) pairs (CPU; safe in DataLoader workers)."""
        sources = [s for s, _ in pairs]
        return PairBatch(TreeBatch.from_shapes(sources), DeltaBatch.from_deltas(sources, [d for _, d in pairs]))

    def weighted_total(self, terms: dict[str, torch.Tensor]) -> torch.Tensor:
        """The weighted sum of the loss terms (the one place the weights apply)."""
        c = self.config
        weights = {"type": c.type_weight, "diff_box": c.diff_box_weight, "box": c.box_weight,
                   "leaf": c.leaf_weight, "exists": c.exists_weight, "semantic": c.semantic_weight,
                   "kl": c.kl_weight}
        return sum(weights[k] * v for k, v in terms.items())

    def _finish(self, terms: dict[str, torch.Tensor], batch_size: int) -> dict[str, torch.Tensor]:
        terms = {k: v / batch_size for k, v in terms.items()}
        terms["total"] = self.weighted_total(terms)
        return terms

    def loss(self, batch: PairBatch) -> dict[str, torch.Tensor]:
        """Loss terms averaged over the pairs, and their weighted ``"total"``."""
        src, delta = batch.source, batch.delta
        box_feat, tree_feat = self.encoder(src)
        z, mu, logvar = self.sampler(self._delta_code(src, delta, box_feat, tree_feat), sample=self.training)
        terms = self._decoder_loss(src, delta, box_feat, tree_feat, z)
        if logvar is not None:
            terms["kl"] = kl_divergence(mu, logvar).sum()
        return self._finish(terms, src.num_trees)

    def _delta_code(self, src: TreeBatch, delta: DeltaBatch, box_feat: torch.Tensor,
                    tree_feat: torch.Tensor) -> torch.Tensor:
        """Delta encoder, bottom-up one depth level at a time -> (B, F) code before the sampler."""
        keep = delta.types == KEEP
        added = delta.added
        add_box, add_tree = self.encoder(added)
        add_roots = added.roots
        src_static = torch.cat([box_feat, self.delta_box_encoder(delta.box_deltas) * keep[:, None],
                                one_hot(src.sem, self.num_sem), one_hot(delta.types, NUM_TYPES)], 1)
        add_static = torch.cat([torch.zeros_like(add_box[add_roots]), add_box[add_roots],
                                one_hot(added.sem[add_roots], self.num_sem),
                                one_hot(torch.full_like(add_roots, ADD), NUM_TYPES)], 1)
        add_y = add_tree[add_roots]
        add_depth = src.depth[delta.added_parent] + 1
        y = tree_feat * (~keep)[:, None]  # deleted: source subtree; kept: pooled below (0 if no children)
        max_depth = max(len(src.levels) - 1, int(add_depth.max()) if len(add_depth) else 0)
        for d in range(max_depth, 0, -1):  # entries at depth d pooled into their parents
            sidx = src.levels[d] if d < len(src.levels) else src.levels[0][:0]
            sidx = sidx[keep[src.parent[sidx]]]
            aidx = (add_depth == d).nonzero()[:, 0]
            if len(sidx) + len(aidx) == 0:
                continue
            entries = torch.cat([torch.cat([y[sidx], src_static[sidx]], 1),
                                 torch.cat([add_y[aidx], add_static[aidx]], 1)])  # (n, 3F + S + 3)
            parents, local = torch.unique(torch.cat([src.parent[sidx], delta.added_parent[aidx]]),
                                          return_inverse=True)
            y = y.index_copy(0, parents, self.delta_tree(entries, local, len(parents)))
        roots = src.roots
        root_entry = torch.cat([y[roots], src_static[roots]], 1)  # (B, 3F + S + 3)
        return self.delta_tree(root_entry, torch.arange(len(roots), device=roots.device), len(roots))

    def _node_features(self, src: TreeBatch, z: torch.Tensor, box_feat: torch.Tensor, tree_feat: torch.Tensor,
                       visible: torch.Tensor | None) -> tuple[torch.Tensor, list[torch.Tensor]]:
        """Decoder features x (N, F), top-down one level at a time.

        visible: (N,) bool nodes to decode below (teacher forcing: the alive nodes), or None for all.
        Returns x and, per level >= 1, the indices decoded there.
        """
        roots = src.roots
        x = box_feat.new_zeros(box_feat.shape)
        x = x.index_copy(0, roots, self.root_decoder(torch.cat([z, tree_feat[roots]], 1)))
        # d_tree's first layer on [x_parent || z || v_box || v_tree || sem] as a sum of three parts,
        # each computed once per parent, per tree and per node instead of once per child
        f = self.config.feature_size
        w_parent, w_z, w_source = self.node_decoder.fc_in.weight.split([f, f, 2 * f + self.num_sem], dim=1)
        z_part = z @ w_z.t() + self.node_decoder.fc_in.bias  # (B, H + F)
        source_part = torch.cat([box_feat, tree_feat, one_hot(src.sem, self.num_sem)], 1) @ w_source.t()  # (N, H + F)
        decoded = []
        for idx in src.levels[1:]:
            if visible is not None:
                idx = idx[visible[src.parent[idx]]]
            parents, local = torch.unique_consecutive(src.parent[idx], return_inverse=True)
            first = (x[parents] @ w_parent.t())[local] + z_part[src.batch[idx]] + source_part[idx]
            x = x.index_copy(0, idx, self.node_decoder.finish(first))
            decoded.append(idx)
        return x, decoded

    def _decoder_loss(self, src: TreeBatch, delta: DeltaBatch, box_feat: torch.Tensor, tree_feat: torch.Tensor,
                      z: torch.Tensor) -> dict[str, torch.Tensor]:
        """Teacher-forced decoder losses, summed over the batch."""
        x, decoded = self._node_features(src, z, box_feat, tree_feat, delta.alive)
        child = torch.cat(decoded) if decoded else src.roots[:0]
        type_loss = F.cross_entropy(self.type_classifier(x[child]), delta.types[child], reduction="sum")
        kept = delta.alive.nonzero()[:, 0]  # (K,)
        pred = self.box_delta_decoder(x[kept])
        diff_box = box_loss(apply_box_delta_torch(src.boxes[kept], pred),
                            apply_box_delta_torch(src.boxes[kept], delta.box_deltas[kept])).sum()
        # additions under kept parts whose label admits children: slots matched to the added roots
        hosts = (delta.alive & self.allowed[src.sem].any(1)).nonzero()[:, 0]  # (K,)
        exists, sem_logits, slot_feat = self.add_decoder(x[hosts])  # (K, S), (K, S, C), (K, S, F)
        k, s = exists.shape
        slot_box = self.added_decoder.box(slot_feat.reshape(k * s, -1)).view(k, s, 10)
        row = torch.full((src.num_nodes,), -1, dtype=torch.long, device=x.device)
        row[hosts] = torch.arange(k, device=x.device)
        gt_parent = row[delta.added_parent]  # (A,) ascending: additions are sorted by attachment
        counts = torch.unique_consecutive(gt_parent, return_counts=True)[1].tolist()
        added = delta.added
        slot = match_slots(added.boxes[added.roots], slot_box, gt_parent, counts)
        matched = torch.zeros(k, s, device=x.device)
        matched[gt_parent, slot] = 1.0
        sub = self.added_decoder.tree_loss(slot_feat[gt_parent, slot], added, self.config.unmatched_size_weight,
                                           root_box=slot_box[gt_parent, slot])
        unmatched = (slot_box[..., 3:6].pow(2).sum(-1) * (1 - matched)).sum()
        return {
            "type": type_loss,
            "diff_box": diff_box,
            "box": sub["box"] + self.config.unmatched_size_weight * unmatched,
            "leaf": sub["leaf"],
            "exists": sub["exists"] + F.binary_cross_entropy_with_logits(exists, matched, reduction="sum"),
            "semantic": sub["semantic"] + F.cross_entropy(sem_logits[gt_parent, slot], added.sem[added.roots],
                                                          reduction="sum"),
        }

    # -------------------------------------------------------------- per-pair, node-by-node reference

    def loss_reference(self, pairs: list[tuple[Shape, ShapeDelta]]) -> dict[str, torch.Tensor]:
        """``loss`` computed pair by pair, node by node, recursively (for tests and benchmarks)."""
        totals: dict[str, torch.Tensor] = {}
        for source, delta in pairs:
            terms = self._loss_reference_one(source, delta)
            totals = {k: totals.get(k, 0) + v for k, v in terms.items()}
        return self._finish(totals, len(pairs))

    def _loss_reference_one(self, source: Shape, delta: ShapeDelta) -> dict[str, torch.Tensor]:
        tax, f = source.taxonomy, self.config.feature_size
        feats: list = []  # (v_box, v_tree) per source node, pre-order
        self.encoder.encode_reference(source.root, source.root.label, tax, feats)
        walk = list(source.walk())
        index = {id(p): i for i, (_, p) in enumerate(walk)}
        children = [[index[id(c)] for c in p.children] for _, p in walk]
        sem = [tax.id(path) for path, _ in walk]
        additions: dict[int, list[Part]] = {}
        for i, part in delta.added:
            additions.setdefault(i, []).append(part)
        boxes = torch.tensor(np.stack([p.box for _, p in walk]), dtype=torch.float32)
        dboxes = torch.tensor(np.asarray(delta.box_deltas), dtype=torch.float32)
        types = [int(t) for t in delta.types]
        zeros = torch.zeros(1, f)

        def entry(y, v_box, y_dbox, sem_id, kind):
            return torch.cat([y, v_box, y_dbox, one_hot(torch.tensor([sem_id]), self.num_sem),
                              one_hot(torch.tensor([kind]), NUM_TYPES)], 1)

        def encode(i):  # delta-subtree feature of kept node i
            entries = []
            for c in children[i]:
                if types[c] == KEEP:
                    entries.append(entry(encode(c), feats[c][0], self.delta_box_encoder(dboxes[c:c + 1]), sem[c], KEEP))
                else:
                    entries.append(entry(feats[c][1], feats[c][0], zeros, sem[c], DELETE))
            for part in additions.get(i, []):
                path = f"{walk[i][0]}/{part.label}"
                a_box, a_tree = self.encoder.encode_reference(part, path, tax)
                entries.append(entry(a_tree, zeros, a_box, tax.id(path), ADD))
            if not entries:
                return zeros
            entries = torch.cat(entries)
            return self.delta_tree(entries, torch.zeros(len(entries), dtype=torch.long), 1)

        root_entry = entry(encode(0), feats[0][0], self.delta_box_encoder(dboxes[:1]), sem[0], KEEP)
        z, mu, logvar = self.sampler(self.delta_tree(root_entry, torch.zeros(1, dtype=torch.long), 1),
                                     sample=self.training)
        terms = {k: zeros.new_zeros(()) for k in ("type", "diff_box", "box", "leaf", "exists", "semantic")}
        w = self.config.unmatched_size_weight

        def add(key, value):
            terms[key] = terms[key] + value

        def decode(i, x):  # kept node i with decoder feature x (1, F)
            pred = self.box_delta_decoder(x)
            add("diff_box", box_loss(apply_box_delta_torch(boxes[i:i + 1], pred),
                                         apply_box_delta_torch(boxes[i:i + 1], dboxes[i:i + 1])).sum())
            for c in children[i]:
                xc = self.node_decoder(torch.cat([x, z, feats[c][0], feats[c][1],
                                                  one_hot(torch.tensor([sem[c]]), self.num_sem)], 1))
                add("type", F.cross_entropy(self.type_classifier(xc), torch.tensor([types[c]]), reduction="sum"))
                if types[c] == KEEP:
                    decode(c, xc)
            if not self.allowed[sem[i]].any():
                return
            exists, sem_logits, slot_feat = self.add_decoder(x)
            slot_box = self.added_decoder.box(slot_feat[0])  # (S, 10)
            parts = additions.get(i, [])
            matched = torch.zeros(len(slot_box))
            if parts:
                gt = torch.tensor(np.stack([p.box for p in parts]), dtype=torch.float32)
                slot = match_slots(gt, slot_box[None], torch.zeros(len(parts), dtype=torch.long), [len(parts)])
                matched[slot] = 1.0
                paths = [f"{walk[i][0]}/{p.label}" for p in parts]
                add("semantic", F.cross_entropy(sem_logits[0, slot], torch.tensor([tax.id(p) for p in paths]),
                                                reduction="sum"))
                for part, path, k in zip(parts, paths, slot.tolist()):
                    sub = self.added_decoder.tree_loss_reference(slot_feat[:, k], part, path, tax, w)
                    for key, value in sub.items():
                        add(key, value)
            add("exists", F.binary_cross_entropy_with_logits(exists[0], matched, reduction="sum"))
            add("box", w * (slot_box[:, 3:6].pow(2).sum(-1) * (1 - matched)).sum())

        decode(0, self.root_decoder(torch.cat([z, feats[0][1]], 1)))
        if logvar is not None:
            terms["kl"] = kl_divergence(mu, logvar).sum()
        return terms

    # ---------------------------------------------------------------------------------- inference

    @torch.no_grad()
    def encode_delta(self, sources: list[Shape], deltas: list[ShapeDelta]) -> torch.Tensor:
        """Latent codes of deltas of their sources (the means): (B, D)."""
        check_vocabulary(sources, self.taxonomy)
        batch = self.collate(list(zip(sources, deltas))).to(self.device)
        box_feat, tree_feat = self.encoder(batch.source)
        return self.sampler(self._delta_code(batch.source, batch.delta, box_feat, tree_feat), sample=False)[1]

    @torch.no_grad()
    def decode_delta(self, sources: list[Shape], z: torch.Tensor) -> list[ShapeDelta]:
        """Deltas of ``sources`` decoded from codes z: (B, D), all at once, one level at a time.

        A source node is kept if the classifier says so and its parent is kept; a kept node's
        slots with exists logit > 0 become added parts (at most ``MAX_CHILDREN`` children in all,
        highest logits first), labelled by the best label the taxonomy allows under the node.
        """
        z = torch.as_tensor(z, dtype=torch.float32, device=self.device)
        if len(sources) != len(z):
            raise ValueError(f"{len(sources)} sources but {len(z)} codes")
        check_vocabulary(sources, self.taxonomy)
        src = TreeBatch.from_shapes(sources).to(self.device)
        box_feat, tree_feat = self.encoder(src)
        x, _ = self._node_features(src, z, box_feat, tree_feat, None)
        keep = self.type_classifier(x).argmax(1) == KEEP
        alive = torch.zeros(src.num_nodes, dtype=torch.bool, device=x.device)
        alive[src.roots] = True
        for idx in src.levels[1:]:
            alive[idx] = alive[src.parent[idx]] & keep[idx]
        box_deltas = self._box_deltas(x)
        if self.debias:
            box_deltas = without_size_bias(box_deltas, self._identity_box_deltas(sources))
        box_deltas[~alive] = torch.from_numpy(IDENTITY_BOX_DELTA).to(x.device)
        kept = (alive & self.allowed[src.sem].any(1)).nonzero()[:, 0]  # kept nodes that admit children
        exists, sem_logits, slot_feat = self.add_decoder(x[kept])  # (K, S), (K, S, C), (K, S, F)
        allowed = self.allowed[src.sem[kept]]  # (K, C)
        sem = sem_logits.masked_fill(~allowed[:, None, :], float("-inf")).argmax(-1)  # (K, S)
        child_alive = alive & (src.parent != torch.arange(src.num_nodes, device=x.device))
        room = MAX_CHILDREN - torch.bincount(src.parent[child_alive], minlength=src.num_nodes)[kept]  # (K,)
        rank = exists.argsort(1, descending=True).argsort(1)
        accept = (exists > 0) & (rank < room[:, None])
        p, s = accept.nonzero(as_tuple=True)
        parts = self.added_decoder.decode(slot_feat[p, s], sem[p, s], self.allowed, self.taxonomy)
        attach = kept[p].tolist()
        types = torch.where(alive, KEEP, DELETE).cpu().numpy()
        ptr, owner = src.ptr.tolist(), src.batch.tolist()
        added: list[list] = [[] for _ in sources]
        for i, part in zip(attach, parts):
            added[owner[i]].append((i - ptr[owner[i]], part))
        box_np = box_deltas.cpu().numpy()
        return [ShapeDelta(types[ptr[b]:ptr[b + 1]].copy(), box_np[ptr[b]:ptr[b + 1]].copy(), added[b])
                for b in range(len(sources))]

    def _box_deltas(self, x: torch.Tensor) -> torch.Tensor:
        """Decoder features (N, F) -> box deltas (N, 10), float64, canonical rotations."""
        box_deltas = self.box_delta_decoder(x)
        return torch.cat([box_deltas[:, :6], quat_canonical(box_deltas[:, 6:])], 1).double()

    def _identity_box_deltas(self, sources: list[Shape]) -> torch.Tensor:
        """The box deltas (N, 10) that the code of "no edit" decodes to, per node of ``sources``
        (one encode and decode per distinct source object): the model's own error on each box."""
        distinct = list({id(s): s for s in sources}.values())
        nothing = [ShapeDelta(np.full(s.num_nodes(), KEEP), np.tile(IDENTITY_BOX_DELTA, (s.num_nodes(), 1)))
                   for s in distinct]
        batch = self.collate(list(zip(distinct, nothing))).to(self.device)
        src = batch.source
        box_feat, tree_feat = self.encoder(src)  # once, for the code and for its decoding
        z = self.sampler(self._delta_code(src, batch.delta, box_feat, tree_feat), sample=False)[1]
        per_node = self._box_deltas(self._node_features(src, z, box_feat, tree_feat, None)[0])
        ptr, row = src.ptr.tolist(), {id(s): i for i, s in enumerate(distinct)}
        return torch.cat([per_node[ptr[row[id(s)]]:ptr[row[id(s)] + 1]] for s in sources])

    def _apply_codes(self, sources: list[Shape], z: torch.Tensor) -> list[Shape]:
        return [apply_delta(s, d) for s, d in zip(sources, self.decode_delta(sources, z))]

    @torch.no_grad()
    def generate_deltas(self, source: Shape, n: int, seed: int = 0) -> list[ShapeDelta]:
        """``n`` deltas of ``source`` decoded from codes z ~ N(0, I) (reproducible for a seed)."""
        from .cli_util import check_seed

        if isinstance(n, bool) or not isinstance(n, numbers.Integral) or n < 1:
            raise InputError(f"the number of edits must be a whole number of at least 1, got {n!r}")
        g = torch.Generator().manual_seed(check_seed(seed))
        z = torch.randn(int(n), self.config.feature_size, generator=g).to(self.device)
        return self.decode_delta([source] * int(n), z)

    def generate(self, source: Shape, n: int, seed: int = 0) -> list[Shape]:
        """``n`` edits of ``source``: the deltas of ``generate_deltas`` applied to it."""
        return [apply_delta(source, d) for d in self.generate_deltas(source, n, seed)]

    @torch.no_grad()
    def transfer(self, source_a, target_b, source_c):
        """The edit A -> B applied to C: ``C + dec(enc(A, B - A) | C)``.

        Shapes give a Shape; lists of shapes (of equal length) give a list, decoded as one batch.
        """
        single = isinstance(source_a, Shape)
        a, b, c = ([source_a], [target_b], [source_c]) if single else (list(source_a), list(target_b), list(source_c))
        z = self.encode_delta(a, [compute_delta(x, y) for x, y in zip(a, b)])
        out = self._apply_codes(c, z)
        return out[0] if single else out

    @torch.no_grad()
    def interpolate(self, source: Shape, delta_a: ShapeDelta, delta_b: ShapeDelta, steps: int = 5) -> list[Shape]:
        """Edits of ``source`` along the straight line between the codes of two of its deltas."""
        za, zb = self.encode_delta([source, source], [delta_a, delta_b])
        t = torch.linspace(0, 1, steps, device=self.device)[:, None]
        return self._apply_codes([source] * steps, (1 - t) * za + t * zb)

    @torch.no_grad()
    def reconstruct(self, sources: list[Shape], targets: list[Shape]) -> list[Shape]:
        """Each target as its source plus the decoded code of the true delta."""
        z = self.encode_delta(sources, [compute_delta(s, t) for s, t in zip(sources, targets)])
        return self._apply_codes(sources, z)
