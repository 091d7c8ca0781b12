"""The PartNet chair -> synthetic leaf label table."""
import os

import numpy as np
import pytest

from segmentation.clouds import leaf_classes
from segmentation.partnet_labels import PARTNET_CHAIR_TO_SYNTHETIC, partnet_to_classes, read_partnet_semantics
from structedit.taxonomy import load_taxonomy


def test_table_covers_every_partnet_chair_leaf_and_targets_synthetic_leaves():
    partnet = load_taxonomy("partnet_chair")
    synthetic = load_taxonomy("synthetic")
    leaves = {p for p in partnet.paths if partnet.is_leaf(p)}
    assert leaves <= set(PARTNET_CHAIR_TO_SYNTHETIC)
    assert all(t is None or synthetic.is_leaf(t) for t in PARTNET_CHAIR_TO_SYNTHETIC.values())


def test_example_labels_map(shared_dir):
    folder = os.path.join(shared_dir, "data", "real", "structurenet_example")
    semantics = read_partnet_semantics(os.path.join(folder, "semantics.txt"))
    labels = np.loadtxt(os.path.join(folder, "example_pc-sem.label"), dtype=np.int64)
    classes = leaf_classes(load_taxonomy("synthetic"))
    mapped = partnet_to_classes(labels, semantics, classes)
    names = {classes[c - 1].rsplit("/", 1)[-1]: int((mapped == c).sum()) for c in np.unique(mapped)}
    assert names == {"back_surface_horizontal_bar": 3000, "back_frame_vertical_bar": 2000, "bar_stretcher": 4000,
                     "leg": 4000, "chair_seat": 5000}
    with pytest.raises(ValueError, match="not leaf labels"):
        partnet_to_classes(np.array([1]), semantics, classes)  # id 1 is the root "chair"
