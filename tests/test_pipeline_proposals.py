"""Choosing the edits generate shows: kinds of change, plausibility, variety (pipeline.proposals)."""
import numpy as np

from pipeline import EditPipeline
from pipeline.proposals import (EXTRA_POOLS, choose, choose_from_pools, deleted_nodes, emptied_paths, extra_pool_seed,
                                hanging_parts, implausibility, kinds_of_change, leaf_area, lopsided, mirror_pairs,
                                mirror_planes, set_aside_reason, standing_problem, unpaired_additions)
from structedit.delta import DELETE, apply_delta
from structedit.shape import Part, shapes_equal

from pipeline_fixtures import OracleSegmenter, box, chair, identity_delta, labelled_cloud, leaf, tiny_editor

SEAT, BASE, LEG, BACK = 1, 2, 3, 7


def moved_leg(shape, dx=0.1):
    delta = identity_delta(shape)
    delta.box_deltas[LEG, 0] = dx
    return delta


def deleted(shape, *nodes):
    delta = identity_delta(shape)
    for i in nodes:
        delta.types[i] = DELETE
    return delta


def test_kinds_of_change_reads_each_op_by_label_path():
    shape = chair()
    assert kinds_of_change(shape, identity_delta(shape)) == frozenset()
    assert kinds_of_change(shape, moved_leg(shape)) == {("moved", "chair/chair_base/leg")}
    # a deleted subtree counts once, at its top node
    assert kinds_of_change(shape, deleted(shape, BACK, 8, 9)) == {("deleted", "chair/chair_back")}
    # a move below the tolerance is no change
    assert kinds_of_change(shape, moved_leg(shape, 0.001)) == frozenset()


def test_implausibility_refuses_what_is_no_longer_a_chair_or_a_fragment_of_it():
    shape = chair()
    assert implausibility(shape, shape) is None
    assert implausibility(shape, apply_delta(shape, deleted(shape, BACK, 8, 9))) is None  # a stool is a chair
    assert "seat" in implausibility(shape, apply_delta(shape, deleted(shape, SEAT)))
    no_carrier = apply_delta(shape, deleted(shape, BASE, 3, 4, 5, 6, BACK, 8, 9))
    assert "legs or a back" in implausibility(shape, no_carrier)
    shrunk = identity_delta(shape)
    shrunk.box_deltas[1:, 3:6] = -0.5  # every part's sizes halved: a quarter of the surface
    edited = apply_delta(shape, shrunk)
    assert leaf_area(edited) < 0.3 * leaf_area(shape)
    assert "surface kept" in implausibility(shape, edited)


def test_a_table_whose_legs_an_edit_deleted_is_a_board_alone():
    from pipeline_fixtures import table

    shape = table()
    edited = apply_delta(shape, deleted(shape, 7, 8, 9, 10))  # every leg: regular_leg_base stays, childless
    assert [p.label for p in edited.leaves()] == ["board", "regular_leg_base"]
    assert implausibility(shape, edited) == "not a top with a base"  # an emptied base carries nothing
    assert leaf_area(edited, emptied_paths(shape)) == leaf_area(apply_delta(shape, deleted(shape, 5, 6, 7, 8, 9, 10)))
    assert implausibility(shape, apply_delta(shape, deleted(shape, 7, 10))) is None  # two legs left, across
    assert implausibility(shape, apply_delta(shape, deleted(shape, 7, 8))) == "its middle is not over its feet"


def test_an_edit_that_would_not_stand_is_implausible():
    from pipeline_fixtures import table

    shape = table()
    lifted = identity_delta(shape)
    lifted.box_deltas[7:11, 1] = 0.2  # every leg 0.2 higher: nothing reaches the floor
    lifted.box_deltas[7:11, 4] = -0.4  # and shorter, hanging from the top
    assert implausibility(shape, apply_delta(shape, lifted)) == "nothing reaches the floor"
    shorter = identity_delta(shape)
    shorter.box_deltas[7:11, 4] = -0.01  # a little shorter: still on the floor
    assert implausibility(shape, apply_delta(shape, shorter)) is None
    leaning = shape.copy()
    for leg in leaning.parts()[9:11]:
        leg.box[1] += 0.3  # the right legs lifted: the source stands on its left legs alone, its middle beside them
    assert standing_problem(leaning, apply_delta(leaning, deleted(leaning, 9, 10))) is None  # so it is not judged
    assert standing_problem(shape, apply_delta(shape, deleted(shape, 9, 10))) == "its middle is not over its feet"


def test_an_edit_with_two_kinds_of_table_base_is_implausible():
    from pipeline_fixtures import table

    shape = table()
    assert implausibility(shape, shape) is None
    edited = shape.copy()
    base = edited.root.children[0].children[1]  # table_base, an OR node of PartNet's table taxonomy
    base.children.append(Part("pedestal_base", base.box.copy(), [leaf("central_support", (0, -0.25, 0), (0.1, 0.6, 0.1))]))
    assert implausibility(shape, edited) == "two kinds of table_base"
    emptied = apply_delta(shape, deleted(shape, 7, 8, 9, 10))  # every leg deleted: the leg base is left empty
    emptied.root.children[0].children[1].children.append(Part("pedestal_base", base.box.copy(), [
        leaf("central_support", (0, -0.25, 0), (0.1, 0.6, 0.1))]))
    assert implausibility(shape, emptied) is None  # the base replaced, not doubled


def test_an_edit_that_deletes_one_of_a_mirror_pair_is_lopsided():
    shape = chair()  # legs 3, 4 on the left (x < 0), 5, 6 on the right; 3, 5 at the back (z < 0)
    pairs = mirror_pairs(shape)
    assert sorted(pairs) == [(3, 4), (3, 5), (4, 6), (5, 6)]  # not the diagonals
    assert lopsided(pairs, deleted_nodes(shape, identity_delta(shape))) is None
    assert lopsided(pairs, deleted_nodes(shape, deleted(shape, BASE))) is None  # the whole base, legs with it
    assert lopsided(pairs, deleted_nodes(shape, deleted(shape, BACK))) is None
    assert lopsided(pairs, deleted_nodes(shape, deleted(shape, 3))) == "one of 2 mirror pairs deleted"
    assert lopsided(pairs, deleted_nodes(shape, deleted(shape, 3, 4))) == "one of 2 mirror pairs deleted"  # a side
    assert deleted_nodes(shape, deleted(shape, BASE))[[2, 3, 4, 5, 6]].all()
    # twins side by side that do not straddle the middle mirror nothing
    shifted = chair()
    for leg in shifted.parts()[5:7]:
        leg.box[0] = 0.1
    assert sorted(mirror_pairs(shifted)) == [(3, 4), (5, 6)]
    # choose sets a lopsided edit aside as it does an implausible one
    assert choose(shape, [deleted(shape, 3), moved_leg(shape)], 1) == [1]


def with_arms(shape, *xs):
    """An identity delta of ``shape`` that adds an arm (a chair_arm with an armrest) at each x."""
    delta = identity_delta(shape)
    delta.added = [(0, Part("chair_arm", box((x, 0.15, 0), (0.06, 0.2, 0.5)), [leaf("armrest", (x, 0.15, 0), (0.06, 0.2, 0.5))]))
                   for x in xs]
    return delta


def test_parts_beyond_the_contact_steps_reach_would_hang_and_are_set_aside():
    shape = chair()
    judge = set_aside_reason(shape)
    assert hanging_parts(shape, with_arms(shape, 0.28, -0.28)) == 0  # arms beside the seat
    assert judge(with_arms(shape, 0.28, -0.28))[0] is None
    assert hanging_parts(shape, with_arms(shape, 1.5, -1.5)) == 2  # 1.2 beside it: out of reach
    assert judge(with_arms(shape, 1.5, -1.5))[0] == "parts out of the shape's reach"
    assert hanging_parts(shape, identity_delta(shape)) == 0
    dropped = identity_delta(shape)
    dropped.box_deltas[3:7, 1] = -0.6  # the four legs 0.6 lower: 0.35 under the seat, kept parts hanging
    assert hanging_parts(shape, dropped) == 4
    source = chair()
    source.parts()[3].box[1] = -1.5  # a leg that hangs in the source already does not count against an edit
    assert hanging_parts(source, identity_delta(source)) == 0


def test_an_edit_that_adds_a_part_on_one_side_only_is_lopsided():
    shape = chair()  # mirror-symmetric across x = 0
    plane = mirror_planes(shape)
    assert plane == [(0, 0.0, 0.6, None)]  # a chair: left-right only, every part
    assert unpaired_additions(shape, with_arms(shape, 0.28), plane) == 1
    assert unpaired_additions(shape, with_arms(shape, 0.28, -0.28), plane) == 0
    assert unpaired_additions(shape, with_arms(shape, 0.0), plane) == 0  # on the middle: its own mirror image
    assert unpaired_additions(shape, with_arms(shape, 0.28, -0.1), plane) == 2  # the other arm is not at its image
    assert lopsided([], np.zeros(10, dtype=bool), 1) == "1 part added or grown on one side, without a mirror twin"
    assert choose(shape, [with_arms(shape, 0.28), with_arms(shape, 0.28, -0.28)], 1) == [1]
    lopsided_source = chair()
    lopsided_source.parts()[3].box[0] = -0.1  # one leg off its corner: the source mirrors itself no more
    assert mirror_planes(lopsided_source) == []
    assert unpaired_additions(lopsided_source, with_arms(lopsided_source, 0.28), []) == 0
    splintered = chair()
    splintered.root.children.append(Part("chair_arm", box((0.28, 0.1, 0), (0.03, 0.03, 0.03)),
                                         [leaf("armrest", (0.28, 0.1, 0), (0.03, 0.03, 0.03))]))
    assert mirror_planes(splintered) == plane  # a splinter of the segmentation on one side: still symmetric
    arm = len(splintered.parts()) - 1
    grown = identity_delta(splintered)
    grown.box_deltas[arm, 3:6] = [0.03, 0.3, 0.5]  # the splinter becomes an arm on one side
    assert unpaired_additions(splintered, grown, plane) == 1
    assert set_aside_reason(splintered)(grown)[0] == "1 part added or grown on one side, without a mirror twin"
    assert unpaired_additions(splintered, identity_delta(splintered), plane) == 0
    cabinet = chair()
    cabinet.root.label = "storage_furniture"  # cabinets often hold a door or drawers on one side
    assert mirror_planes(cabinet) == []


def test_choose_prefers_plausible_then_new_kinds_in_sampling_order():
    shape = chair()
    same, gone, leg = identity_delta(shape), deleted(shape, SEAT), moved_leg(shape)
    deltas = [same, identity_delta(shape), gone, leg, moved_leg(shape, 0.2)]
    # one per kind of change first (3 a moved leg), then the other plausible ones in order (0, 1)
    assert choose(shape, deltas, 3) == [0, 1, 3]
    assert choose(shape, deltas, 2) == [0, 3]
    assert choose(shape, deltas, 1) == [3]  # a change before the identity
    # the implausible one only when the plausible run out
    assert choose(shape, deltas, 5) == [0, 1, 2, 3, 4]


class PoolsBySeed:
    """An editor whose pool of deltas is plausible (legs moved, each pool its own distances) for the
    seeds in ``plausible`` and implausible (the seat deleted) for the others; it counts its pools."""

    def __init__(self, plausible):
        self.plausible, self.seeds = set(plausible), []

    def generate_deltas(self, source, n, seed=0):
        self.seeds.append(seed)
        if seed in self.plausible:
            return [moved_leg(source, 0.05 + 0.01 * i + 0.001 * len(self.seeds)) for i in range(n)]
        return [deleted(source, SEAT) for _ in range(n)]


def test_generate_decodes_another_pool_while_too_few_deltas_are_plausible():
    shape = chair()
    points, _ = labelled_cloud(shape, 2000, 0)
    seeds = [extra_pool_seed(4, k) for k in range(1 + EXTRA_POOLS)]
    assert seeds[0] == 4 and len(set(seeds)) == len(seeds)  # the first pool is the seed's own, as before

    def propose(editor):
        pipe = EditPipeline(OracleSegmenter((shape, points)), editor, contact=False, pool=3)
        source = pipe.segment(points).shape
        shown = pipe.propose_deltas(source, 2, seed=4)
        return [implausibility(source, apply_delta(source, d)) for d in shown]

    editor = PoolsBySeed({4})  # a plausible first pool: decoded once
    assert propose(editor) == [None, None] and editor.seeds == [4]
    editor = PoolsBySeed({seeds[1]})  # an implausible first pool, a plausible second: both decoded, plausible shown
    assert propose(editor) == [None, None] and editor.seeds == seeds[:2]
    editor = PoolsBySeed(set())  # nothing plausible anywhere: every extra pool, then the implausible ones shown
    assert None not in propose(editor) and editor.seeds == seeds
    pipe = EditPipeline(OracleSegmenter((shape, points)), PoolsBySeed(set()), contact=False, pool=3)
    result = pipe.generate(points, n=2, seed=4)
    assert len(result.set_aside) == 2 and None not in result.set_aside  # the user is told they were set aside


def test_generate_shows_plausible_varied_deltas_of_its_pool():
    shape = chair()
    points, _ = labelled_cloud(shape, 2000, 0)
    editor = tiny_editor()
    pipe = EditPipeline(OracleSegmenter((shape, points)), editor, contact=False, pool=3)
    result = pipe.generate(points, n=2, seed=4)
    pools, picked, reasons = choose_from_pools(result.source_shape, lambda count, s: editor.generate_deltas(
        result.source_shape, count, s), 2, pool=3, seed=4)
    assert len(pools) in (6, 12, 18, 24)  # whole pools of 3 x 2
    assert result.set_aside == reasons
    judge = set_aside_reason(result.source_shape)
    assert reasons == [judge(pools[i])[0] for i in picked]
    for mine, i in zip(result.shapes, picked):
        assert shapes_equal(mine.root, apply_delta(result.source_shape, pools[i]).root, atol=1e-9)
    raw = EditPipeline(OracleSegmenter((shape, points)), editor, contact=False, pool=1).generate(points, n=2, seed=4)
    for mine, theirs in zip(raw.shapes, editor.generate(raw.source_shape, 2, seed=4)):
        assert shapes_equal(mine.root, theirs.root, atol=1e-9)
    assert np.all([np.isfinite(s.leaf_boxes()).all() for s in result.shapes])


def test_a_table_keeps_its_front_back_symmetry_too():
    """A leg added behind the middle of a table that mirrors itself front to back (z) is lopsided,
    even on the left-right middle plane; a pair, one in front and one behind, is not. A chair has
    no such plane (its back is at its rear)."""
    from pipeline_fixtures import table

    shape = table()
    assert [plane[0] for plane in mirror_planes(shape)] == [0, 2]
    base = 6  # regular_leg_base

    def with_legs(*zs):
        delta = identity_delta(shape)
        delta.added = [(base, leaf("leg", (0, -0.25, z), (0.06, 0.6, 0.06))) for z in zs]
        return delta

    assert unpaired_additions(shape, with_legs(0.2), mirror_planes(shape)) == 1
    assert unpaired_additions(shape, with_legs(0.2, -0.2), mirror_planes(shape)) == 0
    assert unpaired_additions(shape, with_legs(0.2), [p for p in mirror_planes(shape) if p[0] == 0]) == 0
    drawer = identity_delta(shape)  # a drawer at the front is a table's own: only supports keep front-back symmetry
    drawer.added = [(5, Part("drawer_base", box((0, -0.1, 0.2), (0.4, 0.15, 0.2)),
                              [leaf("drawer_front", (0, -0.1, 0.29), (0.4, 0.15, 0.02))]))]
    assert unpaired_additions(shape, drawer, mirror_planes(shape)) == 0
