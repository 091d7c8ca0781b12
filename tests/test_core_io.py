"""Shapes, PartNet JSON I/O and taxonomies."""
import copy
import json

import numpy as np
import pytest
from core_fixtures import PARTNET_CHAIR, small_chair

from structedit.box import box12_to_box10, box10_to_box12
from structedit.partnet_io import ShapeFileError, load_shape, save_shape, shape_from_dict, shape_to_dict
from structedit.shape import MAX_DEPTH, Part, ShapeError
from structedit.taxonomy import Taxonomy, load_taxonomy


def _nodes(d):
    yield d
    for c in d.get("children", []):
        yield from _nodes(c)


@pytest.fixture
def example_dict():
    return json.loads(PARTNET_CHAIR.read_text())


def test_example_round_trip(tmp_path, example_dict):
    shape = load_shape(PARTNET_CHAIR)
    assert shape.taxonomy.name == "partnet_chair" and shape.num_nodes() == 13
    out = tmp_path / "out.json"
    save_shape(shape, out)
    again = json.loads(out.read_text())
    a, b = list(_nodes(example_dict)), list(_nodes(again))
    assert [n["label"] for n in a] == [n["label"] for n in b]
    assert [n["id"] for n in a] == [n["id"] for n in b]
    np.testing.assert_allclose([n["box"] for n in a], [n["box"] for n in b], atol=1e-6)
    assert again["edges"] == example_dict["edges"]
    assert [("children" in n) for n in a] == [("children" in n) for n in b]


def test_edges_dropped(tmp_path):
    shape = load_shape(PARTNET_CHAIR, keep_edges=False)
    assert all(p.edges is None for p in shape.parts())
    save_shape(shape, tmp_path / "o.json")
    assert all("edges" not in n for n in _nodes(json.loads((tmp_path / "o.json").read_text())))
    kept = load_shape(PARTNET_CHAIR)
    save_shape(kept, tmp_path / "k.json", keep_edges=False)
    assert all("edges" not in n for n in _nodes(json.loads((tmp_path / "k.json").read_text())))


def test_save_does_not_modify_and_load_reads_save(tmp_path):
    shape = small_chair()
    before = shape_to_dict(shape)
    save_shape(shape, tmp_path / "s.json")
    assert shape_to_dict(shape) == before
    from structedit.shape import shapes_equal
    assert shapes_equal(load_shape(tmp_path / "s.json").root, shape.root, 1e-9)


def _write(tmp_path, data, name="bad.json"):
    p = tmp_path / name
    p.write_text(data if isinstance(data, str) else json.dumps(data))
    return p


def _leg(d):
    return d["children"][2]["children"][0]["children"][1]  # chair/chair_base/regular_leg_base/leg


@pytest.mark.parametrize("mutate, message", [
    (lambda d: _leg(d).pop("box"), "chair/chair_base/regular_leg_base/leg (id 0): missing 'box'"),
    (lambda d: _leg(d).pop("label"), "chair/chair_base/regular_leg_base/?: missing or invalid 'label'"),
    (lambda d: _leg(d).__setitem__("box", [1, 2, 3]), "leg (id 0): 'box' must be a list of 12 numbers"),
    (lambda d: _leg(d).__setitem__("box", _leg(d)["box"][:3] + [-0.1] + _leg(d)["box"][4:]),
     "leg (id 0): box has negative size"),
    (lambda d: _leg(d).__setitem__("box", _leg(d)["box"][:6] + [1, 0, 0, 0.5, 0.8, 0]), "far from orthonormal"),
    (lambda d: _leg(d).__setitem__("box", _leg(d)["box"][:6] + [2, 0, 0, 0, 1, 0]), "far from orthonormal"),
    (lambda d: _leg(d).__setitem__("label", "tentacle"),
     "node chair/chair_base/regular_leg_base/tentacle: label is not in any bundled taxonomy"),
    (lambda d: _leg(d).__setitem__("children", [copy.deepcopy(_leg(d)) for _ in range(11)]),
     "leg (id 0): 11 children, at most 10"),
    (lambda d: _leg(d).__setitem__("children", {}), "'children' must be a list"),
    (lambda d: _leg(d).__setitem__("id", "x"), "leg: 'id' must be an integer"),
])
def test_bad_files_name_the_node(tmp_path, example_dict, mutate, message):
    mutate(example_dict)
    with pytest.raises(ShapeFileError) as e:
        load_shape(_write(tmp_path, example_dict))
    text = str(e.value)
    assert message in text and "bad.json" in text and "\n" not in text


def test_nan_and_inf_rejected(tmp_path):
    text = PARTNET_CHAIR.read_text()
    box = json.loads(text)["box"]
    first = json.dumps(box[0])
    for bad in ("NaN", "Infinity", "-Infinity"):
        with pytest.raises(ShapeFileError, match="not a number"):
            load_shape(_write(tmp_path, text.replace(first, bad, 1)))
    with pytest.raises(ShapeFileError, match=r"node chair \(id 0\): box holds NaN or infinite"):
        load_shape(_write(tmp_path, text.replace(first, "1e400", 1)))  # json reads this as inf


def test_malformed_json_and_missing_file(tmp_path):
    with pytest.raises(ShapeFileError, match="malformed JSON at line 1"):
        load_shape(_write(tmp_path, '{"id": 0, "label": '))
    with pytest.raises(ShapeFileError, match="cannot read"):
        load_shape(tmp_path / "missing.json")
    (tmp_path / "binary.json").write_bytes(b"\xff\xfe\x00")
    with pytest.raises(ShapeFileError, match="not a text"):
        load_shape(tmp_path / "binary.json")
    with pytest.raises(ShapeFileError, match="root: not a JSON object|root is not a JSON object"):
        load_shape(_write(tmp_path, "[1, 2]"))


def test_absurd_depth(tmp_path, example_dict):
    node = {"id": 0, "label": "chair_base", "box": example_dict["box"]}
    for _ in range(MAX_DEPTH + 2):
        node = {"id": 0, "label": "chair_base", "box": example_dict["box"], "children": [node]}
    with pytest.raises(ShapeFileError, match=f"deeper than {MAX_DEPTH} levels"):
        load_shape(_write(tmp_path, {**example_dict, "children": [node]}))
    with pytest.raises(ShapeFileError, match="absurdly deep"):
        load_shape(_write(tmp_path, '{"children": ' * 100000 + "1" + "}" * 100000))


def test_small_axis_noise_repaired(tmp_path, example_dict):
    rng = np.random.default_rng(0)
    for n in _nodes(example_dict):
        n["box"] = n["box"][:6] + list(np.asarray(n["box"][6:]) + rng.uniform(-1e-3, 1e-3, 6))
    shape = load_shape(_write(tmp_path, example_dict))
    for part in shape.parts():
        b12 = box10_to_box12(part.box)
        x, y = b12[6:9], b12[9:12]
        assert abs(np.linalg.norm(x) - 1) < 1e-9 and abs(np.linalg.norm(y) - 1) < 1e-9 and abs(x @ y) < 1e-9
        assert abs(np.linalg.norm(part.quat) - 1) < 1e-12 and part.quat[0] >= 0


def test_explicit_taxonomy_and_unknown_label():
    data = shape_to_dict(small_chair())
    assert shape_from_dict(data, "synthetic").taxonomy.name == "synthetic"
    with pytest.raises(ShapeError, match="node chair/chair_base/leg: label is not in taxonomy partnet_chair"):
        shape_from_dict(data, "partnet_chair")


def test_validate_cycle_shared_node_and_limits():
    shape = small_chair()
    shape.root.children[0].children.append(shape.root)
    with pytest.raises(ShapeError, match="cycle or a shared node"):
        shape.validate()
    shape = small_chair()
    base = shape.root.children[2]
    base.children.append(base.children[0])  # one Part object twice
    with pytest.raises(ShapeError, match="cycle or a shared node"):
        shape.validate()
    shape = small_chair()
    shape.root.children[2].children = [Part("leg", shape.root.children[2].children[0].box) for _ in range(11)]
    with pytest.raises(ShapeError, match="chair/chair_base: 11 children"):
        shape.validate()
    shape = small_chair()
    shape.root.children[1].box[3] = -1
    with pytest.raises(ShapeError, match="chair/chair_seat: negative box size"):
        shape.validate()


def test_part_basics():
    shape = small_chair()
    assert shape.num_nodes() == 10 and len(shape.leaves()) == 6 and shape.leaf_boxes().shape == (6, 10)
    paths = [p for p, _ in shape.walk()]
    assert paths[:4] == ["chair", "chair/chair_back", "chair/chair_back/back_surface",
                         "chair/chair_back/back_surface/back_single_surface"]
    copy_ = shape.copy()
    copy_.root.children[0].box[0] = 5
    assert shape.root.children[0].box[0] == 0
    p = Part("leg", [0, 0, 0, 1, 1, 1, -2, 0, 0, 0])  # normalised, canonical sign
    np.testing.assert_allclose(p.quat, [1, 0, 0, 0])


def test_synthetic_taxonomy():
    tax = load_taxonomy("synthetic")
    assert tax.root == "chair" and tax.num_sem == 16
    kids = {tax.paths[i] for i in tax.child_ids("chair/chair_base")}
    assert kids == {"chair/chair_base/bar_stretcher", "chair/chair_base/leg"}
    assert tax.is_leaf("chair/chair_seat") and not tax.is_leaf("chair/chair_back")
    assert tax.child_ids("chair/chair_seat") == ()
    assert tax.id("chair") == 0
    with pytest.raises(KeyError, match="not in taxonomy"):
        tax.id("chair/wheel")
    leaves = [p for p in tax.paths if tax.is_leaf(p)]
    assert all(not tax.child_ids(p) for p in leaves) and len(leaves) == 10


def test_taxonomy_file_errors_and_save(tmp_path):
    (tmp_path / "t.txt").write_text("a subcomponents\na/b leaf\n")
    tax = Taxonomy.from_file(tmp_path / "t.txt")
    tax.save(tmp_path / "u.txt")
    assert Taxonomy.from_file(tmp_path / "u.txt").paths == ("a", "a/b")
    (tmp_path / "bad.txt").write_text("a subcomponents\nx/b leaf\n")
    with pytest.raises(ValueError, match="has no parent"):
        Taxonomy.from_file(tmp_path / "bad.txt")
    with pytest.raises(ValueError, match="unknown taxonomy"):
        load_taxonomy("nope")


def test_box12_batch_matches_single():
    shape = load_shape(PARTNET_CHAIR)
    b12 = np.stack([box10_to_box12(p.box) for p in shape.parts()])
    np.testing.assert_allclose(box12_to_box10(b12), np.stack([p.box for p in shape.parts()]), atol=1e-12)


def test_an_atomic_write_onto_a_folder_names_the_folder(tmp_path):
    from structedit.atomic import atomic_write_text

    with pytest.raises(IsADirectoryError, match=f"cannot write {tmp_path}: it is a folder"):
        atomic_write_text(tmp_path, "x")
    assert list(tmp_path.iterdir()) == []  # no temporary file left beside it
