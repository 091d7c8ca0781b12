"""``--segmenter auto`` of `structedit segment` and `structedit evaluate --task segment`: a table goes
to the furniture segmenter (PartNet's vocabulary), a chair to the chair segmenter; an evaluation takes
the bundled segmenter that knows its folder's labels."""
import json

import numpy as np
import pytest

from structedit.errors import InputError
from structedit.partnet_io import load_shape, save_shape

from pipeline_fixtures import chair, labelled_cloud, table


def test_the_bundled_segmenter_for_a_taxonomy_is_the_one_that_knows_it():
    from segmentation.routing import segmenter_for_taxonomies

    assert segmenter_for_taxonomies({"synthetic"})[0] == "segmenter"
    name, segmenter = segmenter_for_taxonomies({"partnet_table", "partnet_storage"})
    assert name == "furniture_segmenter" and "table" in segmenter.label_space.categories
    with pytest.raises(InputError, match="no bundled segmenter knows"):
        segmenter_for_taxonomies({"synthetic", "partnet_table"})


@pytest.mark.slow
def test_segment_auto_reads_a_table_with_the_furniture_segmenter_and_a_chair_with_the_chair_segmenter(tmp_path,
                                                                                                    capsys):
    from segmentation.cli import main

    for name, shape in (("table", table()), ("chair", chair())):
        points, _ = labelled_cloud(shape, 4000, seed=3)
        np.save(tmp_path / f"{name}.npy", points + np.random.default_rng(3).normal(scale=0.003, size=points.shape))
        assert main([str(tmp_path / f"{name}.npy"), "--out", str(tmp_path / f"{name}.json")]) == 0
    out = capsys.readouterr().out
    assert "a table of" in out and "by furniture_segmenter" in out and "by segmenter" in out
    read_table, read_chair = load_shape(tmp_path / "table.json"), load_shape(tmp_path / "chair.json")
    assert read_table.root.label == "table" and read_table.taxonomy.name == "partnet_table"
    assert [p.label for p in read_table.leaves()].count("leg") >= 3
    assert read_chair.root.label == "chair" and read_chair.taxonomy.name == "synthetic"
    assert main([str(tmp_path / "table.npy"), "--out", str(tmp_path / "named.json"), "--category", "chair"]) == 0
    assert load_shape(tmp_path / "named.json").taxonomy.name == "synthetic"  # named: the chair segmenter's


@pytest.mark.slow
def test_evaluate_auto_takes_the_furniture_segmenter_for_a_partnet_folder(tmp_path):
    from segmentation.evaluate import main

    folder = tmp_path / "data" / "table_hier"
    folder.mkdir(parents=True)
    save_shape(table(), folder / "7.json")
    for split in ("train", "test"):
        (folder / f"{split}.txt").write_text("7\n")
    out = tmp_path / "eval.json"
    assert main(["--data", str(tmp_path / "data"), "--json", str(out), "--limit", "1", "--points", "1024"]) == 0
    result = json.loads(out.read_text())
    assert result["model"] == "furniture_segmenter" and result["table"]["category_accuracy"] == 1.0
    with pytest.raises(InputError, match="--segmenter auto"):
        main(["--data", str(tmp_path / "data"), "--json", str(out), "--limit", "1", "--segmenter", "segmenter"])
