"""``structedit synth --family furniture``: the StructureNet folder, its labels, points, boxes,
reproducibility, variety and errors; and the mesh primitives' boxes."""
import atexit
import functools
import itertools
import shutil
import tempfile
from pathlib import Path

import numpy as np
import pytest

from structedit.cli import main as structedit_main
from structedit.datasets import StructureNetDataset
from structedit.quaternion import quat_to_matrix
from structedit.synthetic.furniture import CATEGORIES
from structedit.synthetic.furniture import meshes as m
from structedit.synthetic.furniture.assembly import assemble
from structedit.taxonomy import load_taxonomy

TINY = 6
FOLDERS = {"chair": "chair", "table": "table", "storage": "storagefurniture"}
ROOTS = {"chair": "chair", "table": "table", "storage": "storage_furniture"}
MARGIN = 1e-5  # points may leave their node's box by rounding only


@functools.lru_cache(maxsize=None)
def tiny_set(seed: int = 3, workers: int = 1) -> Path:
    """A furniture folder of ``TINY`` shapes per category, written once per test session."""
    tmp = Path(tempfile.mkdtemp(prefix="furniture_"))
    atexit.register(shutil.rmtree, tmp, ignore_errors=True)
    out = tmp / "set"
    code = structedit_main(["synth", "--family", "furniture", "--out", str(out), "--sources", str(TINY),
                            "--seed", str(seed), "--workers", str(workers), "--quiet"])
    assert code == 0
    return out


def local_coordinates(points: np.ndarray, box: np.ndarray) -> np.ndarray:
    """(N, 3) points in the box's own frame, centred on it."""
    axes = quat_to_matrix(box[6:10] / np.linalg.norm(box[6:10]))
    return (points - box[:3]) @ axes


def test_folder_layout_and_splits():
    root = tiny_set()
    assert sorted(p.name for p in root.iterdir()) == sorted(
        [f"{f}_hier" for f in FOLDERS.values()] + [f"{f}_geo" for f in FOLDERS.values()])
    for folder in FOLDERS.values():
        ids = sorted(p.stem for p in (root / f"{folder}_hier").glob("*.json"))
        assert ids == [f"{i:05d}" for i in range(TINY)]
        train = (root / f"{folder}_hier" / "train.txt").read_text().split()
        test = (root / f"{folder}_hier" / "test.txt").read_text().split()
        assert sorted(train + test) == ids and len(test) == 1  # round(0.15 * 6)
        assert sorted(p.stem for p in (root / f"{folder}_geo").glob("*.npz")) == ids


def test_shapes_load_validate_and_match_their_points():
    root = tiny_set()
    for category, folder in FOLDERS.items():
        for split in ("train", "test"):
            dataset = StructureNetDataset(root, split, categories=[folder])
            assert dataset.taxonomy.name == CATEGORIES[category][1]
            for shape_id, shape in zip(dataset.ids(), dataset.shapes()):
                shape.validate()
                assert shape.root.label == ROOTS[category]
                taxonomy = load_taxonomy(CATEGORIES[category][1])
                assert all(path in taxonomy for path, _ in shape.walk())
                parts = shape.parts()
                assert [p.id for p in parts] == list(range(len(parts)))
                with np.load(root / f"{folder}_geo" / f"{shape_id}.npz") as npz:
                    assert npz.files == ["parts"]
                    points = npz["parts"]
                assert points.shape == (len(parts), 1000, 3) and points.dtype == np.float32
                assert np.linalg.norm(points, axis=2).max() <= 1 + 1e-5  # unit sphere
                for part in parts:
                    local = local_coordinates(points[part.id].astype(np.float64), part.box)
                    assert (np.abs(local) <= part.size / 2 + MARGIN).all(), f"{shape_id} node {part.id}"
                    if part.is_leaf:  # the box is fitted to the part: its points reach across it
                        assert ((local.max(0) - local.min(0)) >= 0.8 * part.size).all()


def test_internal_points_are_the_union_of_their_leaves():
    root = tiny_set()
    shape = StructureNetDataset(root, "all", categories=["table"]).load("table", "00000")
    with np.load(root / "table_geo" / "00000.npz") as npz:
        points = npz["parts"]
    leaves = np.concatenate([points[p.id] for p in shape.leaves()])
    for part in shape.parts():
        if part.children:
            d = np.linalg.norm(points[part.id][:, None] - leaves[None], axis=2).min(1)
            assert d.max() < 0.05  # every internal point lies on some leaf's surface (sampled densely)


def test_parts_are_not_only_boxes():
    """Cylinders, discs and swept tubes put most of their points off their box's faces."""
    root = tiny_set()
    off_box = 0
    for folder in FOLDERS.values():
        dataset = StructureNetDataset(root, "all", categories=[folder])
        for shape_id, shape in zip(dataset.ids(), dataset.shapes()):
            with np.load(root / f"{folder}_geo" / f"{shape_id}.npz") as npz:
                points = npz["parts"]
            for leaf in shape.leaves():
                local = np.abs(local_coordinates(points[leaf.id].astype(np.float64), leaf.box))
                on_face = (np.abs(local - leaf.size / 2) < 1e-3 * max(leaf.size.max(), 1e-3)).any(1).mean()
                off_box += on_face < 0.5
    assert off_box >= 10


def test_same_seed_same_bytes_any_worker_count_and_another_seed_differs():
    a, b, c = tiny_set(3, 1), tiny_set(3, 2), tiny_set(4, 1)
    files = sorted(p.relative_to(a) for p in a.rglob("*") if p.is_file())
    assert files == sorted(p.relative_to(b) for p in b.rglob("*") if p.is_file())
    assert all((a / f).read_bytes() == (b / f).read_bytes() for f in files)
    assert (a / "chair_hier" / "00000.json").read_bytes() != (c / "chair_hier" / "00000.json").read_bytes()


def label_tree(node) -> tuple:
    """A canonical form of a tree's labels (siblings sorted)."""
    return (node.label, tuple(sorted(label_tree(c) for c in node.children)))


def test_label_trees_vary_and_keep_growing():
    for category, (build, taxonomy) in CATEGORIES.items():
        trees = [label_tree(assemble(build(np.random.default_rng([0, 9, i])), taxonomy, "x")[0].root)
                 for i in range(40)]
        few, many = len(set(trees[:10])), len(set(trees))
        assert few >= 5 and many >= few + 10, (category, few, many)


def test_some_chairs_are_stools_on_a_seat_and_base():
    """PartNet's chairs hold backless stools; the furniture world draws them too (``STOOL_SHARE``)."""
    build, taxonomy = CATEGORIES["chair"]
    shapes = [assemble(build(np.random.default_rng([0, 0, i])), taxonomy, "x")[0] for i in range(200)]
    stools = [s for s in shapes if "chair_back" not in [c.label for c in s.root.children]]
    assert 8 <= len(stools) <= 40
    assert all({"chair_base", "chair_seat"} <= {c.label for c in s.root.children} <= {"chair_base", "chair_seat", "footrest"}
               for s in stools)
    tall = [s.root.size[1] > 1.3 * max(s.root.size[0], s.root.size[2]) for s in stools]  # bar stools
    assert 0.15 <= np.mean(tall) <= 0.7


@pytest.mark.parametrize("args, message", [
    (["--sources", "0"], "--sources"),
    (["--workers", "0"], "--workers"),
])
def test_bad_arguments(tmp_path, capsys, args, message):
    code = structedit_main(["synth", "--family", "furniture", "--out", str(tmp_path / "x"), "--quiet", *args])
    err = capsys.readouterr().err
    assert code == 2 and message in err and len(err.strip().splitlines()) == 1
    assert err.startswith("structedit synth: error:") and not (tmp_path / "x").exists()


def test_refuses_a_non_empty_folder(tmp_path, capsys):
    (tmp_path / "keep.txt").write_text("x")
    args = ["synth", "--family", "furniture", "--out", str(tmp_path), "--sources", "1", "--categories", "table",
            "--workers", "1", "--quiet"]
    assert structedit_main(args) == 2
    err = capsys.readouterr().err
    assert "not empty" in err and len(err.strip().splitlines()) == 1
    assert structedit_main(args + ["--overwrite"]) == 0
    assert (tmp_path / "keep.txt").exists() and (tmp_path / "table_hier" / "00000.json").exists()
    assert not (tmp_path / "chair_hier").exists()


@pytest.mark.parametrize("p, q", [((0, 0, 0), (0, 1, 0)), ((0.3, 0, 0), (-0.2, 0, 0)), ((0, 0.1, 0.2), (0.3, 0.5, -0.1))])
@pytest.mark.parametrize("round_, taper", [(False, 1.0), (True, 1.0), (False, 0.5), (True, 0.6)])
def test_bar_runs_between_its_ends_with_a_tight_box(p, q, round_, taper):
    solid = m.bar(p, q, 0.04, round_=round_, taper=taper)
    box = solid.box()
    direction = np.subtract(q, p) / np.linalg.norm(np.subtract(q, p))
    v = solid.vertices()
    assert np.isclose((v @ direction).min(), np.dot(p, direction)) and np.isclose((v @ direction).max(), np.dot(q, direction))
    assert np.isclose(box[3:6].max(), np.linalg.norm(np.subtract(q, p)))  # the box runs along the bar
    assert np.isclose(np.sort(box[3:6])[1], 0.04)  # and is as wide as its wider end
    if np.count_nonzero(direction) == 1:
        assert np.allclose(np.abs(box[6:10]), [1, 0, 0, 0])  # a bar along an axis keeps the world frame


def test_primitive_boxes_enclose_their_meshes():
    solids = [m.rounded_box((0.4, 0.1, 0.3), 0.04), m.disc(0.5, 0.03), m.wheel(0.03, 0.02),
              m.frustum(0.05, 0.02, 0.4, centre=(0, 0.2, 0)),
              m.sweep([(0, 0, 0), (0, 0.2, 0.05), (0, 0.4, 0.2)], m.circle(0.02), hint=(1, 0, 0), rotation=m.rot_y(0.7))]
    expected_sizes = [(0.4, 0.1, 0.3), (1.0, 0.03, 1.0), (0.02, 0.06, 0.06), (0.1, 0.4, 0.1)]
    for solid, size in itertools.zip_longest(solids, expected_sizes):
        box = solid.box()
        local = local_coordinates(solid.vertices(), box)
        assert (np.abs(local) <= box[3:6] / 2 + 1e-9).all()
        if size is not None:
            assert np.allclose(box[3:6], size, atol=1e-3)


def test_an_option_of_the_other_family_is_said_to_be_ignored(tmp_path, capsys):
    args = ["synth", "--family", "furniture", "--out", str(tmp_path / "f"), "--sources", "1", "--categories", "table",
            "--workers", "1", "--quiet", "--tuples", "5"]
    assert structedit_main(args) == 0
    err = capsys.readouterr().err
    assert "--tuples is an option of --family synshapes; ignored" in err and "--categories" not in err
