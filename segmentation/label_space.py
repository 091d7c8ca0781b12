"""The segmenter's classes: the leaf labels of one taxonomy per category, and the hierarchy rules.

One network can serve several categories (chair, table, storage furniture): its classes are the
leaf label paths of each category's taxonomy, one after the other (class c + 1 is ``classes[c]``,
0 = other). A path's first component names its category (``table/regular_table/...``), so the
classes of the taxonomies never clash. A cloud's category is the one whose classes hold most of its
semantic probability (``category_of``); its hierarchy is then built in that category's taxonomy.

The hierarchy rules of ``hierarchy.shape_from_instances`` come from training data
(``rules_from_shapes``), not from a grammar: an intermediate label is *repeated* when at least
``REPEATED_SHARE`` of the parents that have it have it more than once (chair arms, drawers, cabinet
doors), and a leaf label is *unique* when at most ``UNIQUE_SHARE`` of its parents have it more than once
(the seat surface, a table's top board): the instances of a unique label under one parent merge into
one leaf. The synthetic chair/sofa/stool family keeps its own rules (``SYNTHETIC``), which these
thresholds also recover from its data. A category is *wide* when at least ``WIDE_SHARE`` of its
training shapes are wider than deep: the yaw search then turns an oblong cloud of it long side to
the front (``PartSegmenter.find_yaw``).
"""
from __future__ import annotations

import sys
from collections import Counter
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path
from typing import Iterable

import numpy as np

from structedit.errors import InputError
from structedit.shape import Shape
from structedit.taxonomy import Taxonomy, load_taxonomy

from .clouds import leaf_classes

REPEATED_SHARE = 0.2
UNIQUE_SHARE = 0.05
WIDE_SHARE = 0.8


@dataclass(frozen=True)
class LabelSpace:
    """taxonomies: one per category, in class order; repeated: intermediate label paths that occur
    several times under one parent; unique: leaf label paths that occur once under a parent; wide:
    the categories whose front is their long side (``wide_categories``; the yaw search uses it)."""

    taxonomies: tuple[Taxonomy, ...]
    repeated: frozenset[str]
    unique: frozenset[str]
    wide: frozenset[str] = frozenset()  # categories whose shapes are mostly wider (x) than deep (z)

    def __post_init__(self):
        roots = [t.root for t in self.taxonomies]
        if not roots or len(set(roots)) != len(roots):
            raise ValueError(f"a label space needs taxonomies with distinct roots, got {roots}")

    @cached_property
    def classes(self) -> tuple[str, ...]:
        """(C,) leaf label paths of every taxonomy, in order."""
        return tuple(p for t in self.taxonomies for p in leaf_classes(t))

    @cached_property
    def offsets(self) -> tuple[int, ...]:
        """(T + 1,) the first class of each taxonomy, then C."""
        return tuple(np.cumsum([0] + [len(leaf_classes(t)) for t in self.taxonomies]).tolist())

    @property
    def categories(self) -> tuple[str, ...]:
        return tuple(t.root for t in self.taxonomies)

    def taxonomy(self, category: str) -> Taxonomy:
        return self.taxonomies[self.categories.index(category)]

    def class_range(self, category: str) -> slice:
        """The classes of ``category`` (indices into ``classes``)."""
        k = self.categories.index(category)
        return slice(self.offsets[k], self.offsets[k + 1])

    def category_mass(self, semantic_prob: np.ndarray) -> np.ndarray:
        """semantic_prob: (N, C) -> (T,) the mean over the points of each category's classes' probability."""
        return np.array([semantic_prob[:, self.offsets[k]:self.offsets[k + 1]].sum(axis=1).mean()
                         for k in range(len(self.taxonomies))])

    def category_of(self, semantic_prob: np.ndarray) -> str:
        """semantic_prob: (N, C) -> the category whose classes hold the most probability."""
        return self.categories[int(np.argmax(self.category_mass(semantic_prob)))]

    def shape_classes(self, shape: Shape) -> np.ndarray:
        """(L,) class + 1 of each of ``shape.leaves()`` (its taxonomy must be one of this space's)."""
        index = {p: c + 1 for c, p in enumerate(self.classes)}
        return np.array([index[path] for path, part in shape.walk() if part.is_leaf], dtype=np.int64)

    def to_dict(self) -> dict:
        return {"taxonomies": [t.name for t in self.taxonomies], "repeated": sorted(self.repeated),
                "unique": sorted(self.unique), "wide": sorted(self.wide)}

    @classmethod
    def from_dict(cls, data: dict) -> "LabelSpace":
        return cls(tuple(load_taxonomy(n) for n in data["taxonomies"]), frozenset(data["repeated"]),
                   frozenset(data["unique"]), frozenset(data.get("wide", ())))


SYNTHETIC = LabelSpace(
    (load_taxonomy("synthetic"),),
    repeated=frozenset({"chair/chair_arm"}),  # one per side
    unique=frozenset({"chair/chair_seat", "chair/chair_back/back_surface/back_single_surface",
                      "chair/chair_back/back_frame/back_frame_horizontal_bar"}))


class CategoryDatasets:
    """One StructureNet dataset per category (each in its own taxonomy) seen as one: ``kinds`` are
    the category folder names (``chair``, ``table``, ``storagefurniture``), entries (kind, id). Shapes
    with a node of more than 10 children are left out, with a note on stderr
    (``StructureNetDataset.leave_out_over_limit``)."""

    def __init__(self, root: str | Path, split: str):
        from structedit.datasets import StructureNetDataset, structurenet_folders

        self.root = Path(root)
        self.parts = {c: StructureNetDataset(root, split, categories=[c]) for c in structurenet_folders(root)}
        self.kinds = tuple(self.parts)
        for note in (n for d in self.parts.values() for n in d.leave_out_over_limit()):
            print(f"note: {note}", file=sys.stderr)

    def ids(self, kind: str) -> list[str]:
        return self.parts[kind].ids(kind)

    def entries(self) -> list[tuple[str, str]]:
        return [(k, i) for k in self.kinds for i in self.ids(k)]

    def load(self, kind: str, id: str) -> Shape:
        return self.parts[kind].load(kind, id)

    def path(self, kind: str, id: str) -> Path:
        return self.parts[kind].path(kind, id)

    def shapes(self) -> list[Shape]:
        return [s for d in self.parts.values() for s in d.shapes()]

    def label_space(self) -> LabelSpace:
        """The taxonomies of the categories (ordered by root label) and the rules counted on the shapes."""
        taxonomies = sorted({d.taxonomy.root: d.taxonomy for d in self.parts.values()}.items())
        shapes = self.shapes()
        return LabelSpace(tuple(t for _, t in taxonomies), *rules_from_shapes(shapes), wide_categories(shapes))


def load_split(root: str | Path, split: str):
    """A ``structedit synth`` folder's split (``SynthDataset``), PartNet's ``ins_seg_h5`` (``partnet_h5``)
    or a StructureNet folder's (``CategoryDatasets``); InputError when a category's split is empty."""
    from structedit.datasets import SynthDataset, is_synth_folder

    from .partnet_h5 import PartNetH5Dataset, is_partnet_h5

    if is_synth_folder(root):
        dataset = SynthDataset(root, split)
    elif is_partnet_h5(root):
        dataset = PartNetH5Dataset(root, split)
    else:
        dataset = CategoryDatasets(root, split)
    for kind in dataset.kinds:
        if not dataset.ids(kind):
            raise InputError(f"{root}: the {split} split of {kind} is empty")
    return dataset


def label_space_of(dataset) -> LabelSpace:
    """The label space of a ``load_split`` dataset: the synthetic family's, or its categories'."""
    return dataset.label_space() if hasattr(dataset, "label_space") else SYNTHETIC


def wide_categories(shapes: Iterable[Shape]) -> frozenset[str]:
    """The root labels of which at least ``WIDE_SHARE`` of ``shapes`` are wider (x) than deep (z),
    over their leaf boxes' corners: their front is their long side (PartNet's train structures:
    86% of storage furniture, 90% of tables, 40% of chairs)."""
    from structedit.synthetic.bounds import box_corners

    wide, count = Counter(), Counter()
    for shape in shapes:
        extent = np.ptp(box_corners(shape.leaf_boxes()).reshape(-1, 3), axis=0)
        count[shape.root.label] += 1
        wide[shape.root.label] += bool(extent[0] >= extent[2])
    return frozenset(c for c in count if wide[c] >= WIDE_SHARE * count[c])


def rules_from_shapes(shapes: Iterable[Shape]) -> tuple[frozenset[str], frozenset[str]]:
    """(repeated, unique) label paths, counted over the parents of every node of ``shapes``."""
    groups = ((path, [f"{path}/{c.label}" for c in part.children], [f"{path}/{c.label}" for c in part.children
                                                                    if c.is_leaf])
              for shape in shapes for path, part in shape.walk())
    return rules_from_groups(groups)


def rules_from_groups(groups: Iterable[tuple[str, list[str], list[str]]]) -> tuple[frozenset[str], frozenset[str]]:
    """(repeated, unique) from (parent path, its children's full paths, those of them that are leaves)
    per parent node (see the module docstring)."""
    having, several, leaf = Counter(), Counter(), set()
    for _, children, leaves in groups:
        counts = Counter(children)
        having.update(counts.keys())
        several.update(p for p, n in counts.items() if n > 1)
        leaf.update(leaves)
    repeated = frozenset(p for p in having if p not in leaf and several[p] >= REPEATED_SHARE * having[p])
    unique = frozenset(p for p in leaf if several[p] <= UNIQUE_SHARE * having[p])
    return repeated, unique
