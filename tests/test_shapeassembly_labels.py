"""ShapeAssembly labeller: executed programs -> PartNet-format shapes, on programs the tests write."""
import collections

import numpy as np
import pytest

from structedit.partnet_io import shape_from_dict, shape_to_dict
from structedit.shapeassembly import execute_program, parse_program
from structedit.shapeassembly.labels import label_program, leaf_labels
from structedit.synthetic.bounds import box_corners

from shapeassembly_fixtures import CHAIR, STORAGE, TABLE


def executed(text):
    return execute_program(parse_program(text, "test.txt"))


def labels_by_name(text, category):
    result = executed(text)
    return {"/".join(c.path): label for c, (label, _) in zip(result.leaves, leaf_labels(result, category))}


def test_chair_parts_get_their_partnet_labels():
    labels = labels_by_name(CHAIR, "chair")
    assert labels["seat"] == "chair/chair_seat/seat_surface/seat_single_surface"
    assert labels["back"] == "chair/chair_back/back_surface/back_single_surface"
    assert labels["arm"].startswith("chair/chair_arm/") and labels["cube4"].startswith("chair/chair_arm/")
    legs = [v for k, v in labels.items() if k.startswith("Program_1/")]
    assert legs == ["chair/chair_base/regular_leg_base/leg"] * 4


def test_chair_shape_has_one_node_per_arm_and_is_in_the_unit_sphere():
    shape = label_program(executed(CHAIR), "chair", name="c")
    assert shape.taxonomy.name == "partnet_chair" and shape.name == "c"
    level1 = collections.Counter(c.label for c in shape.root.children)
    assert level1 == {"chair_arm": 2, "chair_base": 1, "chair_seat": 1, "chair_back": 1}
    corners = box_corners(shape.leaf_boxes()).reshape(-1, 3)
    radius = np.linalg.norm(corners, axis=1)
    assert radius.max() == pytest.approx(1.0) and np.allclose((corners.min(0) + corners.max(0)) / 2, 0, atol=1e-9)
    for _, part in shape.walk():  # internal boxes enclose their leaves
        if part.children:
            inner = box_corners(np.stack([p.box for _, p in part.walk() if p.is_leaf])).reshape(-1, 3)
            lo, hi = part.center - part.size / 2, part.center + part.size / 2
            assert (inner >= lo - 1e-9).all() and (inner <= hi + 1e-9).all()
    again = shape_from_dict(shape_to_dict(shape), "partnet_chair")  # a valid PartNet-format file
    assert again.num_nodes() == shape.num_nodes()


def test_unnormalised_shape_keeps_program_units():
    shape = label_program(executed(CHAIR), "chair", normalize=False)
    seat = next(p for path, p in shape.walk() if path.endswith("seat_single_surface"))
    np.testing.assert_allclose(seat.size, [1.0, 0.1, 1.0])


def test_table_top_and_legs():
    labels = labels_by_name(TABLE, "table")
    assert labels["top"] == "table/regular_table/tabletop/tabletop_surface/board"
    legs = {v for k, v in labels.items() if k != "top"}
    assert legs == {"table/regular_table/table_base/regular_leg_base/leg"}
    assert len(labels) == 5


def test_storage_frame_shelf_and_doors():
    labels = labels_by_name(STORAGE, "storage")
    prefix = "storage_furniture/cabinet/"
    assert labels["side"] == labels["cube6"] == prefix + "cabinet_frame/vertical_side_panel"
    assert labels["top"] == prefix + "cabinet_frame/top_panel"
    assert labels["bottom"] == prefix + "cabinet_frame/bottom_panel"
    assert labels["back"] == prefix + "cabinet_frame/back_panel"
    assert labels["shelf"] == prefix + "shelf"
    assert labels["door"] == labels["cube7"] == prefix + "cabinet_door/cabinet_door_surface"
    shape = label_program(executed(STORAGE), "storage")
    assert shape.root.label == "storage_furniture" and [c.label for c in shape.root.children] == ["cabinet"]
    assert collections.Counter(c.label for c in shape.root.children[0].children)["cabinet_door"] == 2


def test_unknown_category_is_refused():
    with pytest.raises(ValueError, match="unknown category"):
        leaf_labels(executed(CHAIR), "sofa")


def test_too_many_children_is_a_shape_error():
    from structedit.shape import ShapeError

    slats = "".join(f"\ts{i} = Cuboid(0.05, 0.9, 0.05, True)\n"
                    f"\tattach(s{i}, bbox, 0.5, 0.0, 0.5, {0.05 + i * 0.07:.2f}, 0.0, 0.05)\n" for i in range(12))
    text = CHAIR.replace("Assembly Program_1 {\n\tbbox = Cuboid(1.0, 0.9, 1.0, True)\n",
                        "Assembly Program_1 {\n\tbbox = Cuboid(1.0, 0.9, 1.0, True)\n" + slats)
    with pytest.raises(ShapeError, match="children, at most 10"):
        label_program(executed(text), "chair")


STOOL = """Assembly Program_0 {
\tbbox = Cuboid(1.0, 0.8, 1.0, True)
\tseat = Cuboid(1.0, 0.06, 1.0, True)
\tleg = Cuboid(0.05, 0.74, 0.05, True)
\tbar = Cuboid(0.04, 0.04, 1.2, False)
\tattach(seat, bbox, 0.5, 1.0, 0.5, 0.5, 1.0, 0.5)
\tattach(leg, bbox, 0.5, 0.0, 0.5, 0.025, 0.0, 0.025)
\tattach(bar, bbox, 0.5, 0.5, 0.0, 0.05, 0.3, 0.05)
\tattach(bar, bbox, 0.5, 0.5, 1.0, 0.95, 0.3, 0.95)
\treflect(leg, X)
\treflect(leg, Z)
\treflect(cube3, Z)
\treflect(bar, X)
}
"""


def test_a_stool_with_crossed_stretchers_keeps_its_seat():
    """The diagonal bars' bounds look like a low slab; their own sizes say they are bars."""
    result = executed(STOOL)
    bar = next(c for c in result.leaves if c.name == "bar")
    assert abs(bar.axes[0, 2]) > 0.5  # the bar really is turned toward the diagonal
    labels = labels_by_name(STOOL, "chair")
    assert labels["seat"] == "chair/chair_seat/seat_surface/seat_single_surface"
    assert labels["bar"] == labels["cube6"] == "chair/chair_base/regular_leg_base/bar_stretcher"
    assert [labels[n] for n in ("leg", "cube3", "cube4", "cube5")] == ["chair/chair_base/regular_leg_base/leg"] * 4
