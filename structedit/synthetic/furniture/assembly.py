"""From a builder's tree of labelled solids to a normalised ``Shape`` and per-node surface points.

Builders return ``Node`` trees: leaves carry a ``Solid``, internal nodes only children. ``assemble``
puts the leaves into the unit sphere as the project's synthetic shapes are
(``structedit.synthetic.normalize.unit_sphere_transform`` of the leaf boxes), sets every leaf box to
its solid's oriented box and every internal box to the tight axis-aligned box of its children
(``structedit.synthetic.bounds.fit_internal_boxes``, as the ShapeAssembly import does), numbers the
nodes in pre-order and checks the tree against the category's taxonomy. ``sample_points`` draws
area-weighted points on the union of the meshes of a node's leaves.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ...shape import Part, Shape
from ...taxonomy import load_taxonomy
from ..bounds import fit_internal_boxes
from ..normalize import unit_sphere_transform
from .meshes import IDENTITY, Solid


@dataclass(eq=False)
class Node:
    """A builder's node: ``label`` (local name), ``children``, and a ``solid`` on leaves."""

    label: str
    children: list["Node"] = field(default_factory=list)
    solid: Solid | None = None

    def leaves(self) -> list["Node"]:
        """The leaves of the subtree, in pre-order."""
        if not self.children:
            return [self]
        return [leaf for c in self.children for leaf in c.leaves()]

    def moved(self, rotation: np.ndarray = IDENTITY, translation=(0.0, 0.0, 0.0)) -> "Node":
        """A copy with every solid moved by ``x -> rotation @ x + translation``."""
        solid = None if self.solid is None else self.solid.moved(rotation, translation)
        return Node(self.label, [c.moved(rotation, translation) for c in self.children], solid)

    def rotated_about(self, rotation: np.ndarray, pivot) -> "Node":
        """A copy turned by ``rotation`` (3, 3) about the point ``pivot`` (3,)."""
        pivot = np.asarray(pivot, float)
        return self.moved(rotation, pivot - rotation @ pivot)


def leaf(label: str, solid: Solid) -> Node:
    return Node(label, [], solid)


def group(label: str, children: list[Node]) -> Node:
    return Node(label, list(children))


def assemble(root: Node, taxonomy: str, name: str) -> tuple[Shape, list[list[Solid]]]:
    """The normalised, validated ``Shape`` of ``root`` and, per node id, the solids of its leaves."""
    leaves = root.leaves()
    if any(n.solid is None for n in leaves):
        raise ValueError(f"{name}: a leaf without geometry")
    centre, scale = unit_sphere_transform(np.stack([n.solid.box() for n in leaves]))
    solids: list[list[Solid]] = []

    def convert(node: Node) -> Part:
        my_id = len(solids)
        solids.append([])
        if node.solid is not None:
            solid = node.solid.scaled(centre, scale)
            solids[my_id].append(solid)
            return Part(node.label, solid.box(), [], my_id)
        part = Part(node.label, np.array([0, 0, 0, 0, 0, 0, 1.0, 0, 0, 0]), [], my_id)  # box: fitted below
        part.children = [convert(child) for child in node.children]
        return part

    part_root = convert(root)
    _collect_descendant_solids(part_root, solids)
    fit_internal_boxes(part_root)
    shape = Shape(part_root, load_taxonomy(taxonomy), name)
    shape.validate()
    return shape, solids


def _collect_descendant_solids(part: Part, solids: list[list[Solid]]) -> list[Solid]:
    """Fill ``solids[id]`` of every internal node with its leaves' solids (in pre-order)."""
    if part.children:
        solids[part.id] = [s for c in part.children for s in _collect_descendant_solids(c, solids)]
    return solids[part.id]


def sample_points(solids: list[Solid], n: int, rng: np.random.Generator) -> np.ndarray:
    """(n, 3) points uniform by area on the union of the solids' surfaces."""
    triangles = np.concatenate([s.triangles() for s in solids])  # (F, 3, 3)
    a, b, c = triangles[:, 0], triangles[:, 1], triangles[:, 2]
    area = 0.5 * np.linalg.norm(np.cross(b - a, c - a), axis=1)
    cdf = np.cumsum(area)
    face = np.searchsorted(cdf, rng.random(n) * cdf[-1], side="right").clip(max=len(cdf) - 1)
    u, v = rng.random(n), rng.random(n)
    flip = u + v > 1
    u[flip], v[flip] = 1 - u[flip], 1 - v[flip]
    return a[face] + u[:, None] * (b[face] - a[face]) + v[:, None] * (c[face] - a[face])
