"""A segmenter over several categories: the label space, its data-driven hierarchy rules, training
and evaluation on a StructureNet folder of two categories."""
import json

import numpy as np
import pytest

from segmentation.label_space import SYNTHETIC, LabelSpace, load_split, rules_from_shapes
from structedit.box import sample_box_surfaces
from structedit.partnet_io import save_shape
from structedit.shape import Part, Shape
from structedit.taxonomy import load_taxonomy

from pipeline_fixtures import box, leaf, table


def partnet_chair(arms: int = 0) -> Shape:
    """A PartNet-taxonomy chair: one seat surface on four legs, ``arms`` arms of one bar each."""
    legs = [leaf("leg", (x, -0.35, z), (0.06, 0.5, 0.06)) for x in (-0.25, 0.25) for z in (-0.25, 0.25)]
    seat = box((0, -0.05, 0), (0.6, 0.1, 0.6))
    base = box((0, -0.35, 0), (0.56, 0.5, 0.56))
    children = [Part("chair_seat", seat, [Part("seat_surface", seat, [Part("seat_single_surface", seat)])]),
                Part("chair_base", base, [Part("regular_leg_base", base, legs)])]
    for x in (-0.3, 0.3)[:arms]:
        children.append(Part("chair_arm", box((x, 0.1, 0), (0.04, 0.04, 0.5)),
                             [leaf("arm_horizontal_bar", (x, 0.1, 0), (0.04, 0.04, 0.5))]))
    return Shape(Part("chair", box((0, -0.1, 0), (0.64, 0.6, 0.6)), children), load_taxonomy("partnet_chair"))


def two_categories() -> LabelSpace:
    shapes = [partnet_chair(2), partnet_chair(0), table()]
    return LabelSpace((load_taxonomy("partnet_chair"), load_taxonomy("partnet_table")), *rules_from_shapes(shapes))


def test_the_hierarchy_rules_come_from_the_shapes():
    repeated, unique = rules_from_shapes([partnet_chair(2), partnet_chair(0), table()])
    assert repeated == {"chair/chair_arm"}  # two under one chair
    assert "chair/chair_seat/seat_surface/seat_single_surface" in unique
    assert "table/regular_table/tabletop/tabletop_surface/board" in unique
    assert "chair/chair_base/regular_leg_base/leg" not in unique  # four under one base


def test_the_classes_of_two_taxonomies_follow_each_other_and_round_trip():
    space = two_categories()
    chair_classes = [p for p in space.classes if p.startswith("chair/")]
    assert space.classes[:len(chair_classes)] == tuple(chair_classes) and space.offsets[1] == len(chair_classes)
    assert all(p.startswith("table/") for p in space.classes[space.class_range("table")])
    assert LabelSpace.from_dict(json.loads(json.dumps(space.to_dict()))) == space
    probs = np.zeros((5, len(space.classes)))
    probs[:, space.class_range("table").start] = 1
    assert space.category_of(probs) == "table"
    classes = space.shape_classes(table())
    assert [space.classes[c - 1].rsplit("/", 1)[-1] for c in classes] == ["board"] + ["leg"] * 4
    assert SYNTHETIC.classes == tuple(p for p in load_taxonomy("synthetic").paths
                                      if load_taxonomy("synthetic").is_leaf(p))


def test_a_segmenter_of_two_categories_builds_the_hierarchy_in_one_of_them(tmp_path):
    from segmentation import PartSegmenter
    from segmentation.network import PartSegNet
    from segmentation.train import tiny_config

    space = two_categories()
    segmenter = PartSegmenter(PartSegNet(tiny_config(num_classes=len(space.classes), n_points=256)), space)
    points = np.random.default_rng(0).normal(size=(600, 3))
    result = segmenter.segment(points)
    category = result.shape.root.label
    assert result.shape.taxonomy == space.taxonomy(category)
    outside = np.ones(len(space.classes), dtype=bool)
    outside[space.class_range(category)] = False
    assert np.all(result.semantic_prob[:, outside] == 0)
    segmenter.save_pretrained(tmp_path / "seg.pt")
    assert PartSegmenter.from_pretrained(tmp_path / "seg.pt").label_space == space
    with pytest.raises(ValueError, match="leaf labels"):
        PartSegmenter(PartSegNet(tiny_config(n_points=256)), space)  # 10 classes, not the space's


def write_folder(root):
    """A StructureNet folder of chairs and tables with train and test lists."""
    shapes = {"chair": [partnet_chair(a) for a in (0, 2, 2, 0)], "table": [table()] * 4}
    for category, members in shapes.items():
        folder = root / f"{category}_hier"
        folder.mkdir(parents=True)
        for i, shape in enumerate(members):
            save_shape(shape, folder / f"{i}.json")
        (folder / "train.txt").write_text("0\n1\n2\n")
        (folder / "test.txt").write_text("3\n")
    return root


@pytest.mark.slow
def test_training_and_evaluation_on_a_structurenet_folder_of_two_categories(tmp_path):
    from segmentation import PartSegmenter
    from segmentation.evaluate import main as evaluate
    from segmentation.train import main as train

    data = write_folder(tmp_path / "data")
    assert load_split(data, "train").kinds == ("chair", "table")
    run = tmp_path / "run"
    assert train(["--data", str(data), "--out", str(run), "--steps", "2", "--batch", "2", "--points", "256",
                  "--tiny"]) == 0
    segmenter = PartSegmenter.from_pretrained(run / "segmenter.pt")
    assert segmenter.label_space.categories == ("chair", "table")
    assert segmenter.label_space.repeated == {"chair/chair_arm"}
    out = tmp_path / "eval.json"
    assert evaluate(["--data", str(data), "--json", str(out), "--segmenter", str(run / "segmenter.pt"),
                     "--points", "256", "--limit", "2"]) == 0
    result = json.loads(out.read_text())
    assert {"chair", "table"} <= set(result) and result["n"] == 2
    assert {"miou", "map", "category_accuracy", "geo", "st"} <= set(result["table"])
    from segmentation.calibrate import main as calibrate

    assert calibrate(["--data", str(data), "--model", str(run / "segmenter.pt"), "--out", str(tmp_path / "cal.pt"),
                      "--clouds", "2", "--points", "256"]) == 0
    calibrated = PartSegmenter.from_pretrained(tmp_path / "cal.pt")
    assert calibrated.label_space == segmenter.label_space and calibrated.class_offsets.shape == (len(segmenter.classes),)


def test_classify_tells_the_category_that_segment_then_keeps():
    from segmentation import PartSegmenter
    from segmentation.network import PartSegNet
    from segmentation.train import tiny_config

    space = two_categories()
    segmenter = PartSegmenter(PartSegNet(tiny_config(num_classes=len(space.classes), n_points=256)), space)
    points = np.random.default_rng(1).normal(size=(500, 3))
    category, yaw = segmenter.classify(points)
    assert category in space.categories and np.isfinite(yaw)
    other = next(c for c in space.categories if c != category)
    assert segmenter.segment(points, yaw=yaw, category=other).shape.root.label == other
    with pytest.raises(Exception, match="knows chair, table, not storage_furniture"):
        segmenter.segment(points, category="storage_furniture")


def test_a_wide_category_is_turned_long_side_to_the_front():
    from dataclasses import replace

    from segmentation import PartSegmenter
    from segmentation.label_space import wide_categories
    from segmentation.network import PartSegNet
    from segmentation.orientation import yaw_matrix
    from segmentation.train import tiny_config

    deep = Shape(Part("chair", box((0, 0, 0), (0.4, 1, 0.9)), [leaf("chair_seat", (0, 0, 0), (0.4, 0.1, 0.9))]))
    assert wide_categories([table(), table(), deep]) == {"table"}
    space = replace(two_categories(), wide=frozenset({"table"}))
    segmenter = PartSegmenter(PartSegNet(tiny_config(num_classes=len(space.classes), n_points=256)), space)
    points, _ = sample_box_surfaces(np.array([[0, 0, 0, 0.5, 0.4, 1.2, 1, 0, 0, 0]]), 800, 0)  # long along z
    yaw, scores = segmenter.find_yaw(points, category="table")
    extent = np.ptp(points @ yaw_matrix(yaw).T, axis=0)
    assert extent[0] > extent[2] and np.isnan(scores).sum() == 2  # one pair scored
    assert LabelSpace.from_dict(space.to_dict()).wide == {"table"}
