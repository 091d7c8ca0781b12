"""Back-projection: points follow their part's box map exactly; deleted parts vanish; added parts
are sampled at the input's density."""
import math

import numpy as np

from pipeline.backproject import (PartDonor, _thinned, apply_delta_tracked, backproject, box_maps, match_nodes,
                                  nearest_leaf, point_spacing, surface_density)
from segmentation.point_io import PointCloud
from structedit.box import box_surface_area
from structedit.delta import DELETE, apply_delta, compute_delta
from structedit.distances import shape_points
from structedit.shape import shapes_equal

from pipeline_fixtures import chair, identity_delta, labelled_cloud, leaf

LEG = 3  # pre-order index of the first leg
SEAT = 1
BACK = 7


def edit(shape, delta, n=3000, normals=None, **options):
    points, part = labelled_cloud(shape, n)
    cloud = PointCloud(points, normals if normals is not None else None)
    edited, node_map = apply_delta_tracked(shape, delta)
    out, summary = backproject(cloud, part, shape, edited, node_map, **options)
    return cloud, part, edited, out, summary


def test_translated_part_moves_its_points_by_t():
    shape = chair()
    delta = identity_delta(shape)
    t = np.array([0.1, -0.02, 0.05])
    delta.box_deltas[LEG, :3] = t
    cloud, part, edited, out, summary = edit(shape, delta)
    assert len(out) == len(cloud) and not out.properties["is_new"].any()
    moved = part == LEG
    np.testing.assert_allclose(out.points[moved], cloud.points[moved] + t, atol=1e-12)
    np.testing.assert_allclose(out.points[~moved], cloud.points[~moved], atol=1e-12)
    assert (summary.parts_moved, summary.parts_scaled, summary.points_moved) == (1, 0, moved.sum())
    assert summary.parts_kept == len(shape.leaves()) and summary.parts_deleted == 0


def test_scaled_by_two_along_x_and_normals_by_inverse_transpose():
    shape = chair()
    delta = identity_delta(shape)
    delta.box_deltas[SEAT, 3] = shape.parts()[SEAT].size[0]  # size x doubles
    n = 3000
    normals = np.tile([1.0, 1.0, 0.0], (n, 1)) / math.sqrt(2)
    cloud, part, edited, out, summary = edit(shape, delta, n, normals, resample=False)
    seat = part == SEAT
    centre = shape.parts()[SEAT].center
    np.testing.assert_allclose(out.points[seat], centre + (cloud.points[seat] - centre) * [2, 1, 1], atol=1e-12)
    np.testing.assert_allclose(out.normals[seat], np.tile([0.5, 1.0, 0.0], (seat.sum(), 1)) / math.sqrt(1.25), atol=1e-12)
    np.testing.assert_allclose(out.normals[~seat], normals[~seat], atol=1e-12)
    assert (summary.parts_scaled, summary.parts_moved) == (1, 0)


def test_rotated_part_rotates_points_and_normals_about_its_centre():
    shape = chair()
    delta = identity_delta(shape)
    delta.box_deltas[LEG, 6:] = [math.cos(math.pi / 4), 0, math.sin(math.pi / 4), 0]  # 90 degrees about y
    n = 3000
    normals = np.tile([1.0, 0.0, 0.0], (n, 1))
    cloud, part, edited, out, summary = edit(shape, delta, n, normals)
    leg = part == LEG
    c = shape.parts()[LEG].center
    local = cloud.points[leg] - c
    expect = np.stack([local[:, 2], local[:, 1], -local[:, 0]], axis=1) + c
    np.testing.assert_allclose(out.points[leg], expect, atol=1e-12)
    np.testing.assert_allclose(out.normals[leg], np.tile([0, 0, -1.0], (leg.sum(), 1)), atol=1e-12)
    assert summary.parts_moved == 1


def test_deleted_part_points_are_gone():
    shape = chair()
    delta = identity_delta(shape)
    delta.types[BACK:] = DELETE  # the back and its subtree
    cloud, part, edited, out, summary = edit(shape, delta)
    assert len(out) == (part != 9).sum() and summary.points_deleted == (part == 9).sum()
    np.testing.assert_array_equal(out.points, cloud.points[part != 9])
    assert (summary.parts_deleted, summary.parts_added, summary.points_added) == (1, 0, 0)


def test_a_cloud_written_twice_keeps_its_spacing_and_its_added_points():
    shape = chair()
    delta = identity_delta(shape)
    delta.added.append((2, leaf("bar_stretcher", (0, -0.4, 0), (0.5, 0.04, 0.04))))
    points, part = labelled_cloud(shape, 3000)
    assert point_spacing(np.concatenate([points, points])) == point_spacing(points) > 0
    edited, node_map = apply_delta_tracked(shape, delta)
    counts = [backproject(PointCloud(p), q, shape, edited, node_map)[1].points_added
              for p, q in ((points, part), (np.concatenate([points, points]), np.concatenate([part, part])))]
    assert counts[0] == counts[1] > 0


def test_added_part_gets_area_times_density_points_on_its_box():
    shape = chair()
    delta = identity_delta(shape)
    bar = leaf("bar_stretcher", (0, -0.4, 0), (0.5, 0.04, 0.04))
    delta.added.append((2, bar))
    n = 4000
    cloud, part, edited, out, summary = edit(shape, delta, n, np.tile([0, 1.0, 0], (n, 1)))
    density = surface_density(cloud.points)
    new = out.properties["is_new"] == 1
    assert new.sum() == round(box_surface_area(bar.box[None])[0] * density) == summary.points_added
    assert 0.75 <= point_spacing(out.points[new]) / point_spacing(cloud.points) <= 1.25
    assert summary.parts_added == 1
    bar_index = next(j for j, p in enumerate(edited.parts()) if p.label == "bar_stretcher")
    assert (out.properties["part"][new] == bar_index).all()
    local = np.abs(out.points[new] - bar.center)
    assert (local <= bar.size / 2 + 1e-9).all()
    on_face = np.isclose(local, bar.size / 2).any(axis=1)
    assert on_face.all()
    np.testing.assert_allclose(np.linalg.norm(out.normals[new], axis=1), 1)
    face_axis = np.isclose(local, bar.size / 2).argmax(axis=1)
    assert (np.abs(out.normals[new])[np.arange(new.sum()), face_axis] > 0.999).all()


def test_colours_and_properties_follow_their_points():
    shape = chair()
    delta = identity_delta(shape)
    delta.types[BACK:] = DELETE
    delta.added.append((2, leaf("bar_stretcher", (0, -0.4, 0), (0.5, 0.04, 0.04))))
    points, part = labelled_cloud(shape, 2000)
    colors = np.stack([part * 20, part, part], axis=1).astype(np.uint8)
    cloud = PointCloud(points, colors=colors, properties={"label": part.astype(np.int16)})
    edited, node_map = apply_delta_tracked(shape, delta)
    out, _ = backproject(cloud, part, shape, edited, node_map)
    old = out.properties["is_new"] == 0
    np.testing.assert_array_equal(out.colors[old][:, 1], out.properties["label"][old])
    assert out.properties["label"].dtype == np.int16
    # the sampled bar takes the properties of the kept point nearest its box centre
    kept = out.points[old]
    nearest = out.properties["label"][old][np.linalg.norm(kept - [0, -0.4, 0], axis=1).argmin()]
    assert (out.properties["label"][~old] == nearest).all()


def test_tracked_application_equals_apply_delta_and_restores_ids():
    shape = chair()
    for i, p in enumerate(shape.parts()):
        p.id = 100 + i
    delta = identity_delta(shape)
    delta.types[4] = DELETE
    delta.box_deltas[1, :3] = 0.05
    delta.added.append((0, leaf("chair_arm", (0.3, 0.1, 0), (0.05, 0.2, 0.5))))
    edited, node_map = apply_delta_tracked(shape, delta)
    assert shapes_equal(edited.root, apply_delta(shape, delta).root, atol=1e-12)
    assert 4 not in node_map and len(node_map) == shape.num_nodes() - 1
    for i, j in node_map.items():
        assert edited.parts()[j].id == shape.parts()[i].id and edited.parts()[j].label == shape.parts()[i].label
    assert [p.id for p in shape.parts()] == list(range(100, 110))  # the source is untouched


def test_match_nodes_recovers_the_map_of_a_small_edit():
    shape = chair()
    delta = identity_delta(shape)
    delta.box_deltas[LEG, :3] = [0.02, 0, 0]
    delta.box_deltas[1, 4] = 0.05
    edited, node_map = apply_delta_tracked(shape, delta)
    assert match_nodes(shape, edited) == node_map


def test_box_maps_take_box_corners_to_box_corners():
    rng = np.random.default_rng(1)
    q = rng.normal(size=(5, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    src = np.concatenate([rng.normal(size=(5, 3)), rng.uniform(0.1, 1, (5, 3)), q], axis=1)
    q2 = rng.normal(size=(5, 4))
    q2 /= np.linalg.norm(q2, axis=1, keepdims=True)
    dst = np.concatenate([rng.normal(size=(5, 3)), rng.uniform(0.1, 1, (5, 3)), q2], axis=1)
    a, b, n = box_maps(src, dst)
    from structedit.quaternion import quat_to_matrix
    corner = np.array([0.5, -0.5, 0.5])
    p_src = (quat_to_matrix(src[:, 6:]) @ (corner * src[:, 3:6])[..., None])[..., 0] + src[:, :3]
    p_dst = (quat_to_matrix(dst[:, 6:]) @ (corner * dst[:, 3:6])[..., None])[..., 0] + dst[:, :3]
    np.testing.assert_allclose((a @ p_src[..., None])[..., 0] + b, p_dst, atol=1e-12)
    np.testing.assert_allclose(np.swapaxes(n, 1, 2) @ a, np.tile(np.eye(3), (5, 1, 1)), atol=1e-12)


def test_nearest_leaf_labels_surface_points():
    shape = chair()
    points, part = labelled_cloud(shape, 3000, seed=3)
    assert (nearest_leaf(shape, points) == part).mean() > 0.95


def test_ground_truth_delta_reproduces_the_target_cloud():
    source = chair()
    target = source.copy()
    legs = target.root.children[1].children
    for leg in legs:
        box = leg.box.copy()
        box[4] *= 1.3
        box[1] -= 0.075
        leg.box = box
    target.root.children[1].children.append(leaf("bar_stretcher", (0, -0.45, 0), (0.5, 0.04, 0.04)))
    target.root.children[2].children[0].children[0].box = target.root.children[2].children[0].children[0].box + \
        np.array([0, 0.05, -0.03, 0, 0.1, 0, 0, 0, 0, 0])
    delta = compute_delta(source, target)
    points, part = labelled_cloud(source, 4000)
    edited, node_map = apply_delta_tracked(source, delta)
    out, _ = backproject(PointCloud(points), part, source, edited, node_map)
    import torch
    from structedit.chamfer import chamfer
    t = torch.as_tensor(shape_points(target, 4000, seed=5).copy())
    d_out = float(chamfer(torch.as_tensor(out.points)[None], t[None])[0])
    d_src = float(chamfer(torch.as_tensor(points)[None], t[None])[0])
    floor = float(chamfer(torch.as_tensor(shape_points(target, len(out), seed=6).copy())[None], t[None])[0])
    assert d_out < 1.1 * floor < 0.6 * d_src  # as close as two samples of the target itself


def coloured_cloud(shape, n=4000, seed=0):
    """A cloud of ``shape`` whose colour and ``label`` property say the source part of each point."""
    points, part = labelled_cloud(shape, n, seed)
    colors = np.stack([part * 20, part, 255 - part], axis=1).astype(np.uint8)
    return PointCloud(points, colors=colors, properties={"label": part.astype(np.int16)}), part


def test_new_leg_copies_an_old_legs_points_colours_and_properties():
    shape = chair()
    delta = identity_delta(shape)
    delta.added.append((2, leaf("leg", (0, -0.35, 0), (0.06, 0.5, 0.06))))
    cloud, part = coloured_cloud(shape)
    edited, node_map = apply_delta_tracked(shape, delta)
    out, summary = backproject(cloud, part, shape, edited, node_map)
    new = out.properties["is_new"] == 1
    assert summary.parts_added == summary.parts_copied == 1 and summary.points_sampled == 0
    leg_points = (part >= 3) & (part <= 6)
    assert set(out.properties["label"][new].tolist()) <= {3, 4, 5, 6}  # a leg's own property values
    assert set(map(tuple, out.colors[new])) <= set(map(tuple, cloud.colors[leg_points]))
    assert abs(new.sum() - (part == LEG).sum()) <= 0.1 * (part == LEG).sum()  # same box, same density
    local = np.abs(out.points[new] - [0, -0.35, 0])
    assert (local <= np.array([0.03, 0.25, 0.03]) + 1e-9).all()


def test_a_new_leg_whose_box_names_its_long_axis_third_gets_a_legs_points_not_a_squashed_leg():
    """The decoder may name a box's axes in any order: a new leg of sizes (0.06, 0.06, 0.5) whose
    third axis points up is the donor leg's box (0.06, 0.5, 0.06). Its copy has the leg's spacing,
    and the contact step's samples of it (``leaf_samples``) lie on its points; mapped axis by axis,
    the leg's length went onto its thickness and its two small end caps became its long sides."""
    from structedit.contact import part_samples
    from structedit.quaternion import quat_to_matrix
    from pipeline.backproject import leaf_samples

    shape = chair()
    delta = identity_delta(shape)
    up_third = (math.sqrt(0.5), -math.sqrt(0.5), 0.0, 0.0)  # a quarter turn about x: local z -> world y
    delta.added.append((2, leaf("leg", (0, -0.35, 0), (0.06, 0.06, 0.5), up_third)))
    cloud, part = coloured_cloud(shape)
    edited, node_map = apply_delta_tracked(shape, delta)
    out, summary = backproject(cloud, part, shape, edited, node_map)
    new = out.points[out.properties["is_new"] == 1]
    assert summary.parts_copied == 1
    assert abs(len(new) - (part == LEG).sum()) <= 0.1 * (part == LEG).sum()
    assert np.ptp(new[:, 1]) > 0.45 and (np.abs(new - [0, -0.35, 0]) <= [0.03 + 1e-9, 0.25 + 1e-9, 0.03 + 1e-9]).all()
    spacing = point_spacing(cloud.points[part == LEG])
    assert 0.8 < point_spacing(new) / spacing < 1.25  # the leg's spacing: its end caps did not become its sides
    library = [PartDonor(cloud, part, shape)]
    added = next(j for j, p in enumerate(edited.parts()) if p.is_leaf and j not in node_map.values())
    local = leaf_samples(library, [part_samples(shape, cloud.points, part)], edited, node_map)[added]
    box = edited.parts()[added].box
    world = (local * box[3:6]) @ quat_to_matrix(box[6:10]).T + box[:3]
    from scipy.spatial import cKDTree
    assert cKDTree(new).query(world)[0].max() < 3 * spacing  # where the copy's points will be


def test_a_part_copied_from_a_flat_box_of_repeated_points_gets_the_input_density_not_its_area_ratio():
    """A new leg copied from legs whose points all repeat 3 spots in a box flattened to 1e-5: the
    area ratio is about 10^8; at most twice the input's density times the new box's area in points
    (it was hundreds of millions: a wardrobe mesh took 23 GB)."""
    shape = chair()
    points, part = labelled_cloud(shape, 3000)
    flat = shape.copy()
    for leg in range(3, 7):  # every leg: the donor is one of them
        mine = np.flatnonzero(part == leg)
        points[mine] = np.repeat(points[mine[:3]], len(mine) // 3 + 1, axis=0)[:len(mine)]
        flat.parts()[leg].box[3:6] = 1e-5
    delta = identity_delta(flat)
    new_leg = leaf("leg", (0, -0.35, 0), (0.06, 0.5, 0.06))
    delta.added.append((2, new_leg))
    edited, node_map = apply_delta_tracked(flat, delta)
    density = surface_density(points)
    out, summary = backproject(PointCloud(points), part, flat, edited, node_map, density=density, seed=0)
    new = out.properties["is_new"] == 1
    assert summary.parts_copied == 1 and 0 < new.sum() <= 2 * density * box_surface_area(new_leg.box[None])[0] + 1

def test_part_only_the_donor_has_is_copied_from_the_donor():
    shape = chair()
    example = chair()
    example.root.children[1].children.append(leaf("bar_stretcher", (0, -0.4, 0), (0.5, 0.04, 0.04)))
    donor_cloud, donor_part = coloured_cloud(example, 4000, seed=1)
    donor_cloud.colors[:] = [1, 2, 3]
    delta = identity_delta(shape)
    delta.added.append((2, leaf("bar_stretcher", (0, -0.3, 0.1), (0.4, 0.04, 0.04))))
    cloud, part = coloured_cloud(shape)
    edited, node_map = apply_delta_tracked(shape, delta)
    out, summary = backproject(cloud, part, shape, edited, node_map,
                               donors=[PartDonor(donor_cloud, donor_part, example)])
    new = out.properties["is_new"] == 1
    assert summary.parts_copied == 1 and new.any()
    assert (out.colors[new] == [1, 2, 3]).all()
    bar_node = 7  # pre-order index of the bar in the example
    assert (out.properties["label"][new] == bar_node).all()
    assert (np.abs(out.points[new] - [0, -0.3, 0.1]) <= np.array([0.2, 0.02, 0.02]) + 1e-9).all()


def test_part_with_no_model_is_sampled_in_the_colour_of_the_nearest_kept_part():
    shape = chair()
    delta = identity_delta(shape)
    delta.added.append((2, leaf("bar_stretcher", (0.25, -0.4, 0), (0.04, 0.04, 0.4))))  # between two legs
    cloud, part = coloured_cloud(shape)
    edited, node_map = apply_delta_tracked(shape, delta)
    out, summary = backproject(cloud, part, shape, edited, node_map)
    new = out.properties["is_new"] == 1
    assert summary.parts_copied == 0 and summary.points_sampled == new.sum() > 0
    leg_colors = {tuple(np.rint(cloud.colors[part == k].mean(axis=0)).astype(int)) for k in (5, 6)}
    assert {tuple(c) for c in out.colors[new].astype(int)} <= leg_colors
    # its other properties (here the label; an alpha alike) are those of a kept point near it, not 0
    assert set(out.properties["label"][new].tolist()) <= {3, 4, 5, 6} and 0 not in out.properties["label"][new]


def test_scaled_parts_keep_the_input_density_and_spacing():
    shape = chair()
    delta = identity_delta(shape)
    seat_size = shape.parts()[SEAT].size
    delta.box_deltas[SEAT, 3] = seat_size[0]  # twice as wide
    delta.box_deltas[BACK + 2, 4] = -0.5 * shape.parts()[BACK + 2].size[1]  # back half as high
    n = 6000
    cloud, part = coloured_cloud(shape, n)
    edited, node_map = apply_delta_tracked(shape, delta)
    out, summary = backproject(cloud, part, shape, edited, node_map, seed=3)
    for node, source_node in ((SEAT, SEAT), (9, BACK + 2)):
        ratio = box_surface_area(edited.parts()[node].box[None])[0] / box_surface_area(shape.parts()[source_node].box[None])[0]
        count = (out.properties["part"] == node).sum()
        assert abs(count - ratio * (part == source_node).sum()) <= 1
    grown = (out.properties["part"] == SEAT)
    assert (out.properties["is_new"][grown] == 1).sum() > 0.4 * grown.sum()
    spacing = point_spacing(cloud.points)
    assert 0.75 * spacing <= point_spacing(out.points[grown]) <= 1.25 * spacing
    assert summary.points_out == len(out) == summary.points_kept + summary.points_added


def test_a_part_of_repeated_points_in_a_flat_box_grows_to_the_input_density_not_its_area_ratio():
    """The seat's points all repeats of 5 spots and its box flattened to 1e-4 of its height: the
    edit's box (the usual seat) is thousands of times its area; at most twice the input's density
    times that area in points (it was that ratio times 10,000: hundreds of millions)."""
    shape = chair()
    points, part = labelled_cloud(shape, 3000)
    seat = np.flatnonzero(part == SEAT)
    points[seat] = np.repeat(points[seat[:5]], len(seat) // 5 + 1, axis=0)[:len(seat)]
    flat = shape.copy()
    flat.parts()[SEAT].box[3:6] = [1e-4, 1e-4, 1e-4]
    edited, node_map = apply_delta_tracked(flat, compute_delta(flat, shape))
    density = surface_density(points)
    out, _ = backproject(PointCloud(points), part, flat, edited, node_map, density=density, seed=0)
    seat_area = box_surface_area(shape.parts()[SEAT].box[None])[0]
    assert (out.properties["part"] == SEAT).sum() <= max(len(seat), 2 * density * seat_area) + 1


def test_an_input_part_property_is_replaced_by_the_edited_part():
    shape = chair()
    points, part = labelled_cloud(shape, 2000)
    cloud = PointCloud(points, properties={"part": np.full(2000, 99, dtype=np.int32)})
    delta = identity_delta(shape)
    delta.types[BACK:] = DELETE
    edited, node_map = apply_delta_tracked(shape, delta)
    out, _ = backproject(cloud, part, shape, edited, node_map)
    np.testing.assert_array_equal(out.properties["part"], [node_map[i] for i in part[part < BACK]])


def test_a_shrunk_part_is_thinned_evenly_and_keeps_its_thin_end():
    rng = np.random.default_rng(0)
    bar = np.c_[rng.uniform(0, 1, 995), rng.normal(0, 0.01, (995, 2))]
    tip = np.c_[1.2 + 1e-3 * np.arange(5), np.zeros((5, 2))]  # five points at the far end, where it touches
    points = np.concatenate([bar, tip])
    kept_tip = 0
    for seed in range(10):
        index = _thinned(points, 50, np.random.default_rng(seed))
        assert len(index) == len(np.unique(index)) == 50 and (np.diff(index) > 0).all()
        kept_tip += int((index >= 995).any())
        gaps = np.diff(np.sort(points[index, 0]))
        assert gaps.max() < 0.25  # no holes (the tip is 0.2 away): a random subset leaves up to 0.3 here
    assert kept_tip >= 8  # a random subset keeps one of the five in about a quarter of the draws


def test_an_inner_node_the_delta_emptied_goes_with_its_children():
    from pipeline_fixtures import table

    from structedit.delta import DELETE

    source = table()
    delta = identity_delta(source)
    delta.types[7:11] = DELETE  # every leg: regular_leg_base and table_base are left empty
    edited, node_map = apply_delta_tracked(source, delta)
    assert [p.label for p in edited.parts()] == ["table", "regular_table", "tabletop", "tabletop_surface", "board"]
    assert node_map == {0: 0, 1: 1, 2: 2, 3: 3, 4: 4}
    kept = identity_delta(source)
    kept.types[8:11] = DELETE  # one leg stays, and so do its parents
    assert len(apply_delta_tracked(source, kept)[0].parts()) == 8


def test_a_shuffled_cloud_gets_the_same_points_back():
    shape = chair()
    delta = identity_delta(shape)
    delta.box_deltas[SEAT, 3] = shape.parts()[SEAT].size[0]  # grown: new points drawn between old ones
    delta.box_deltas[BACK + 2, 4] = -0.5 * shape.parts()[BACK + 2].size[1]  # shrunk: a drawn subset
    delta.added.append((2, leaf("leg", (0, -0.35, 0), (0.06, 0.5, 0.06))))  # copied from a leg
    cloud, part = coloured_cloud(shape, 4000)
    shuffle = np.random.default_rng(5).permutation(len(cloud))
    edited, node_map = apply_delta_tracked(shape, delta)
    outs = [backproject(c, p, shape, edited, node_map, seed=2)[0]
            for c, p in ((cloud, part), (cloud.subset(shuffle), part[shuffle]))]

    def rows(out):  # every point with its colour and properties, in a canonical order
        table = np.column_stack([out.points, out.colors, out.properties["part"], out.properties["is_new"]])
        return table[np.lexsort(table.T[::-1])]

    assert (outs[0].properties["is_new"] == 1).sum() > 100
    assert np.array_equal(rows(outs[0]), rows(outs[1]))
