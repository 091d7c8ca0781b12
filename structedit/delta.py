"""Shape deltas: how one part hierarchy turns into another.

A ``ShapeDelta`` is laid out over the source tree in pre-order (``Part.walk``): each source node
is kept (its box changed by a box delta) or deleted (with its subtree), and whole target subtrees
are added under kept source nodes. A box delta is ``[dcenter(3), dsize(3), dq(4)]`` with
``center' = center + dcenter``, ``size' = size + dsize`` and ``q' = dq * q`` (so ``dq = q_t q_s^-1``).
The root is always kept and its box delta is part of the delta (and supervised in training).
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .matching import match_children
from .partnet_io import part_from_dict, part_to_dict
from .quaternion import quat_canonical, quat_conj, quat_mul
from .shape import Part, Shape

KEEP, DELETE = 0, 1
IDENTITY_BOX_DELTA = np.array([0, 0, 0, 0, 0, 0, 1, 0, 0, 0], dtype=np.float64)


@dataclass(eq=False)
class ShapeDelta:
    """types : (N,) int, KEEP or DELETE per source node (pre-order);
    box_deltas : (N, 10) float, per source node (identity for deleted nodes);
    added : list of (source node index, subtree) pairs: the subtree is added under that node.
    """

    types: np.ndarray
    box_deltas: np.ndarray
    added: list[tuple[int, Part]] = field(default_factory=list)

    @property
    def num_source_nodes(self) -> int:
        return len(self.types)

    def is_identity(self, atol: float = 1e-6) -> bool:
        """True if the delta deletes and adds nothing and moves no box."""
        if self.added or (self.types == DELETE).any():
            return False
        d = self.box_deltas
        return bool(np.allclose(d[:, :6], 0, atol=atol) and np.allclose(np.abs(d[:, 6]), 1, atol=atol))

    def to_dict(self) -> dict:
        return {
            "types": self.types.tolist(),
            "box_deltas": self.box_deltas.tolist(),
            "added": [{"parent": int(i), "subtree": part_to_dict(p, keep_edges=False)} for i, p in self.added],
        }

    @classmethod
    def from_dict(cls, data: dict) -> "ShapeDelta":
        """Inverse of ``to_dict``; a malformed delta raises ValueError."""
        try:
            types = np.asarray(data["types"], dtype=np.int64).reshape(-1)
            box_deltas = np.asarray(data["box_deltas"], dtype=np.float64).reshape(len(types), 10)
            added = [(int(a["parent"]), part_from_dict(a["subtree"], keep_edges=False)) for a in data.get("added", [])]
        except (KeyError, TypeError, ValueError) as e:
            raise ValueError(f"delta: malformed ({type(e).__name__}: {e})") from None
        if not np.isin(types, (KEEP, DELETE)).all() or any(not 0 <= i < len(types) for i, _ in added):
            raise ValueError("delta: node types must be 0/1 and add parents must be source node indices")
        if not np.isfinite(box_deltas).all():
            raise ValueError("delta: box deltas hold NaN or infinite numbers")
        return cls(types, box_deltas, added)


def box_delta(source_box: np.ndarray, target_box: np.ndarray) -> np.ndarray:
    """(..., 10), (..., 10) -> (..., 10) box delta with a canonical rotation."""
    d = np.empty(np.broadcast_shapes(source_box.shape, target_box.shape))
    d[..., :6] = target_box[..., :6] - source_box[..., :6]
    d[..., 6:] = quat_canonical(quat_mul(target_box[..., 6:], quat_conj(source_box[..., 6:])))
    return d


def apply_box_delta(box: np.ndarray, delta: np.ndarray) -> np.ndarray:
    """(..., 10), (..., 10) -> (..., 10). Sizes are clamped at 0; the rotation is re-normalised
    (a zero rotation delta counts as the identity)."""
    out = np.empty(np.broadcast_shapes(box.shape, delta.shape))
    out[..., :3] = box[..., :3] + delta[..., :3]
    out[..., 3:6] = np.maximum(box[..., 3:6] + delta[..., 3:6], 0.0)
    norm = np.linalg.norm(delta[..., 6:], axis=-1, keepdims=True)
    dq = np.where(norm > 1e-12, delta[..., 6:] / np.maximum(norm, 1e-12), IDENTITY_BOX_DELTA[6:])  # 0 -> identity
    out[..., 6:] = quat_canonical(quat_mul(dq, box[..., 6:]))
    return out


def compute_delta(source: Shape, target: Shape) -> ShapeDelta:
    """The delta that turns ``source`` into ``target``.

    Recursive from the roots: children are matched only within the same label by a linear
    assignment on box distance (``match_children``); matched pairs recurse, unmatched source
    children are deleted, unmatched target children are added as whole subtrees.
    """
    if source.root.label != target.root.label:
        raise ValueError(f"delta: root labels differ ({source.root.label} vs {target.root.label})")
    src_parts = source.parts()
    index = {id(p): i for i, p in enumerate(src_parts)}
    types = np.full(len(src_parts), DELETE, dtype=np.int64)
    box_deltas = np.tile(IDENTITY_BOX_DELTA, (len(src_parts), 1))
    added: list[tuple[int, Part]] = []
    kept, target_boxes = [], []
    stack = [(source.root, target.root)]
    while stack:
        s, t = stack.pop()
        i = index[id(s)]
        kept.append(i)
        target_boxes.append(t.box)
        pairs = match_children(s, t)
        stack.extend((s.children[a], t.children[b]) for a, b in pairs)
        matched_t = {b for _, b in pairs}
        added.extend((i, t.children[b].copy()) for b in range(len(t.children)) if b not in matched_t)
    types[kept] = KEEP
    box_deltas[kept] = box_delta(np.stack([src_parts[i].box for i in kept]), np.stack(target_boxes))
    added.sort(key=lambda a: a[0])
    return ShapeDelta(types, box_deltas, added)


def apply_delta(source: Shape, delta: ShapeDelta) -> Shape:
    """The shape ``delta`` turns ``source`` into (the source is not modified)."""
    src_parts = source.parts()
    if len(src_parts) != delta.num_source_nodes:
        raise ValueError(f"delta is for a source of {delta.num_source_nodes} nodes, not {len(src_parts)}")
    if delta.types[0] != KEEP:
        raise ValueError("delta deletes the root")
    index = {id(p): i for i, p in enumerate(src_parts)}
    boxes = apply_box_delta(np.stack([p.box for p in src_parts]), delta.box_deltas)
    new: dict[int, Part] = {}
    for i, p in enumerate(src_parts):
        if delta.types[i] == KEEP:
            new[i] = Part(p.label, boxes[i], [], p.id)
    for i, p in enumerate(src_parts):
        if i in new:
            new[i].children = [new[index[id(c)]] for c in p.children if index[id(c)] in new]
    for parent, subtree in delta.added:
        if parent in new:
            new[parent].children.append(subtree.copy())
    return Shape(new[0], source.taxonomy, source.name)
