"""Checks of third-party file formats: the released StructureNet/PartNet files in ../shared/data/real.

The only tests that read outside the repository (marked ``thirdparty``); they skip, as two tests,
when that folder is not beside the checkout. Every other test writes its own fixtures.
"""
import json
import shutil

import numpy as np
import pytest

from segmentation.clouds import leaf_classes
from segmentation.partnet_labels import partnet_to_classes, read_partnet_semantics
from structedit import compute_delta, load_shape, save_shape
from structedit.datasets import StructureNetDataset
from structedit.taxonomy import Taxonomy, load_taxonomy

pytestmark = pytest.mark.thirdparty


def _nodes(d):
    yield d
    for c in d.get("children", []):
        yield from _nodes(c)


def test_released_structurenet_files_read(real_data_dir, tmp_path):
    """example_boxshape.json (hierarchy JSON with edges) round-trips, reads as a StructureNet folder,
    and the example cloud's PartNet labels map to the synthetic classes."""
    folder = real_data_dir / "structurenet_example"
    example = folder / "example_boxshape.json"
    shape = load_shape(example)
    assert shape.taxonomy.name == "partnet_chair" and shape.num_nodes() == 13
    assert compute_delta(shape, shape.copy()).is_identity()
    save_shape(shape, tmp_path / "out.json")
    a, b = list(_nodes(json.loads(example.read_text()))), list(_nodes(json.loads((tmp_path / "out.json").read_text())))
    assert [n["label"] for n in a] == [n["label"] for n in b] and [n["id"] for n in a] == [n["id"] for n in b]
    np.testing.assert_allclose([n["box"] for n in a], [n["box"] for n in b], atol=1e-6)
    assert [n.get("edges") for n in a] == [n.get("edges") for n in b]
    (tmp_path / "chair_hier").mkdir()
    shutil.copy(example, tmp_path / "chair_hier" / "1.json")
    assert StructureNetDataset(tmp_path, "all").load("chair", "1").num_nodes() == 13

    semantics = read_partnet_semantics(folder / "semantics.txt")
    labels = np.loadtxt(folder / "example_pc-sem.label", dtype=np.int64)
    classes = leaf_classes(load_taxonomy("synthetic"))
    mapped = partnet_to_classes(labels, semantics, classes)
    names = {classes[c - 1].rsplit("/", 1)[-1]: int((mapped == c).sum()) for c in np.unique(mapped)}
    assert names == {"back_surface_horizontal_bar": 3000, "back_frame_vertical_bar": 2000, "bar_stretcher": 4000,
                     "leg": 4000, "chair_seat": 5000}


def test_partnet_label_hierarchies_equal_the_bundled_taxonomies(real_data_dir):
    lists = real_data_dir / "partnet_label_hierarchies"
    pairs = (("partnet_chair", "Chair"), ("partnet_table", "Table"), ("partnet_storage", "StorageFurniture"))
    for ours, theirs in pairs:
        bundled = load_taxonomy(ours)
        published = Taxonomy.from_file(lists / f"{theirs}.txt")
        assert bundled.paths == published.paths and bundled.kinds == published.kinds, ours
        lines = (lists / f"{theirs}.txt").read_text().split("\n")
        assert bundled.num_sem == len([ln for ln in lines if ln.strip()]), ours
