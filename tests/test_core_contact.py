"""The contact step: edited boxes are nudged so that parts that touched still touch, added parts
attach, symmetric parts stay symmetric, and an edit that breaks nothing is left alone."""
import numpy as np
import pytest

from pipeline.backproject import apply_delta_tracked
from structedit.contact import TOLERANCE, box_gaps, hold_contacts, mirror_twins, touching_pairs
from structedit.quaternion import quat_to_matrix
from structedit.shape import Part

from pipeline_fixtures import chair, identity_delta, leaf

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
