"""PartNet chairs -> the segmenter's (synthetic) vocabulary: ``coarsen_chair``, the importer's
``--taxonomy synthetic`` and the folder's ``taxonomy.txt``."""
import json

import numpy as np
import pytest
from core_fixtures import _node, partnet_chair_dict
from shapeassembly_fixtures import CHAIR, write_program

from structedit.cli import main
from structedit.datasets import StructureNetDataset
from structedit.partnet_io import shape_from_dict
from structedit.quaternion import quat_to_matrix
from structedit.shape import ShapeError
from structedit.synthetic.bounds import box_corners
from structedit.vocabulary import PARTNET_CHAIR_TO_SYNTHETIC, coarsen_chair


def rich_chair():
    """The test chair with a two-part seat (surface + frame bar), a head rest and a runner."""
    d = partnet_chair_dict()
    back, seat, base = d["children"]
    seat["children"].append(_node("seat_frame", (0.0, -0.2, 0.3), (0.64, 0.05, 0.05), 0.0, [
        _node("seat_frame_bar", (0.0, -0.2, 0.35), (0.64, 0.05, 0.05), 0.0)]))
    base["children"][0]["children"].append(_node("runner", (0.0, -0.8, 0.1), (0.05, 0.04, 0.5), 0.0))
    d["children"].append(_node("chair_head", (0.0, 1.1, -0.15), (0.3, 0.2, 0.1), 0.0, [
        _node("headrest", (0.0, 1.1, -0.15), (0.3, 0.2, 0.1), 0.0)]))
    return shape_from_dict(d, "partnet_chair")


def test_coarsen_maps_leaves_merges_the_seat_and_drops_parts_without_counterpart():
    chair = rich_chair()
    out = coarsen_chair(chair)
    assert out.taxonomy.name == "synthetic"
    leaves = sorted(path for path, part in out.walk() if part.is_leaf)
    assert leaves == sorted(["chair/chair_back/back_surface/back_single_surface", "chair/chair_seat",
                             *["chair/chair_base/leg"] * 4, "chair/chair_base/bar_stretcher"])
    seat_parts = [p.box for path, p in chair.walk() if p.is_leaf and path.startswith("chair/chair_seat")]
    seat = next(p for p in out.root.children if p.label == "chair_seat")
    corners = box_corners(np.stack(seat_parts)).reshape(-1, 3)
    lo, hi = seat.box[:3] - seat.box[3:6] / 2, seat.box[:3] + seat.box[3:6] / 2
    assert np.all(corners >= lo - 1e-9) and np.all(corners <= hi + 1e-9)
    legs = {tuple(np.round(p.box, 9)) for path, p in chair.walk() if path.endswith("/leg")}
    assert legs == {tuple(np.round(p.box, 9)) for path, p in out.walk() if path.endswith("/leg")}
    assert [p.id for _, p in out.walk()] == list(range(out.num_nodes()))


def office_chair():
    """The test chair on a star base: five radial legs (yawed boxes), each with a caster (wheel
    and stem) under its outer end, and a central column: 16 leaves under the star leg set."""
    import math

    d = partnet_chair_dict()
    star = []
    for k in range(5):
        a = 2 * math.pi * k / 5
        out = np.array([math.cos(a), 0.0, math.sin(a)])
        star.append(_node("leg", tuple(0.15 * out + [0, -0.75, 0]), (0.3, 0.05, 0.06), yaw=a))
        star.append(_node("caster", tuple(0.28 * out + [0, -0.83, 0]), (0.06, 0.1, 0.06), yaw=a, children=[
            _node("wheel", tuple(0.28 * out + [0, -0.86, 0]), (0.06, 0.05, 0.03), yaw=a),
            _node("caster_stem", tuple(0.28 * out + [0, -0.8, 0]), (0.02, 0.06, 0.02), yaw=a)]))
    d["children"][2]["children"] = [_node("star_leg_base", (0, -0.6, 0), (0.62, 0.56, 0.6), 0.0, [
        _node("star_leg_set", (0, -0.8, 0), (0.62, 0.12, 0.6), 0.0, star),
        _node("central_support", (0, -0.5, 0), (0.06, 0.5, 0.06), 0.0)])]
    return shape_from_dict(d, "partnet_chair")


def test_an_office_chairs_casters_join_their_legs_so_it_is_not_left_out():
    """Five legs, five wheels, five stems and a column were 16 legs under chair_base, over the 10
    children a node may have: every office chair failed to coarsen."""
    chair = office_chair()
    out = coarsen_chair(chair)
    base = next(p for p in out.root.children if p.label == "chair_base")
    assert [c.label for c in base.children] == ["leg"] * 6
    wheels = [p.box for path, p in chair.walk() if path.endswith("/caster/wheel")]
    for wheel, leg in zip(wheels, [c for c in base.children if c.size[0] > 0.25]):  # the radial legs, in order
        corners = box_corners(wheel[None])[0]
        local = (corners - leg.box[:3]) @ quat_to_matrix(leg.box[6:10])
        assert (np.abs(local) <= leg.box[3:6] / 2 + 1e-9).all()  # its leg's box holds its wheel
    assert [tuple(p.box) for p in chair.parts()] == [tuple(p.box) for p in office_chair().parts()]  # input unchanged


def test_every_mapped_target_is_a_synthetic_leaf_and_bad_input_is_refused():
    from structedit.taxonomy import load_taxonomy

    synthetic = load_taxonomy("synthetic")
    assert all(t is None or synthetic.is_leaf(t) for t in PARTNET_CHAIR_TO_SYNTHETIC.values())
    d = partnet_chair_dict()
    d["children"] = [_node("chair_head", (0, 1, 0), (0.3, 0.2, 0.1), 0.0, [_node("headrest", (0, 1, 0), (0.3, 0.2, 0.1))])]
    with pytest.raises(ShapeError, match="no part of the chair"):
        coarsen_chair(shape_from_dict(d, "partnet_chair"))


def test_import_with_the_synthetic_taxonomy_writes_a_folder_read_as_synthetic(tmp_path):
    src = tmp_path / "programs"
    for k in range(3):
        write_program(src, str(10 + k), CHAIR.replace("Cuboid(1.0, 2.0, 1.0, True)", f"Cuboid(1.0, {2 + k / 10}, 1.0, True)"))
    for taxonomy in ("partnet", "synthetic"):
        out = tmp_path / taxonomy
        assert main(["import-shapeassembly", str(src), "--category", "chair", "--out", str(out),
                     "--test-fraction", "0", "--taxonomy", taxonomy, "--quiet"]) == 0
    assert (tmp_path / "synthetic" / "chair_hier" / "taxonomy.txt").read_text().strip() == "synthetic"
    assert not (tmp_path / "partnet" / "chair_hier" / "taxonomy.txt").exists()
    fine = StructureNetDataset(tmp_path / "partnet", "train")
    coarse = StructureNetDataset(tmp_path / "synthetic", "train")
    assert (fine.taxonomy.name, coarse.taxonomy.name) == ("partnet_chair", "synthetic")
    for i in fine.ids():
        written = json.loads(coarse.path("chair", i).read_text())
        assert written["label"] == "chair"
        assert coarsen_chair(fine.load("chair", i)).num_nodes() == coarse.load("chair", i).num_nodes()


def test_the_synthetic_taxonomy_is_only_for_chairs(tmp_path, capsys):
    from structedit.cli_util import run_cli

    write_program(tmp_path / "p", "1", CHAIR)
    code = run_cli("structedit", main, ["import-shapeassembly", str(tmp_path / "p"), "--category", "table",
                                        "--out", str(tmp_path / "o"), "--taxonomy", "synthetic"])
    assert code == 2 and "not available for table" in capsys.readouterr().err


def test_a_partnet_chair_given_to_a_model_of_the_synthetic_vocabulary_is_told_to_coarsen_it():
    from structedit.errors import InputError
    from structedit.taxonomy import check_vocabulary, load_taxonomy

    with pytest.raises(InputError, match=r"or coarsen the chair first \(structedit.vocabulary.coarsen_chair\)"):
        check_vocabulary([rich_chair()], load_taxonomy("synthetic"))
    check_vocabulary([coarsen_chair(rich_chair())], load_taxonomy("synthetic"))
