"""Packed batches of part trees and of shape deltas (flat node tensors, PyG/pytorch3d style).

A batch of ``B`` trees with ``N`` nodes in all is held as flat tensors, the nodes of each tree in
pre-order (``Part.walk``) and the trees one after the other:

- ``boxes (N, 10)`` float32, ``sem (N,)`` taxonomy ids of the full label paths,
- ``parent (N,)`` global index of the parent (a root points at itself), ``depth (N,)``,
  ``child_slot (N,)`` position among its siblings, ``num_children (N,)``,
- ``batch (N,)`` tree of each node and ``ptr (B+1,)`` the offsets (tree ``b`` is ``ptr[b]:ptr[b+1]``),
- ``levels``: ``levels[d]`` the global indices of the nodes at depth ``d``, ascending.

Because of the pre-order, the nodes of one level come grouped by parent, in the order of their
parents in the level above; the bottom-up encoders and top-down decoders rely on that.

A ``DeltaBatch`` holds a batch of ``ShapeDelta`` aligned with the ``TreeBatch`` of their sources:
per source node a type and a box delta, and the added subtrees as their own ``TreeBatch`` (one
"tree" per addition, sorted by attachment) with ``added_parent`` the global source node index
each one hangs under.
"""
from __future__ import annotations

from dataclasses import dataclass, fields, replace

import numpy as np
import torch

from .delta import KEEP, ShapeDelta
from .shape import Part, Shape
from .taxonomy import Taxonomy


@dataclass
class TreeBatch:
    """Packed part trees; see the module docstring for the layout."""

    boxes: torch.Tensor
    sem: torch.Tensor
    parent: torch.Tensor
    depth: torch.Tensor
    child_slot: torch.Tensor
    num_children: torch.Tensor
    batch: torch.Tensor
    ptr: torch.Tensor
    levels: list[torch.Tensor]
    node_id: torch.Tensor
    names: list[str]

    def to(self, device: torch.device | str) -> "TreeBatch":
        """The same batch with its tensors on ``device``."""
        return _to(self, device)

    @property
    def num_trees(self) -> int:
        return len(self.ptr) - 1

    @property
    def num_nodes(self) -> int:
        return len(self.sem)

    @property
    def roots(self) -> torch.Tensor:
        """(B,) global index of each root."""
        return self.ptr[:-1]

    @property
    def is_leaf(self) -> torch.Tensor:
        """(N,) bool."""
        return self.num_children == 0

    @classmethod
    def from_shapes(cls, shapes: list[Shape]) -> "TreeBatch":
        """Pack shapes (labels become ids of their own taxonomy)."""
        return cls.from_parts([(s.root, "", s.taxonomy) for s in shapes], [s.name for s in shapes])

    @classmethod
    def from_parts(cls, roots: list[tuple[Part, str, Taxonomy]], names: list[str] | None = None) -> "TreeBatch":
        """Pack subtrees given as (root part, full label path of its parent or "", taxonomy)."""
        boxes, sem, parent, depth, slot, nchild, batch, node_id, ptr = [], [], [], [], [], [], [], [], [0]
        for b, (root, prefix, taxonomy) in enumerate(roots):
            offset = len(sem)
            stack = [(root, f"{prefix}/{root.label}" if prefix else root.label, offset, 0, 0)]
            while stack:  # pre-order: children pushed reversed
                part, path, par, d, k = stack.pop()
                i = len(sem)
                boxes.append(part.box)
                sem.append(taxonomy.id(path))
                parent.append(par if d else i)
                depth.append(d)
                slot.append(k)
                nchild.append(len(part.children))
                batch.append(b)
                node_id.append(part.id)
                stack.extend((c, f"{path}/{c.label}", i, d + 1, j) for j, c in reversed(list(enumerate(part.children))))
            ptr.append(len(sem))
        depth_t = torch.tensor(depth, dtype=torch.long)
        num_levels = int(depth_t.max()) + 1 if len(depth) else 0
        order = torch.argsort(depth_t, stable=True)
        counts = torch.bincount(depth_t, minlength=num_levels).tolist()
        return cls(
            boxes=torch.tensor(np.asarray(boxes, dtype=np.float32).reshape(-1, 10)),
            sem=torch.tensor(sem, dtype=torch.long),
            parent=torch.tensor(parent, dtype=torch.long),
            depth=depth_t,
            child_slot=torch.tensor(slot, dtype=torch.long),
            num_children=torch.tensor(nchild, dtype=torch.long),
            batch=torch.tensor(batch, dtype=torch.long),
            ptr=torch.tensor(ptr, dtype=torch.long),
            levels=list(order.split(counts)),
            node_id=torch.tensor(node_id, dtype=torch.long),
            names=list(names) if names is not None else [""] * len(roots),
        )

    def to_parts(self, taxonomy: Taxonomy) -> list[Part]:
        """The root ``Part`` of every tree (boxes at float32 precision)."""
        return parts_from_flat(self.boxes, self.sem, self.parent, taxonomy, self.node_id)

    def to_shapes(self, taxonomy: Taxonomy) -> list[Shape]:
        """Undo ``from_shapes``."""
        return [Shape(root, taxonomy, name) for root, name in zip(self.to_parts(taxonomy), self.names)]


@dataclass
class DeltaBatch:
    """A batch of deltas aligned with the ``TreeBatch`` of their sources.

    types : (N,) long KEEP/DELETE per source node; box_deltas : (N, 10);
    alive : (N,) bool, kept together with all its ancestors (the nodes of the target);
    added : TreeBatch of the A added subtrees, sorted by attachment; added_parent : (A,) global
    source node index each added subtree hangs under.
    """

    types: torch.Tensor
    box_deltas: torch.Tensor
    alive: torch.Tensor
    added: TreeBatch
    added_parent: torch.Tensor

    def to(self, device: torch.device | str) -> "DeltaBatch":
        """The same batch with its tensors on ``device``."""
        return replace(_to(self, device), added=self.added.to(device))

    @classmethod
    def from_deltas(cls, sources: list[Shape], deltas: list[ShapeDelta]) -> "DeltaBatch":
        """Pack ``deltas[b]`` of ``sources[b]``; ValueError if a delta does not fit its source."""
        if len(sources) != len(deltas):
            raise ValueError(f"{len(sources)} sources but {len(deltas)} deltas")
        types, box_deltas, alive_all, added, added_parent = [], [], [], [], []
        offset = 0
        for source, delta in zip(sources, deltas):
            walk = list(source.walk())
            if len(walk) != delta.num_source_nodes:
                raise ValueError(f"delta is for a source of {delta.num_source_nodes} nodes, not {len(walk)}")
            alive = _alive(source, delta.types)
            for i, subtree in sorted(delta.added, key=lambda a: a[0]):
                if not alive[i]:
                    raise ValueError(f"delta adds a part under deleted source node {i}")
                added.append((subtree, walk[i][0], source.taxonomy))
                added_parent.append(offset + i)
            alive_all += alive
            types.append(np.asarray(delta.types, dtype=np.int64))
            box_deltas.append(np.asarray(delta.box_deltas, dtype=np.float32).reshape(-1, 10))
            offset += len(walk)
        return cls(
            types=torch.from_numpy(np.concatenate(types)) if types else torch.zeros(0, dtype=torch.long),
            box_deltas=torch.from_numpy(np.concatenate(box_deltas)) if types else torch.zeros(0, 10),
            alive=torch.tensor(alive_all, dtype=torch.bool),
            added=TreeBatch.from_parts(added),
            added_parent=torch.tensor(added_parent, dtype=torch.long),
        )

    def to_deltas(self, sources: TreeBatch, taxonomy: Taxonomy) -> list[ShapeDelta]:
        """Undo ``from_deltas`` (``sources`` is the packed batch of the sources)."""
        ptr = sources.ptr.tolist()
        added = [[] for _ in range(sources.num_trees)]
        owner = sources.batch[self.added_parent].tolist()
        for b, i, part in zip(owner, self.added_parent.tolist(), self.added.to_parts(taxonomy)):
            added[b].append((i - ptr[b], part))
        types, box_deltas = self.types.cpu().numpy(), self.box_deltas.cpu().double().numpy()
        return [ShapeDelta(types[ptr[b]:ptr[b + 1]].copy(), box_deltas[ptr[b]:ptr[b + 1]].copy(), added[b])
                for b in range(sources.num_trees)]


def _to(batch, device):
    """A copy of a batch dataclass with its tensor fields (and lists of tensors) moved to ``device``."""
    moved = {}
    for f in fields(batch):
        value = getattr(batch, f.name)
        if isinstance(value, torch.Tensor):
            moved[f.name] = value.to(device)
        elif isinstance(value, list) and value and isinstance(value[0], torch.Tensor):
            moved[f.name] = [v.to(device) for v in value]
    return replace(batch, **moved)


def _alive(source: Shape, types: np.ndarray) -> list[bool]:
    """Per source node (pre-order): kept together with all its ancestors."""
    parts = source.parts()
    index = {id(p): i for i, p in enumerate(parts)}
    alive = [False] * len(parts)
    alive[0] = types[0] == KEEP
    for i, p in enumerate(parts):
        for c in p.children:
            j = index[id(c)]
            alive[j] = alive[i] and types[j] == KEEP
    return alive


def parts_from_flat(boxes: torch.Tensor, sem: torch.Tensor, parent: torch.Tensor, taxonomy: Taxonomy,
                    node_id: torch.Tensor | None = None) -> list[Part]:
    """Parts from flat node tensors (boxes (M, 10), sem (M,), parent (M,) with roots pointing at
    themselves, parents before children); siblings keep their index order. Returns the roots in order.
    """
    boxes_np = boxes.detach().cpu().double().numpy()
    ids = node_id.tolist() if node_id is not None else [0] * len(sem)
    labels = [p.rpartition("/")[2] for p in taxonomy.paths]
    parts = [Part(labels[s], boxes_np[i], [], ids[i]) for i, s in enumerate(sem.tolist())]
    roots = []
    for i, p in enumerate(parent.tolist()):
        if p == i:
            roots.append(parts[i])
        else:
            parts[p].children.append(parts[i])
    return roots
