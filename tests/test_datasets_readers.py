"""``SynthDataset`` and ``StructureNetDataset``: ids, splits, loading, caching, tuples, errors."""
import json
import shutil

import pytest
from core_fixtures import PARTNET_CHAIR
from synthetic_fixtures import TINY_KINDS, TINY_SOURCES, TINY_TUPLES, tiny_dataset

from structedit import save_shape
from structedit.datasets import StructureNetDataset, SynthDataset
from structedit.shape import shapes_equal
from structedit.synthetic import build_shape, source_params



def test_synth_splits_and_ids():
    train = SynthDataset(tiny_dataset(), "train")
    test = SynthDataset(tiny_dataset(), "test", kinds=["stool"])
    assert train.kinds == TINY_KINDS and test.kinds == ("stool",)
    assert train.ids("chair") == [f"{i:05d}" for i in range(3 * 96)]
    assert test.ids() == [f"{i:05d}" for i in range(3 * 96, TINY_SOURCES * 96)]
    assert len(train) == 2 * 3 * 96 and train.entries()[288] == ("stool", "00000")
    assert len(SynthDataset(tiny_dataset(), "all")) == 2 * TINY_SOURCES * 96
    with pytest.raises(ValueError, match="several kinds"):
        train.ids()
    with pytest.raises(ValueError, match="kind 'sofa'"):
        train.ids("sofa")


def test_synth_load_and_cache():
    ds = SynthDataset(tiny_dataset(), "test", kinds=["chair"])
    shape = ds.load("chair", "00300")
    assert ds.load("chair", "00300") is shape
    assert shape.taxonomy is ds.taxonomy and ds.taxonomy.name == "synthetic"
    assert shapes_equal(shape.root, build_shape("chair", source_params(0, "chair", 3), 12).root, 1e-9)
    assert ds.load("chair", "00005") is not None  # a train id loads from a test reader
    shapes = ds.shapes("chair")
    assert len(shapes) == 2 * 96 and shapes[12] is shape


def test_synth_variant_structure():
    ds = SynthDataset(tiny_dataset(), "train")
    assert ds.source("00300") == 3 and ds.variant("00300") == 12
    assert ds.sub_indices("00300") == {"back": 0, "leg": 1, "stretcher": 0, "arm": 0}
    assert ds.block("stool", 2) == [f"{i:05d}" for i in range(192, 288)]
    assert ds.first_identical("stool", "00107") == "00105" and ds.first_identical("chair", "00107") == "00107"
    assert ds.params("chair", 4) == source_params(0, "chair", 4)


def test_synth_transfer_tuples():
    ds = SynthDataset(tiny_dataset(), "train")
    rows = ds.transfer_tuples("chair->stool")
    assert len(rows) == TINY_TUPLES and all(len(r) == 4 and all(len(i) == 5 for i in r) for r in rows)
    assert ds.column_kinds("chair->stool") == ("chair", "stool")
    a, b, c, d = rows[0]
    assert ds.load("chair", a).root.label == ds.load("stool", d).root.label == "chair"
    with pytest.raises(ValueError, match="chair->sofa"):
        ds.transfer_tuples("chair->sofa")


def test_synth_errors(tmp_path):
    with pytest.raises(FileNotFoundError, match="no index.json"):
        SynthDataset(tmp_path)
    with pytest.raises(ValueError, match="split"):
        SynthDataset(tiny_dataset(), "val")
    with pytest.raises(ValueError, match="holds no sofa"):
        SynthDataset(tiny_dataset(), kinds=["sofa"])
    (tmp_path / "index.json").write_text("{")
    with pytest.raises(ValueError, match="malformed"):
        SynthDataset(tmp_path)
    (tmp_path / "index.json").write_text(json.dumps({"format": "other"}))
    with pytest.raises(ValueError, match="index"):
        SynthDataset(tmp_path)


@pytest.fixture
def structurenet_folder(tmp_path):
    """synchair_hier/ with 3 synthetic chairs (under PartNet-like names) and StructureNet split lists."""
    hier = tmp_path / "synchair_hier"
    hier.mkdir()
    params = source_params(0, "chair", 0)
    for anno, v in (("172", 0), ("2243", 40), ("40123", 95)):
        save_shape(build_shape("chair", params, v), hier / f"{anno}.json")
    (hier / "train_no_other_less_than_10_parts.txt").write_text("172\n2243\n")
    (hier / "train.txt").write_text("172\n2243\n40123\n")
    (hier / "test.txt").write_text("40123.json\n\n")
    return tmp_path


def test_structurenet_splits(structurenet_folder):
    ds = StructureNetDataset(structurenet_folder, "train")
    assert ds.kinds == ("synchair",) and ds.ids() == ["172", "2243"]  # the filtered list comes first
    assert StructureNetDataset(structurenet_folder, "test").ids("synchair") == ["40123"]
    assert StructureNetDataset(structurenet_folder / "synchair_hier", "all").ids() == ["172", "2243", "40123"]
    listed = structurenet_folder / "synchair_hier" / "train.txt"
    assert StructureNetDataset(structurenet_folder, str(listed)).ids() == ["172", "2243", "40123"]


def test_a_shape_listed_twice_is_read_once_with_a_warning(structurenet_folder):
    (structurenet_folder / "synchair_hier" / "test.txt").write_text("40123\n172\n40123.json\n")
    with pytest.warns(UserWarning, match="names 1 shapes twice or more"):
        assert StructureNetDataset(structurenet_folder, "test").ids() == ["40123", "172"]


def test_structurenet_load(structurenet_folder):
    ds = StructureNetDataset(structurenet_folder, "train")
    assert ds.taxonomy.name == "synthetic"  # an unknown category: guessed from its first shape
    shapes = ds.shapes()
    assert len(shapes) == len(ds) == 2 and ds.load("synchair", "172") is shapes[0]
    assert all(s.taxonomy is ds.taxonomy for s in shapes)
    assert shapes_equal(shapes[1].root, build_shape("chair", source_params(0, "chair", 0), 40).root, 1e-9)
    wrong = StructureNetDataset(structurenet_folder, "train", taxonomy="partnet_chair")
    with pytest.raises(ValueError, match="172.json: node chair/chair_base/leg"):
        wrong.load("synchair", "172")


def test_structurenet_reads_the_released_format(tmp_path):
    (tmp_path / "chair_hier").mkdir()
    shutil.copy(PARTNET_CHAIR, tmp_path / "chair_hier" / "1.json")
    ds = StructureNetDataset(tmp_path, "all")
    shape = ds.load("chair", "1")
    assert ds.taxonomy.name == "partnet_chair" and shape.num_nodes() > 10


def test_structurenet_errors(structurenet_folder):
    (structurenet_folder / "empty").mkdir()
    with pytest.raises(ValueError, match="_hier"):
        StructureNetDataset(structurenet_folder / "empty")
    with pytest.raises(FileNotFoundError, match="no split list"):
        StructureNetDataset(structurenet_folder, "val")
    with pytest.raises(ValueError, match="no table_hier"):
        StructureNetDataset(structurenet_folder, "train", categories=["table"])
    (structurenet_folder / "synchair_hier" / "test.txt").write_text("999\n")
    with pytest.raises(FileNotFoundError, match="999.json"):
        StructureNetDataset(structurenet_folder, "test")
    with pytest.raises(FileNotFoundError, match="no such folder"):
        StructureNetDataset(structurenet_folder / "missing")


def test_a_folder_of_categories_in_different_vocabularies_says_to_name_one(tmp_path):
    for category in ("chair", "table"):
        (tmp_path / f"{category}_hier").mkdir()
        (tmp_path / f"{category}_hier" / "train.txt").write_text("1\n")
    shutil.copy(PARTNET_CHAIR, tmp_path / "chair_hier" / "1.json")
    shutil.copy(PARTNET_CHAIR, tmp_path / "table_hier" / "1.json")
    with pytest.raises(ValueError, match=r"holds chair_hier, table_hier, each in its own vocabulary: .*chair_hier"):
        StructureNetDataset(tmp_path, "train")
    assert StructureNetDataset(tmp_path, "train", categories=["chair"]).taxonomy.name == "partnet_chair"
