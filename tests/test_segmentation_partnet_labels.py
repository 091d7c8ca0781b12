"""The PartNet chair -> synthetic leaf label table."""
from segmentation.clouds import leaf_classes
from segmentation.partnet_labels import PARTNET_CHAIR_TO_SYNTHETIC, partnet_to_classes, read_partnet_semantics
from structedit.taxonomy import load_taxonomy


def test_table_covers_every_partnet_chair_leaf_and_targets_synthetic_leaves():
    partnet = load_taxonomy("partnet_chair")
    synthetic = load_taxonomy("synthetic")
    leaves = {p for p in partnet.paths if partnet.is_leaf(p)}
    assert leaves <= set(PARTNET_CHAIR_TO_SYNTHETIC)
    assert all(t is None or synthetic.is_leaf(t) for t in PARTNET_CHAIR_TO_SYNTHETIC.values())


def test_labels_of_a_written_semantics_file_map(tmp_path):
    """A PartNet ``semantics.txt`` written from the bundled chair hierarchy: ids are line numbers."""
    import numpy as np
    import pytest

    partnet = load_taxonomy("partnet_chair")
    lines = [f"{i} {p} {'leaf' if partnet.is_leaf(p) else 'subcomponents'}" for i, p in enumerate(partnet.paths, 1)]
    (tmp_path / "semantics.txt").write_text("\n".join(lines) + "\n")
    semantics = read_partnet_semantics(tmp_path / "semantics.txt")
    ids = {p: i for i, p in semantics.items()}
    classes = leaf_classes(load_taxonomy("synthetic"))
    labels = np.array([ids["chair/chair_base/regular_leg_base/leg"]] * 3
                      + [ids["chair/chair_seat/seat_surface/seat_single_surface"]] * 2)
    mapped = partnet_to_classes(labels, semantics, classes)
    assert [classes[c - 1].rsplit("/", 1)[-1] for c in mapped] == ["leg"] * 3 + ["chair_seat"] * 2
    with pytest.raises(ValueError, match="not leaf labels"):
        partnet_to_classes(np.array([ids["chair"]]), semantics, classes)
    (tmp_path / "bad.txt").write_text("1 chair\n")
    with pytest.raises(ValueError, match="bad.txt:1"):
        read_partnet_semantics(tmp_path / "bad.txt")
