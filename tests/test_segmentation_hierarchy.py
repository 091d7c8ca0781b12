"""Instances with labels -> a Shape: the ground-truth labels of a synthetic shape rebuild its tree."""
import numpy as np
import pytest

from segmentation.clouds import make_cloud
from segmentation.hierarchy import shape_from_instances
from structedit import geo_distance, struct_distance
from structedit.shape import MAX_CHILDREN
from segmentation_fixtures import chair, clean_config


def rebuild(shape, cfg=None, seed=0):
    cloud = make_cloud(shape, np.random.default_rng(seed), cfg or clean_config(style_probs=(1.0, 0.0, 0.0)))
    paths = [p for p, q in shape.walk() if q.is_leaf]
    built, point_part = shape_from_instances(cloud.points, cloud.leaf, paths, shape.taxonomy)
    return cloud, built, point_part


@pytest.mark.parametrize("sub", [dict(), dict(back=0, arm=2, stretcher=3), dict(back=3, arm=0, stretcher=2),
                                 dict(kind="sofa", back=2), dict(kind="stool", stretcher=1)])
def test_ground_truth_instances_rebuild_the_tree(sub):
    shape = chair(**sub)
    cloud, built, point_part = rebuild(shape)
    built.validate()
    assert struct_distance(shape, built) == 0 and struct_distance(built, shape) == 0
    assert geo_distance(shape, built) < 0.05  # boxes of sampled points: thin bars come out a bit short
    parts = built.parts()
    assert all(parts[k].is_leaf for k in np.unique(point_part))
    # each point's part has the label of its true leaf
    true_paths = [p for p, q in shape.walk()]
    built_paths = [p for p, _ in built.walk()]
    assert all(built_paths[b] == true_paths[t] for b, t in zip(point_part[::37], cloud.part[::37]))


def test_internal_boxes_enclose_their_children_and_arms_pair_by_side():
    shape = chair(arm=1)
    _, built, _ = rebuild(shape, clean_config(noise_max=0.005, yaw_max=0.5))
    from structedit.synthetic.bounds import box_corners
    from structedit.quaternion import quat_to_matrix

    for _, part in built.walk():
        if part.children:
            corners = box_corners(np.stack([c.box for c in part.children])).reshape(-1, 3)
            local = (corners - part.box[:3]) @ quat_to_matrix(part.box[6:10])
            assert (np.abs(local) <= part.box[3:6] / 2 + 1e-6).all()
    arms = [p for p in built.root.children if p.label == "chair_arm"]
    assert len(arms) == 2
    for arm in arms:
        assert sorted(c.label for c in arm.children) == ["armrest", "armsupport"]
        rest, support = sorted(arm.children, key=lambda c: c.label)
        assert np.sign(rest.center[0]) == np.sign(support.center[0])


def test_too_many_children_are_merged():
    rng = np.random.default_rng(0)
    centres = np.stack([np.linspace(-1, 1, 12), np.zeros(12), np.zeros(12)], 1)
    pts = np.concatenate([c + rng.uniform(-0.02, 0.02, (30, 3)) for c in centres])
    inst = np.repeat(np.arange(12), 30)
    inst[:20] = 0  # instance 0 keeps 20 points: the smallest
    inst[20:30] = -1
    labels = ["chair/chair_base/leg"] * 12
    from structedit.taxonomy import load_taxonomy

    shape, point_part = shape_from_instances(pts, inst, labels, load_taxonomy("synthetic"))
    shape.validate()
    base = shape.root.children[0]
    assert len(base.children) == MAX_CHILDREN
    assert (point_part[inst < 0] == -1).all() and (point_part[inst >= 0] >= 0).all()


def test_bad_input():
    from structedit.taxonomy import load_taxonomy

    tax = load_taxonomy("synthetic")
    with pytest.raises(ValueError, match="not in taxonomy"):
        shape_from_instances(np.zeros((2, 3)), np.zeros(2, int), ["chair/wing"], tax)
    with pytest.raises(ValueError, match="no labelled points"):
        shape_from_instances(np.zeros((2, 3)), -np.ones(2, int), ["chair/chair_seat"], tax)


def test_unique_labels_merge_into_one_leaf():
    from structedit.taxonomy import load_taxonomy

    pts = np.array([[0, 0, 0], [0.1, 0, 0], [1, 0, 0], [1.1, 0, 0], [0, -1, 0], [0.1, -1, 0.1]], float)
    inst = np.array([0, 0, 1, 1, 2, 2])
    labels = ["chair/chair_seat", "chair/chair_seat", "chair/chair_base/leg"]
    shape, point_part = shape_from_instances(pts, inst, labels, load_taxonomy("synthetic"))
    assert [p for p, _ in shape.walk()] == ["chair", "chair/chair_base", "chair/chair_base/leg", "chair/chair_seat"]
    assert point_part.tolist() == [3, 3, 3, 3, 2, 2]
    assert np.allclose(shape.root.children[1].size, [1.1, 0, 0])


def test_too_many_repeated_groups_are_merged():
    from structedit.taxonomy import load_taxonomy

    pts = np.stack([np.linspace(-1, 1, 12), np.zeros(12), np.zeros(12)], 1).repeat(3, axis=0)
    pts += np.random.default_rng(0).uniform(-0.01, 0.01, pts.shape)
    inst = np.arange(12).repeat(3)
    shape, point_part = shape_from_instances(pts, inst, ["chair/chair_arm/armrest"] * 12, load_taxonomy("synthetic"))
    shape.validate()
    assert len(shape.root.children) == MAX_CHILDREN and len(shape.leaves()) == 12
    assert (point_part >= 0).all()


def test_one_subtype_keeps_the_likelier_base_and_moves_the_other_parts_into_it():
    """Instances labelled under two subtypes of PartNet's table base (an OR node): the subtype with
    the most semantic probability over the cloud wins; the other's instance takes the winner's leaf
    class it is likeliest to be."""
    from segmentation.hierarchy import one_subtype
    from structedit.taxonomy import load_taxonomy

    taxonomy = load_taxonomy("partnet_table")
    base = "table/regular_table/table_base"
    classes = (f"{base}/regular_leg_base/leg", f"{base}/regular_leg_base/bar_stretcher",
               f"{base}/pedestal_base/central_support", f"{base}/pedestal_base/pedestal",
               "table/regular_table/tabletop/tabletop_surface/board")
    instance = np.repeat([0, 1, 2], [50, 30, 20])  # a leg base's leg, a pedestal's column, a top
    sem = np.zeros((100, 6))
    sem[:50, 1] = 1.0  # the leg: certain
    sem[50:80, 3], sem[50:80, 1] = 0.6, 0.4  # the column: a central support, else a leg
    sem[80:, 5] = 1.0
    assert one_subtype([1, 3, 5], instance, sem, classes, taxonomy) == [1, 1, 5]  # the leg base wins (62 to 18)
    sem[:50, 1], sem[:50, 3] = 0.3, 0.7  # now the pedestal holds more: the leg becomes its column
    assert one_subtype([1, 3, 5], instance, sem, classes, taxonomy) == [3, 3, 5]
    assert one_subtype([1, 2, 5], instance, sem, classes, taxonomy) == [1, 2, 5]  # one subtype: as it was
