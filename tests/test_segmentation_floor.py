"""A floor under a scanned shape is found and left out; a shape's own bottom (a cabinet's bottom
panel, a disc base, the feet of legs) never is; the pipeline and ``structedit segment`` leave it out."""
import numpy as np
import pytest

from segmentation.floor import floor_mask
from structedit.box import sample_box_surfaces

from pipeline_fixtures import DeltaEditor, OracleSegmenter, chair, identity_delta, labelled_cloud, table, tiny_segmenter


def floor_disc(points: np.ndarray, n: int, radius: float, seed: int = 0) -> np.ndarray:
    """n points (n, 3) on a disc of ``radius`` under the points' bounding box, with scan noise."""
    rng = np.random.default_rng(seed)
    lo, hi = points.min(axis=0), points.max(axis=0)
    angle, r = rng.uniform(0, 2 * np.pi, n), radius * np.sqrt(rng.random(n))
    y = lo[1] - 0.003 + rng.normal(scale=0.002, size=n)
    return np.stack([(lo[0] + hi[0]) / 2 + r * np.cos(angle), y, (lo[2] + hi[2]) / 2 + r * np.sin(angle)], axis=1)


def test_a_floor_under_a_chair_and_a_table_is_found_and_their_legs_stay():
    for shape in (chair(), table()):
        points, _ = labelled_cloud(shape, 3000, seed=1)
        floor = floor_disc(points, 1500, radius=1.2)
        mask = floor_mask(np.concatenate([points, floor]))
        assert mask[len(points):].mean() > 0.95  # the floor
        assert mask[:len(points)].mean() < 0.02  # the shape: at most the bottom caps of its legs


def test_the_floor_next_to_the_feet_goes_too():
    """A scan's density: without ``flat_floor`` a ring of floor around each leg stayed (1.6% of the floor)."""
    points, _ = labelled_cloud(chair(), 20000, seed=1)
    floor = floor_disc(points, 20000, radius=1.2)
    mask = floor_mask(np.concatenate([points, floor]))
    assert mask[len(points):].mean() > 0.99
    assert mask[:len(points)].mean() < 0.005  # the bottom caps of the legs, in the floor's plane


def test_a_floors_underside_and_a_room_of_stray_points_leave_the_shape_alone():
    """A scan that sees a floor slab's underside too (a dense layer under its top: the points under
    the floor's plane go with it), and stray points over the whole room (a scan's outliers), which
    used to stretch the footprint over the floor and hide it."""
    from segmentation.strays import stray_mask

    points, _ = labelled_cloud(chair(), 4000, seed=1)
    top = floor_disc(points, 12000, radius=1.2)
    underside = floor_disc(points, 6000, radius=1.2, seed=1) - [0, 0.05, 0]
    rng = np.random.default_rng(4)
    lo = points.min(axis=0)
    strays = rng.uniform([-1.2, lo[1] + 0.05, -1.2], [1.2, lo[1] + 1.5, 1.2], size=(60, 3))
    cloud = np.concatenate([points, top, underside, strays])
    mask = floor_mask(cloud)
    assert mask[len(points):len(points) + len(top) + len(underside)].mean() > 0.97
    assert mask[:len(points)].mean() < 0.02
    kept = np.flatnonzero(~mask)
    found = stray_mask(cloud[kept])
    assert not found[kept < len(points)].any()  # none of the chair's own points
    assert found[kept >= len(points) + len(top) + len(underside)].mean() > 0.9  # the room's strays


def test_a_shapes_own_bottom_is_not_a_floor():
    cabinet = np.array([[0, 0, 0, 0.8, 1.0, 0.5, 1, 0, 0, 0],  # a closed box: its bottom panel spans the footprint
                        [0, 0, 0, 0.78, 0.02, 0.48, 1, 0, 0, 0]], dtype=float)  # and a shelf in it
    disc_base = np.array([[0, 0.25, 0, 0.06, 0.5, 0.06, 1, 0, 0, 0], [0, 0.51, 0, 0.7, 0.03, 0.7, 1, 0, 0, 0],
                          [0, 0.01, 0, 0.6, 0.02, 0.6, 1, 0, 0, 0]], dtype=float)  # a table on a wide flat foot
    for boxes in (cabinet, disc_base):
        points, _ = sample_box_surfaces(boxes, 4000, 0)
        assert not floor_mask(points).any()
    points, _ = labelled_cloud(chair(), 3000, seed=2)
    assert not floor_mask(points).any()
    assert not floor_mask(np.zeros((10, 3))).any()  # no height


def test_the_pipeline_leaves_the_floor_out_unless_asked_to_keep_it():
    from pipeline import EditPipeline

    points, _ = labelled_cloud(chair(), 2000, seed=3)
    cloud = np.concatenate([points, floor_disc(points, 1000, radius=1.2, seed=3)])
    segmenter = OracleSegmenter((chair(), points))
    pipe = EditPipeline(segmenter, DeltaEditor(identity_delta(chair())), contact=False)
    with pytest.warns(UserWarning, match="points of a floor under the shape"):
        result = pipe.generate(cloud, n=1)
    assert 950 <= result.source.floor_points <= 1050 and len(result.clouds[0]) == len(cloud) - result.source.floor_points
    kept = EditPipeline(OracleSegmenter((chair(), cloud)), DeltaEditor(identity_delta(chair())), contact=False,
                        keep_floor=True).generate(cloud, n=1)
    assert kept.source.floor_points == 0 and len(kept.clouds[0]) == len(cloud)


def test_structedit_segment_labels_the_floor_minus_one(tmp_path, capsys):
    from segmentation.cli import main
    from segmentation.point_io import read_cloud

    weights = tmp_path / "seg.pt"
    tiny_segmenter().save_pretrained(weights)
    points, _ = labelled_cloud(chair(), 1500, seed=4)
    cloud = np.concatenate([points, floor_disc(points, 800, radius=1.2, seed=4)])
    np.save(tmp_path / "scan.npy", cloud)
    assert main([str(tmp_path / "scan.npy"), "--out", str(tmp_path / "p.json"), "--labels", str(tmp_path / "l.ply"),
                 "--segmenter", str(weights), "--force"]) == 0
    assert "points of a floor under the shape" in capsys.readouterr().err
    part = read_cloud(tmp_path / "l.ply").properties["part"]
    assert (part[1500:] == -1).mean() > 0.95 and (part[:1500] >= 0).mean() > 0.98


def test_a_mesh_on_a_wide_floor_is_sampled_again_so_the_shape_keeps_its_points(tmp_path):
    import trimesh

    from pipeline import EditPipeline
    from structedit.quaternion import quat_to_matrix

    shape = chair()
    meshes = []
    for part in shape.leaves():
        box = trimesh.creation.box(extents=part.box[3:6])
        pose = np.eye(4)
        pose[:3, :3], pose[:3, 3] = quat_to_matrix(part.box[6:10]), part.box[:3]
        meshes.append(box.apply_transform(pose))
    points, _ = labelled_cloud(shape, 2000, seed=3)
    floor = trimesh.creation.box(extents=(3.0, 0.002, 3.0))  # a floor: most of the mesh's area
    floor.apply_translation([0, points[:, 1].min() - 0.001, 0])
    trimesh.util.concatenate(meshes + [floor]).export(tmp_path / "room.obj")
    pipe = EditPipeline(OracleSegmenter((shape, points)), DeltaEditor(identity_delta(shape)), contact=False,
                        mesh_points=2000)
    with pytest.warns(UserWarning, match="sampled again with"):
        result = pipe.generate(tmp_path / "room.obj", n=1)
    assert len(result.source.cloud) >= 1200  # about 2,000 on the chair, not the 250 a single sample leaves it
