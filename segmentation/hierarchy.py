"""From labelled part instances to a part hierarchy (``structedit.Shape``) plus point -> leaf.

Input: points (N, 3), an instance id per point (-1 = none) and the full leaf label path of each
instance. Steps:

1. Each instance is a leaf; its box is ``boxes.fit_obb`` of its points (upright by default).
   Leaf labels listed in ``unique`` occur at most once under a parent (synthetic family: the seat, the
   single back surface and the back's top bar; other label spaces count them on their training
   data, ``label_space.rules_from_shapes``), so all their instances under one parent merge into one leaf.
2. The label paths give the chain of ancestors (``chair/chair_arm/armrest`` -> ``chair`` ->
   ``chair/chair_arm``). Intermediate labels listed in ``repeated`` may occur several times in one
   shape (synthetic family: ``chair/chair_arm``, one per side); their members are split spatially:
   the number of groups is the largest count of any member label (2 armrests -> 2 arms), the
   instances of that label seed the groups, and every other label's instances join the nearest
   seed by closest-point distance (a one-to-one assignment when the counts agree, so each arm gets
   one armrest and one support). Every other intermediate label is one node (one back, one base).
3. A node with more than ``MAX_CHILDREN`` children merges its smallest child into the nearest
   child of the same label until it fits (a taxonomy node has at most 10 child labels, so this ends).
4. Children are ordered by taxonomy id, then by box centre (x, z, y). Internal boxes are fitted
   to the corners of their children's boxes, so they enclose every descendant box.

Output: the ``Shape`` and ``point_part`` (N,), the index into ``shape.parts()`` (pre-order) of
each point's leaf, -1 for points of no instance.

Before this, a segmenter's labels may name two subtypes of one OR node (a leg base and a pedestal
under one table base); ``one_subtype`` keeps one, by the network's semantic probabilities.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.spatial import cKDTree

from structedit.shape import MAX_CHILDREN, Part, Shape
from structedit.synthetic.bounds import box_corners
from structedit.taxonomy import Taxonomy

from .boxes import fit_obb
from .label_space import SYNTHETIC

def one_subtype(labels: list[int], instance: np.ndarray, point_sem: np.ndarray, classes: tuple[str, ...],
                taxonomy: Taxonomy) -> list[int]:
    """One child subtype under every OR node (PartNet's ``subtypes``: a table base is a leg base
    or a drawer base or a pedestal, never two), top-down: where the instances' labels name several,
    the one holding the most semantic probability over all points wins, and each instance under
    another takes the winner's leaf class of the largest probability over its own points.

    labels: class + 1 of each instance (into ``classes``, leaf paths); instance: (N,) ids (-1 = none);
    point_sem: (N, C+1) semantic probabilities ("other" first) -> the new labels.
    """
    labels = list(labels)
    for node in taxonomy.paths:  # parents come before their children
        if not taxonomy.is_or_node(node):
            continue
        prefix = node + "/"
        subtype = {i: classes[c - 1][len(prefix):].split("/")[0]
                   for i, c in enumerate(labels) if classes[c - 1].startswith(prefix)}
        present = sorted(set(subtype.values()))
        if len(present) < 2:
            continue
        under = {t: np.array([k + 1 for k, c in enumerate(classes) if c.startswith(f"{prefix}{t}/")]) for t in present}
        winner = max(present, key=lambda t: point_sem[:, under[t]].sum())
        for i, t in subtype.items():
            if t != winner:
                labels[i] = int(under[winner][point_sem[instance == i][:, under[winner]].sum(0).argmax()])
    return labels


@dataclass
class _Node:
    """A node under construction: its full label path and the instances below it (leaf: one or
    more merged instances of the same label)."""

    path: str
    instances: list[int]
    children: list["_Node"] = field(default_factory=list)
    box: np.ndarray | None = None


def shape_from_instances(points: np.ndarray, instance: np.ndarray, labels: list[str], taxonomy: Taxonomy,
                         repeated: frozenset[str] = SYNTHETIC.repeated,
                         unique: frozenset[str] = SYNTHETIC.unique, upright: bool = True,
                         name: str = "") -> tuple[Shape, np.ndarray]:
    """points: (N, 3); instance: (N,) ids into ``labels`` (-1 = none); labels: full leaf paths of the
    instances. Instances without points are dropped. Returns (shape, point_part (N,))."""
    points = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    instance = np.asarray(instance, dtype=np.int64).reshape(-1)
    if len(instance) != len(points):
        raise ValueError(f"{len(points)} points but {len(instance)} instance ids")
    if instance.size and instance.max() >= len(labels):
        raise ValueError(f"instance id {instance.max()} has no label ({len(labels)} labels)")
    for path in labels:
        if path not in taxonomy:
            raise ValueError(f"label {path!r} is not in taxonomy {taxonomy.name}")
    members = [np.flatnonzero(instance == i) for i in range(len(labels))]
    present = [i for i in range(len(labels)) if len(members[i])]
    if not present:
        raise ValueError("no labelled points: cannot build a shape")
    groups = _Grouper(points, members, labels, taxonomy, repeated, unique)
    root = groups.build(taxonomy.root, present)
    _fit_boxes(root, points, members, upright)
    shape = Shape(_to_part(root), taxonomy, name)
    for k, (_, part) in enumerate(shape.walk()):
        part.id = k
    point_part = np.full(len(points), -1, dtype=np.int64)
    for k, node in enumerate(_preorder(root)):
        if not node.children:
            for i in node.instances:
                point_part[members[i]] = k
    return shape, point_part


class _Grouper:
    def __init__(self, points, members, labels, taxonomy, repeated, unique):
        self.points, self.members, self.labels = points, members, labels
        self.taxonomy, self.repeated, self.unique = taxonomy, repeated, unique
        self._trees: dict[int, cKDTree] = {}

    def build(self, path: str, instances: list[int]) -> _Node:
        """The subtree of ``path`` over ``instances`` (all have ``path`` as a prefix)."""
        node = _Node(path, list(instances))
        if all(self.labels[i] == path for i in instances):  # a leaf
            return node
        depth = path.count("/") + 1
        by_child: dict[str, list[int]] = {}
        for i in instances:
            child = "/".join(self.labels[i].split("/")[: depth + 1])
            by_child.setdefault(child, []).append(i)
        for child_path, child_instances in by_child.items():
            if all(self.labels[i] == child_path for i in child_instances):  # leaves
                if child_path in self.unique:
                    node.children.append(_Node(child_path, child_instances))
                else:
                    node.children += [_Node(child_path, [i]) for i in child_instances]
            elif child_path in self.repeated:
                node.children += [self.build(child_path, g) for g in self.split(child_path, child_instances)]
            else:
                node.children.append(self.build(child_path, child_instances))
        self.limit_children(node)
        node.children.sort(key=lambda c: (self.taxonomy.id(c.path), *np.round(self.centre(c), 6)[[0, 2, 1]]))
        return node

    def split(self, path: str, instances: list[int]) -> list[list[int]]:
        """Spatial groups of a repeated intermediate label (see the module docstring)."""
        from scipy.optimize import linear_sum_assignment

        depth = path.count("/") + 1
        by_label: dict[str, list[int]] = {}
        for i in instances:
            by_label.setdefault("/".join(self.labels[i].split("/")[: depth + 1]), []).append(i)
        seed_label = max(by_label, key=lambda lab: (len(by_label[lab]),
                                                    sum(len(self.members[i]) for i in by_label[lab])))
        seeds = by_label.pop(seed_label)
        groups = [[s] for s in seeds]
        for label_instances in by_label.values():
            cost = np.array([[self.distance(i, s) for s in seeds] for i in label_instances])
            if len(label_instances) <= len(seeds):
                rows, cols = linear_sum_assignment(cost)
            else:
                rows, cols = np.arange(len(label_instances)), cost.argmin(axis=1)
            for r, c in zip(rows, cols):
                groups[c].append(label_instances[r])
        return groups

    def limit_children(self, node: _Node) -> None:
        """Merge the smallest child into its nearest sibling of the same label until there are at
        most MAX_CHILDREN (merged internal nodes are rebuilt over the union of their instances)."""
        while len(node.children) > MAX_CHILDREN:
            count: dict[str, int] = {}
            for c in node.children:
                count[c.path] = count.get(c.path, 0) + 1
            candidates = [c for c in node.children if count[c.path] > 1]
            if not candidates:
                raise ValueError(f"node {node.path}: more than {MAX_CHILDREN} children of distinct labels")
            small = min(candidates, key=lambda c: sum(len(self.members[i]) for i in c.instances))
            others = [c for c in candidates if c is not small and c.path == small.path]
            near = min(others, key=lambda c: min(self.distance(i, j) for i in small.instances for j in c.instances))
            node.children.remove(small)
            if near.children:
                node.children[node.children.index(near)] = self.build(near.path, near.instances + small.instances)
            else:
                near.instances += small.instances

    def distance(self, i: int, j: int) -> float:
        """Closest-point distance between instances i and j."""
        if j not in self._trees:
            self._trees[j] = cKDTree(self.points[self.members[j]])
        return float(self._trees[j].query(self.points[self.members[i]])[0].min())

    def centre(self, node: _Node) -> np.ndarray:
        idx = np.concatenate([self.members[i] for i in node.instances])
        p = self.points[idx]
        return (p.min(axis=0) + p.max(axis=0)) / 2


def _fit_boxes(node: _Node, points, members, upright: bool) -> None:
    if not node.children:
        node.box = fit_obb(points[np.concatenate([members[i] for i in node.instances])], upright)
        return
    for child in node.children:
        _fit_boxes(child, points, members, upright)
    node.box = fit_obb(box_corners(np.stack([c.box for c in node.children])).reshape(-1, 3), upright)


def _to_part(node: _Node) -> Part:
    return Part(node.path.rsplit("/", 1)[-1], node.box, [_to_part(c) for c in node.children])


def _preorder(node: _Node):
    stack = [node]
    while stack:
        n = stack.pop()
        yield n
        stack.extend(reversed(n.children))
