"""The contact step: edited boxes are nudged so that parts that touched still touch, added parts
attach, symmetric parts stay symmetric, and an edit that breaks nothing is left alone; with the
parts' points, contacts are closed between points, and added parts that touch nothing are dropped."""
import numpy as np
import pytest

from pipeline.backproject import apply_delta_tracked
from structedit.contact import (ADDED_REACH, REACH, TOLERANCE, box_gaps, hold_contacts, mirror_twins, part_samples,
                               touching_pairs)
from structedit.quaternion import quat_to_matrix
from structedit.shape import Part

from pipeline_fixtures import chair, identity_delta, labelled_cloud, leaf
from structedit.shape import Shape

SEAT, LEGS, BACK_LEAF = 1, (3, 4, 5, 6), 9


def gap(shape, i, j):
    parts = shape.parts()
    return float(box_gaps(parts[i].box[None], parts[j].box[None])[0][0])


def bottom(box):
    return box[1] - np.abs(quat_to_matrix(box[None, 6:10])[0][1]) @ box[3:6] / 2


def test_box_gaps_of_separated_overlapping_and_turned_boxes():
    a = np.array([0, 0, 0, 1, 1, 1, 1, 0, 0, 0.0])
    b = np.array([1.8, 0.3, 0, 1, 1, 1, 1, 0, 0, 0.0])
    c = np.array([0.5, 0.5, 0.5, 1, 1, 1, 1, 0, 0, 0.0])
    turn = np.array([np.cos(np.pi / 8), 0, 0, np.sin(np.pi / 8)])  # 45 degrees about z
    d = np.array([1.5, 0, 0, 1, 1, 1, *turn])  # a corner points at a's +x face
    g, pa, pb = box_gaps(np.stack([a, a, a]), np.stack([b, c, d]))
    np.testing.assert_allclose(g, [0.8, 0.0, 1.5 - np.sqrt(0.5) - 0.5], atol=1e-4)
    np.testing.assert_allclose(pa[0, 0], 0.5, atol=1e-6)
    np.testing.assert_allclose(pb[0, 0], 1.3, atol=1e-6)


def test_source_contacts_of_the_chair():
    pairs, gaps = touching_pairs(chair())
    assert set(pairs) == {(SEAT, leg) for leg in LEGS} | {(SEAT, BACK_LEAF)}
    assert (gaps < TOLERANCE).all()


def test_an_edit_that_breaks_nothing_is_left_alone():
    shape = chair()
    delta = identity_delta(shape)
    delta.box_deltas[BACK_LEAF, 1] = 0.01  # the back a little higher: still within the tolerance of the seat
    edited, node_map = apply_delta_tracked(shape, delta)
    out, report = hold_contacts(shape, edited, node_map)
    assert report.open_before == 0 and report.max_shift == 0
    for p, q in zip(edited.parts(), out.parts()):
        np.testing.assert_array_equal(p.box, q.box)


def test_lifted_seat_pulls_the_legs_up_not_the_seat_down():
    shape = chair()
    delta = identity_delta(shape)
    delta.box_deltas[SEAT, 1] = 0.1
    edited, node_map = apply_delta_tracked(shape, delta)
    assert min(gap(edited, SEAT, leg) for leg in LEGS) > 0.09
    out, report = hold_contacts(shape, edited, node_map)
    assert report.open_before == 4 and report.open_after == 0
    parts, before = out.parts(), edited.parts()
    for leg in LEGS:
        assert gap(out, SEAT, leg) <= TOLERANCE
        assert bottom(parts[leg].box) == pytest.approx(bottom(before[leg].box), abs=2e-3)  # still on the floor
    assert abs(parts[SEAT].center[1] - before[SEAT].center[1]) < 0.02  # the edit is not undone
    grown = [parts[leg].size[1] - before[leg].size[1] for leg in LEGS]
    assert min(grown) > 0.05 and np.ptp(grown) < 1e-6  # mirror twins grow alike


def test_contacts_that_need_more_than_small_moves_are_released(monkeypatch):
    import structedit.contact as contact

    shape = chair()
    delta = identity_delta(shape)
    delta.box_deltas[SEAT, 1] = 0.1  # the legs must grow by about 0.1 to reach the raised seat
    edited, node_map = apply_delta_tracked(shape, delta)
    assert not hold_contacts(shape, edited, node_map)[1].declined
    monkeypatch.setattr(contact, "MAX_CHANGE", 0.05)
    out, report = hold_contacts(shape, edited, node_map)
    assert report.released == 4 and not report.declined  # the four seat-leg pairs are let go
    assert report.open_after == report.open_before == 4 and report.max_shift == 0
    for p, q in zip(edited.parts(), out.parts()):
        np.testing.assert_array_equal(p.box, q.box)
    delta.box_deltas[BACK_LEAF, 1] = 0.06  # and the back rises with the seat, within its own reach ...
    edited, node_map = apply_delta_tracked(shape, delta)
    out, report = hold_contacts(shape, edited, node_map)
    assert report.released == 4 and report.open_after == 4  # ... so only the legs' pairs are let go
    assert gap(out, SEAT, BACK_LEAF) <= TOLERANCE


def test_a_part_is_not_stretched_many_times_its_size_to_reach_a_contact(monkeypatch):
    import structedit.contact as contact

    shape = chair()
    delta = identity_delta(shape)
    delta.added.append((2, leaf("leg", (0, -0.33, 0), (0.06, 0.05, 0.06))))  # a stub 0.2 below the seat
    edited, node_map = apply_delta_tracked(shape, delta)
    new_leg = next(j for j, p in enumerate(edited.parts()) if p.label == "leg" and j not in node_map.values())
    out, report = hold_contacts(shape, edited, node_map)
    grown = out.parts()[new_leg].size[1] / edited.parts()[new_leg].size[1]
    assert report.released == 0 and report.open_after == 0 and grown > 1.5  # moved up and grown
    monkeypatch.setattr(contact, "MAX_GROWTH", 1.5)
    out, report = hold_contacts(shape, edited, node_map)
    assert report.frozen == 1 and report.released == 0 and not report.declined  # that growth is now too much ...
    np.testing.assert_allclose(out.parts()[new_leg].size, edited.parts()[new_leg].size, atol=1e-4)  # ... sizes kept
    assert gap(out, new_leg, 1) <= TOLERANCE  # it moved up to the seat instead


def test_new_leg_attaches_like_the_old_ones_and_a_new_arm_reaches_the_seat():
    shape = chair()
    delta = identity_delta(shape)
    delta.added.append((2, leaf("leg", (0, -0.4, 0), (0.06, 0.4, 0.06))))  # too short: 0.1 below the seat
    arm = Part("chair_arm", [0.42, 0.15, 0, 0.06, 0.3, 0.5, 1, 0, 0, 0], [
        leaf("arm_horizontal_bar", (0.42, 0.28, 0), (0.06, 0.04, 0.5)),
        leaf("arm_vertical_bar", (0.42, 0.15, 0.2), (0.04, 0.24, 0.04))])  # floats 0.09 beside the seat
    delta.added.append((0, arm))
    edited, node_map = apply_delta_tracked(shape, delta)
    paths = [p for p, _ in edited.walk()]
    new_leg = next(j for j, p in enumerate(edited.parts()) if p.label == "leg" and j not in node_map.values())
    seat = paths.index("chair/chair_seat")
    out, report = hold_contacts(shape, edited, node_map)
    assert report.open_after == 0
    assert gap(out, new_leg, seat) <= TOLERANCE
    arm_leaves = [j for j, p in enumerate(paths) if p.startswith("chair/chair_arm/")]
    others = [j for j, p in enumerate(out.parts()) if p.is_leaf and j not in arm_leaves]
    assert min(gap(out, a, o) for a in arm_leaves for o in others) <= TOLERANCE
    assert gap(out, *arm_leaves) <= TOLERANCE  # the two bars of the arm hold together


def test_added_sibling_slats_are_not_pulled_together():
    shape = chair()
    back_surface = shape.root.children[2].children[0]
    delta = identity_delta(shape)
    slats = [leaf("back_surface_horizontal_bar", (0, y, -0.27), (0.6, 0.04, 0.04)) for y in (0.2, 0.4)]
    delta.types[BACK_LEAF] = 1  # the single surface becomes two slats
    for slat in slats:
        delta.added.append((8, slat))
    edited, node_map = apply_delta_tracked(shape, delta)
    out, _ = hold_contacts(shape, edited, node_map)
    centres = sorted(p.center[1] for p in out.leaves() if p.label == "back_surface_horizontal_bar")
    assert centres[1] - centres[0] > 0.15
    assert back_surface.label == "back_surface"


def test_mirror_twins_of_the_chair_are_its_leg_pairs_across_the_root_axes():
    twins = mirror_twins(chair())
    assert {(a, b) for a, b, _ in twins} == {(3, 4), (3, 5), (4, 6), (5, 6)}
    for _, _, normal in twins:
        assert np.abs(normal).max() == pytest.approx(1.0)


def test_parts_parted_beyond_reach_are_left_where_the_edit_put_them():
    shape = chair()
    delta = identity_delta(shape)
    delta.box_deltas[3, 1] = -0.4  # a leg dropped far below the seat
    edited, node_map = apply_delta_tracked(shape, delta)
    out, report = hold_contacts(shape, edited, node_map)
    assert report.out_of_reach == 1 and report.open_after == 1
    np.testing.assert_array_equal(out.parts()[3].box, edited.parts()[3].box)


def sample_gap(shape, samples, i, j):
    """The distance between the nearest samples (box-local, ``hold_contacts``'s) of leaves i and j."""
    world = []
    for k in (i, j):
        box = shape.parts()[k].box
        world.append(samples[k] * box[3:6] @ quat_to_matrix(box[None, 6:10])[0].T + box[:3])
    return float(np.linalg.norm(world[0][:, None] - world[1][None], axis=2).min())


def test_a_new_leg_whose_points_fill_half_its_box_is_closed_in_points_not_boxes():
    shape = chair()
    delta = identity_delta(shape)
    delta.added.append((2, leaf("leg", (0, -0.35, 0), (0.06, 0.5, 0.06))))  # its box touches the seat
    edited, node_map = apply_delta_tracked(shape, delta)
    new_leg = next(j for j, p in enumerate(edited.parts()) if p.label == "leg" and j not in node_map.values())
    lower_half = np.stack(np.meshgrid([-0.5, 0.5], [-0.5, -0.3, -0.1], [-0.5, 0.5]), -1).reshape(-1, 3)
    grid = lambda: np.stack(np.meshgrid(*[np.linspace(-0.5, 0.5, 5)] * 3), -1).reshape(-1, 3)  # noqa: E731
    samples = {j: grid() for j, p in enumerate(edited.parts()) if p.is_leaf}
    samples[new_leg] = lower_half  # its model's points reach only 0.4 of the way up
    seat = 1
    assert gap(edited, new_leg, seat) == pytest.approx(0, abs=1e-6)
    assert sample_gap(edited, samples, new_leg, seat) > 0.15
    out, report = hold_contacts(shape, edited, node_map, samples=samples)
    assert sample_gap(out, samples, new_leg, seat) <= TOLERANCE
    assert report.dropped == [] and report.open_after == 0


def test_an_added_part_that_touches_nothing_is_dropped_and_named_kept_parts_stay():
    shape = chair()
    delta = identity_delta(shape)
    delta.added.append((0, leaf("chair_arm", (1.5, 0.5, 0), (0.06, 0.3, 0.5))))  # beyond ADDED_REACH of all
    edited, node_map = apply_delta_tracked(shape, delta)
    kept_alone, _ = hold_contacts(shape, edited, node_map)  # bare boxes: nothing is dropped
    assert len(kept_alone.leaves()) == len(shape.leaves()) + 1
    out, report = hold_contacts(shape, edited, node_map, samples={})
    assert report.dropped == ["chair/chair_arm"]
    assert [p.label for p in out.leaves()] == [p.label for p in shape.leaves()]
    for s, e in report.node_map.items():  # the node map points into the returned shape
        np.testing.assert_allclose(out.parts()[e].box, shape.parts()[s].box, atol=1e-9)
    assert "node_map" not in report.to_dict() and report.to_dict()["dropped"] == ["chair/chair_arm"]


def test_a_seat_raised_beyond_reach_still_stretches_its_legs_a_moved_stretcher_is_left():
    legs = [leaf("leg", (x, -0.35, z), (0.06, 0.5, 0.06)) for x in (-0.25, 0.25) for z in (-0.25, 0.25)]
    stretcher = leaf("bar_stretcher", (0, -0.45, -0.25), (0.5, 0.04, 0.04))  # between the two back legs
    root = Part("chair", [0, 0, 0, 0.6, 1.2, 0.6, 1, 0, 0, 0], [
        leaf("chair_seat", (0, -0.05, 0), (0.6, 0.1, 0.6)),
        Part("chair_base", [0, -0.35, 0, 0.56, 0.5, 0.56, 1, 0, 0, 0], legs + [stretcher])])
    shape = Shape(root)
    seat, moved = 1, 7
    assert shape.parts()[moved].label == "bar_stretcher"
    delta = identity_delta(shape)
    delta.box_deltas[seat, 1] = 0.25  # between REACH and ADDED_REACH
    delta.box_deltas[moved, 2] = 0.25  # the stretcher now hangs between the legs, 0.2 from each
    assert REACH < 0.2 < ADDED_REACH
    edited, node_map = apply_delta_tracked(shape, delta)
    out, report = hold_contacts(shape, edited, node_map)
    for leg in (3, 4, 5, 6):
        assert gap(out, seat, leg) <= TOLERANCE  # a support: the legs reach up to the seat
        assert bottom(out.parts()[leg].box) == pytest.approx(bottom(edited.parts()[leg].box), abs=2e-3)
    np.testing.assert_array_equal(out.parts()[moved].box, edited.parts()[moved].box)  # not a support: left
    assert report.out_of_reach >= 1


def test_part_samples_hold_the_extreme_points_of_each_part():
    shape = chair()
    points, part = labelled_cloud(shape, 4000)
    samples = part_samples(shape, points, part, count=8)
    assert set(samples) == {i for i, p in enumerate(shape.parts()) if p.is_leaf}
    for local in samples.values():
        assert 8 <= len(local) <= 8 + 26
        np.testing.assert_allclose(np.abs(local).max(axis=0), 0.5, atol=0.05)  # every face is reached


def test_boxes_that_touch_while_their_points_do_not_are_joined_when_the_real_contact_goes():
    from structedit.contact import contact_anchors
    from structedit.delta import DELETE

    from pipeline_fixtures import box

    shape = chair()  # back leaf: front face at z = -0.24
    shape.root.children.append(Part("chair_arm", box((0.3, 0.15, 0.0), (0.06, 0.3, 0.5)), [
        leaf("armrest", (0.3, 0.26, 0.0), (0.05, 0.04, 0.5)),  # its box meets the back's ...
        leaf("armsupport", (0.3, 0.12, 0.12), (0.04, 0.2, 0.04))]))  # ... its points only the support's
    parts = shape.parts()
    armrest, support = (next(i for i, p in enumerate(parts) if p.label == name) for name in ("armrest", "armsupport"))
    grid = np.stack(np.meshgrid(*[np.linspace(-0.5, 0.5, 5)] * 3), -1).reshape(-1, 3)
    samples = {i: grid for i, p in enumerate(parts) if p.is_leaf}
    samples[armrest] = grid[grid[:, 2] >= -0.25]  # the front three quarters of its box
    points, part = [], []
    for i, local in samples.items():  # each leaf's points are its samples
        b = parts[i].box
        points.append(local * b[3:6] + b[:3])
        part += [i] * len(local)
    points, part = np.concatenate(points), np.array(part)
    pairs = touching_pairs(shape)[0]
    assert (BACK_LEAF, armrest) in pairs and (armrest, support) in pairs
    anchors = contact_anchors(shape, points, part, pairs)
    assert anchors[(BACK_LEAF, armrest)][2] > 0.1 > TOLERANCE > anchors[(armrest, support)][2]
    delta = identity_delta(shape)
    delta.types[support] = DELETE
    edited, node_map = apply_delta_tracked(shape, delta)
    edited_samples = {node_map[i]: s for i, s in samples.items() if i in node_map}
    assert sample_gap(edited, edited_samples, node_map[BACK_LEAF], node_map[armrest]) > 0.1
    out, report = hold_contacts(shape, edited, node_map, source_pairs=pairs, anchors=anchors, samples=edited_samples)
    assert sample_gap(out, edited_samples, node_map[BACK_LEAF], node_map[armrest]) <= TOLERANCE


def test_an_edit_that_shortens_the_legs_under_the_seat_is_put_back_on_the_floor():
    """The legs 0.2 shorter at their feet, the seat kept: the edit hung 0.2 above the source's floor."""
    from structedit.contact import on_the_floor

    shape = chair()
    delta = identity_delta(shape)
    for leg in (3, 4, 5, 6):
        delta.box_deltas[leg, 1] = 0.1  # centre up 0.1 ...
        delta.box_deltas[leg, 4] = -0.2  # ... and 0.2 shorter: the top end stays, the foot rises 0.2
    edited, node_map = apply_delta_tracked(shape, delta)
    out, _ = hold_contacts(shape, edited, node_map)
    assert on_the_floor(shape, out) == pytest.approx(0.2, abs=0.01)
    assert bottom(out.parts()[3].box) == pytest.approx(bottom(shape.parts()[3].box), abs=1e-6)
    assert gap(out, 1, 3) <= TOLERANCE  # the seat came down with its legs
    sunk = edited.copy()
    sunk.parts()[3].box[1] -= 0.3  # one leg pushed through the floor: not lifted
    assert on_the_floor(shape, sunk) == 0.0
