"""Shapes as trees of oriented part boxes."""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Iterator

import numpy as np

from .box import canonical_box
from .taxonomy import Taxonomy, load_taxonomy

MAX_CHILDREN = 10  # as StructureNet / StructEdit
MAX_DEPTH = 16  # deeper trees are treated as corrupt input


@dataclass(eq=False)
class Part:
    """One node of a part hierarchy.

    label : local semantic name (``leg``); the full path comes from the ancestors.
    box : (10,) float, centre, full sizes, unit quaternion (w, x, y, z).
    children : sub-parts; a part without children is a leaf.
    id : the node id of the file it came from (kept for round trips; not used by models).
    edges : the file's relationship edges between the children, kept verbatim, unused.
    """

    label: str
    box: np.ndarray
    children: list["Part"] = field(default_factory=list)
    id: int = 0
    edges: list | None = None

    def __post_init__(self):
        self.box = canonical_box(np.asarray(self.box, dtype=np.float64).reshape(10))

    @property
    def center(self) -> np.ndarray:
        return self.box[:3]

    @property
    def size(self) -> np.ndarray:
        return self.box[3:6]

    @property
    def quat(self) -> np.ndarray:
        return self.box[6:10]

    @property
    def is_leaf(self) -> bool:
        return not self.children

    def copy(self) -> "Part":
        """A deep copy of the subtree."""
        return Part(self.label, self.box.copy(), [c.copy() for c in self.children], self.id,
                    None if self.edges is None else [dict(e) for e in self.edges])

    def walk(self, prefix: str = "") -> Iterator[tuple[str, "Part"]]:
        """Pre-order (full label path, part) pairs of the subtree; ``prefix`` is the parent's path."""
        stack = [(f"{prefix}/{self.label}" if prefix else self.label, self)]
        while stack:
            path, part = stack.pop()
            yield path, part
            stack.extend((f"{path}/{c.label}", c) for c in reversed(part.children))

    def num_nodes(self) -> int:
        return sum(1 for _ in self.walk())


@dataclass(eq=False)
class Shape:
    """A part hierarchy: the root part plus the taxonomy its labels come from."""

    root: Part
    taxonomy: Taxonomy = field(default_factory=lambda: load_taxonomy("synthetic"))
    name: str = ""

    def walk(self) -> Iterator[tuple[str, Part]]:
        """Pre-order (full label path, part) pairs."""
        return self.root.walk()

    def parts(self) -> list[Part]:
        return [p for _, p in self.walk()]

    def leaves(self) -> list[Part]:
        return [p for _, p in self.walk() if p.is_leaf]

    def leaf_boxes(self) -> np.ndarray:
        """(L, 10) boxes of the leaves in pre-order."""
        return np.stack([p.box for p in self.leaves()])

    def num_nodes(self) -> int:
        return self.root.num_nodes()

    def copy(self) -> "Shape":
        return Shape(self.root.copy(), self.taxonomy, self.name)

    def validate(self) -> None:
        """Raise ``ShapeError`` naming the node if the tree breaks the taxonomy or the limits."""
        seen: set[int] = set()
        stack = [(self.root.label, self.root, 0)]
        while stack:
            path, part, depth = stack.pop()
            if id(part) in seen:
                raise ShapeError(f"node {path}: the tree has a cycle or a shared node")
            seen.add(id(part))
            if depth > MAX_DEPTH:
                raise ShapeError(f"node {path}: deeper than {MAX_DEPTH} levels")
            if path not in self.taxonomy:
                raise ShapeError(f"node {path}: label is not in taxonomy {self.taxonomy.name}")
            if len(part.children) > MAX_CHILDREN:
                raise TooManyChildren(f"node {path}: {len(part.children)} children, at most {MAX_CHILDREN}")
            if not np.isfinite(part.box).all():
                raise ShapeError(f"node {path}: box holds NaN or infinite numbers")
            if (part.size < 0).any():
                raise ShapeError(f"node {path}: negative box size")
            stack.extend((f"{path}/{c.label}", c, depth + 1) for c in part.children)


class ShapeError(ValueError):
    """A shape that breaks its taxonomy or the tree limits; the message names the node."""


class TooManyChildren(ShapeError):
    """A node with more than ``MAX_CHILDREN`` children: a readable shape that no model's slots can hold."""


def shapes_equal(a: Part, b: Part, atol: float = 1e-5) -> bool:
    """Same tree up to the order of siblings, same labels, boxes within ``atol``.

    Quaternions are compared up to sign; ``atol`` is absolute. Siblings are paired greedily and,
    if that fails, by a perfect matching of the "equal subtrees" relation, so near-duplicate
    siblings cannot mislead it.
    """
    from scipy.optimize import linear_sum_assignment

    if a.label != b.label or len(a.children) != len(b.children):
        return False
    if not _boxes_close(a.box, b.box, atol):
        return False
    if not a.children:
        return True
    unused = list(range(len(b.children)))
    for ca in a.children:  # greedy first: when it pairs every child, that pairing proves equality
        j = next((j for j in unused if shapes_equal(ca, b.children[j], atol)), None)
        if j is None:
            break
        unused.remove(j)
    else:
        return True
    equal = np.array([[shapes_equal(ca, cb, atol) for cb in b.children] for ca in a.children])
    rows, cols = linear_sum_assignment(-equal.astype(float))
    return bool(equal[rows, cols].all())


def _boxes_close(a: np.ndarray, b: np.ndarray, atol: float) -> bool:
    if np.abs(a[:6] - b[:6]).max() > atol:
        return False
    return bool(np.abs(a[6:] - b[6:]).max() <= atol or np.abs(a[6:] + b[6:]).max() <= atol)
