"""PartNet's instance-segmentation release (``ins_seg_h5``) as a training and test dataset.

A category folder (``ins_seg_h5/Chair``) holds ``<split>-XX.h5`` files (datasets ``pts`` (S, 10000, 3),
normalised, y up, and ``label`` (S, 10000), each point's PartNet leaf-node id) with a ``<split>-XX.json``
beside each: a list of ``{"anno_id", "ins_seg": [{"part_name": full label path, "leaf_id_list": [...]}]}``,
one entry per node at every level of the hierarchy (../shared/reference §C.4). Here each point takes
the entry that holds its leaf id and whose path is a leaf of the category's taxonomy: that entry is
its leaf instance; a point of no such entry is "other". The hierarchy rules (``label_space``) are
counted on the entries' own nesting (a child's leaf ids lie within its parent's), and the shape (a
``Shape`` of boxes) is built from the labelled points by ``hierarchy.shape_from_instances`` with
them, once per shape. ``PartNetH5Dataset`` serves one category folder or a folder of them (``Chair``, ``Table``,
``StorageFurniture``) with the interface of ``label_space.CategoryDatasets``; training and evaluation
take its clouds from the scans' own points (``geo_clouds.dataset_cloud``). Needs ``h5py``
(``pip install h5py``; the ``partnet`` extra).
"""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from structedit.errors import InputError
from structedit.shape import Shape
from structedit.taxonomy import Taxonomy, load_taxonomy

from .label_space import LabelSpace, rules_from_groups, wide_categories

CATEGORY_FOLDERS = {"Chair": "partnet_chair", "Table": "partnet_table", "StorageFurniture": "partnet_storage"}


def is_partnet_h5(root: str | Path) -> bool:
    """Whether ``root`` is an ``ins_seg_h5`` category folder or a folder of them."""
    root = Path(root)
    return any(root.glob("*-*.h5")) or any((root / c).is_dir() and any((root / c).glob("*-*.h5"))
                                          for c in CATEGORY_FOLDERS)


def _h5py():
    try:
        import h5py
    except ImportError:
        raise InputError("reading PartNet's ins_seg_h5 files needs h5py: pip install h5py") from None
    return h5py


def read_h5_split(folder: Path, split: str, taxonomy: Taxonomy):
    """({anno_id: (points (N, 3) float64, instance (N,) int64 (-1 other), leaf label paths)}, the
    parent groups of every shape (``node_groups``)) of a split."""
    h5py = _h5py()
    files = sorted(folder.glob(f"{split}-*.h5"))
    if not files:
        raise InputError(f"{folder}: no {split}-XX.h5 files (PartNet's ins_seg_h5)")
    shapes, groups = {}, []
    for path in files:
        meta_path = path.with_suffix(".json")
        try:
            meta = json.loads(meta_path.read_text())
            with h5py.File(path, "r") as f:
                missing = [key for key in ("pts", "label") if key not in f]
                if missing:
                    raise InputError(f"{path}: not a PartNet ins_seg_h5 file (no {' or '.join(missing)} dataset)")
                pts, labels = np.asarray(f["pts"], dtype=np.float64), np.asarray(f["label"], dtype=np.int64)
        except (OSError, KeyError, json.JSONDecodeError) as e:
            raise InputError(f"{path}: not a PartNet ins_seg_h5 file with its .json ({type(e).__name__})") from None
        if pts.ndim != 3 or pts.shape[2] != 3 or labels.shape != pts.shape[:2] or len(meta) != len(pts):
            raise InputError(f"{path}: pts {pts.shape}, label {labels.shape} and {len(meta)} json records disagree")
        for k, record in enumerate(meta):
            where = f"{path}: shape {record['anno_id']}"
            shapes[str(record["anno_id"])] = _leaf_instances(pts[k], labels[k], record["ins_seg"], taxonomy, where)
            groups += node_groups(record["ins_seg"], taxonomy)
    return shapes, groups


def node_groups(nodes: list[dict], taxonomy: Taxonomy):
    """Yield (parent path, children's paths, leaf children's paths) per internal node of one shape's
    ``ins_seg`` entries: a child is an entry one label deeper whose leaf ids lie within the parent's."""
    by_path: dict[str, list[set]] = {}
    for node in nodes:
        by_path.setdefault(node["part_name"], []).append(set(node["leaf_id_list"]))
    for path, instances in by_path.items():
        if path not in taxonomy or taxonomy.is_leaf(path):
            continue
        children = [p for p in by_path if p.rsplit("/", 1)[0] == path and "/" in p]
        for leaves in instances:
            mine = [p for p in children for ids in by_path[p] if ids <= leaves]
            yield path, mine, [p for p in mine if p in taxonomy and taxonomy.is_leaf(p)]


def _leaf_instances(points, labels, nodes, taxonomy: Taxonomy, where: str):
    """One shape's points, instance per point and leaf paths from its ``ins_seg`` entries; InputError
    (naming ``where``: the file and the anno_id) for points that are not finite or none labelled."""
    if not np.isfinite(points).all():
        raise InputError(f"{where}: its points hold NaN or infinite numbers")
    instance = np.full(len(points), -1, dtype=np.int64)
    paths = []
    for node in nodes:
        path = node["part_name"]
        if path not in taxonomy:
            raise InputError(f"{where}: label {path!r} is not in the {taxonomy.name} taxonomy")
        if taxonomy.is_leaf(path):
            instance[np.isin(labels, node["leaf_id_list"])] = len(paths)
            paths.append(path)
    if (instance < 0).all():
        raise InputError(f"{where}: no point has a label of its ins_seg leaves (leaf_id_list)")
    return points, instance, paths


class PartNetH5Dataset:
    """PartNet ``ins_seg_h5`` category folders as a dataset: kinds are the folders (``Chair``, ...)."""

    def __init__(self, root: str | Path, split: str):
        self.root = Path(root)
        folders = ({self.root.name: self.root} if any(self.root.glob("*-*.h5"))
                   else {c: self.root / c for c in CATEGORY_FOLDERS if (self.root / c).is_dir()})
        unknown = [c for c in folders if c not in CATEGORY_FOLDERS]
        if unknown:
            raise InputError(f"{self.root}: unknown PartNet category {unknown[0]} (known: {', '.join(CATEGORY_FOLDERS)})")
        self.kinds = tuple(folders)
        self.taxonomies = {c: load_taxonomy(CATEGORY_FOLDERS[c]) for c in self.kinds}
        read = {c: read_h5_split(f, split, self.taxonomies[c]) for c, f in folders.items()}
        self._data = {c: shapes for c, (shapes, _) in read.items()}
        self.rules = rules_from_groups(g for _, groups in read.values() for g in groups)  # (repeated, unique)
        self._shapes: dict[tuple[str, str], tuple[Shape, np.ndarray]] = {}

    def ids(self, kind: str) -> list[str]:
        return list(self._data[kind])

    def entries(self) -> list[tuple[str, str]]:
        return [(k, i) for k in self.kinds for i in self.ids(k)]

    def _built(self, kind: str, id: str) -> tuple[Shape, np.ndarray]:
        """(the shape, each point's leaf index) built once from the labelled points."""
        from .hierarchy import shape_from_instances

        if (kind, id) not in self._shapes:
            points, instance, paths = self._data[kind][id]
            shape, point_part = shape_from_instances(points, instance, paths, self.taxonomies[kind], *self.rules,
                                                     name=id)
            leaf_of_part = np.cumsum([p.is_leaf for p in shape.parts()]) - 1
            self._shapes[kind, id] = shape, np.where(point_part >= 0, leaf_of_part[point_part.clip(0)], -1)
        return self._shapes[kind, id]

    def load(self, kind: str, id: str) -> Shape:
        return self._built(kind, id)[0]

    def labelled_points(self, kind: str, id: str) -> tuple[np.ndarray, np.ndarray]:
        """(points (N, 3), leaf (N,): index into ``load(kind, id).leaves()``, -1 for "other")."""
        return self._data[kind][id][0], self._built(kind, id)[1]

    def label_space(self) -> LabelSpace:
        """The categories' taxonomies, ordered by root label, with the rules counted on the entries
        and the wide categories on the shapes."""
        taxonomies = sorted(self.taxonomies.values(), key=lambda t: t.root)
        return LabelSpace(tuple(taxonomies), *self.rules, wide_categories(self.load(*e) for e in self.entries()))
