"""Shapes of the synthetic generator: taxonomy, variants, tight boxes, unit sphere, plausibility."""
import numpy as np
import pytest
from synthetic_fixtures import corners, one_torch_thread  # noqa: F401 (fixture)

from structedit import apply_delta, compute_delta
from structedit.shape import shapes_equal
from structedit.synthetic import (KINDS, NUM_VARIANTS, SourceParams, build_shape, decode_variant,
                                  encode_variant, first_identical_variant, sample_params, source_params)
from structedit.synthetic.params import RANGES

LEAF_RANGE = {"chair": (6, 21), "sofa": (2, 13), "stool": (5, 9)}
DISTINCT = {"chair": 96, "sofa": 24, "stool": 8}


@pytest.fixture(scope="module")
def variants():
    """kind -> the 96 shapes of source 1 (seed 0)."""
    return {k: [build_shape(k, source_params(0, k, 1), v) for v in range(NUM_VARIANTS)] for k in KINDS}


def test_every_variant_fits_the_synthetic_taxonomy(variants):
    for kind, shapes in variants.items():
        for v, shape in enumerate(shapes):
            shape.validate()
            tax = shape.taxonomy
            leaves = 0
            for path, part in shape.walk():
                assert tax.is_leaf(path) == part.is_leaf, (kind, v, path)
                assert len(part.children) <= 8
                leaves += part.is_leaf
            lo, hi = LEAF_RANGE[kind]
            assert lo <= leaves <= hi, (kind, v, leaves)
            assert [i for i, _ in enumerate(shape.walk())] == [p.id for p in shape.parts()]


def test_components_per_kind_and_variant(variants):
    for kind, shapes in variants.items():
        for v, shape in enumerate(shapes):
            sub = decode_variant(v)
            labels = [c.label for c in shape.root.children]
            has_back, has_base = kind != "stool", kind != "sofa"
            arms = 2 if kind != "stool" and sub["arm"] else 0
            assert labels == ["chair_back"] * has_back + ["chair_seat"] + ["chair_arm"] * arms + ["chair_base"] * has_base
            for arm in (c for c in shape.root.children if c.label == "chair_arm"):
                assert sorted(c.label for c in arm.children) == ["armrest", "armsupport"]
            if has_base:
                base = shape.root.children[-1]
                n_bars = {0: 0, 1: 4, 2: 3, 3: 2}[sub["stretcher"]]
                assert sorted(c.label for c in base.children) == ["bar_stretcher"] * n_bars + ["leg"] * 4
            if has_back:
                back = {p: len(c.children) for p, c in shape.walk() if p.startswith("chair/chair_back/")
                        and not c.is_leaf}
                expected = [{"chair/chair_back/back_surface": 1},
                            {"chair/chair_back/back_surface": 5, "chair/chair_back/back_frame": 3},
                            {"chair/chair_back/back_surface": 3, "chair/chair_back/back_frame": 2},
                            {"chair/chair_back/back_surface": 4, "chair/chair_back/back_frame": 1}][sub["back"]]
                assert back == expected


def test_variant_index_round_trip():
    for v in range(NUM_VARIANTS):
        sub = decode_variant(v)
        assert v == sub["back"] * 24 + sub["leg"] * 12 + sub["stretcher"] * 3 + sub["arm"]
        assert encode_variant(sub) == v
    with pytest.raises(ValueError):
        decode_variant(96)


def test_distinct_variants_match_first_identical(variants):
    for kind, shapes in variants.items():
        keys = [(tuple(p for p, _ in s.walk()), np.round(s.leaf_boxes(), 9).tobytes()) for s in shapes]
        first = {}
        for v, key in enumerate(keys):
            rep = first.setdefault(key, v)
            assert first_identical_variant(kind, v) == rep, (kind, v)
            assert shapes_equal(shapes[rep].root, shapes[v].root, 1e-9)
        assert len(first) == DISTINCT[kind]
        reps = sorted(first.values())
        assert not any(shapes_equal(shapes[a].root, shapes[b].root) for a, b in zip(reps, reps[1:]))


def test_internal_boxes_tightly_enclose_children(variants):
    for shapes in variants.values():
        for shape in shapes:
            for path, part in shape.walk():
                if part.is_leaf:
                    continue
                pts = np.concatenate([corners(c.box) for c in part.children])
                lo, hi = pts.min(0), pts.max(0)
                np.testing.assert_allclose(part.center, (lo + hi) / 2, atol=1e-6, err_msg=path)
                np.testing.assert_allclose(part.size, hi - lo, atol=1e-6, err_msg=path)
                np.testing.assert_allclose(np.abs(part.quat), [1, 0, 0, 0], atol=1e-9)


def test_unit_sphere_normalisation(variants):
    for shapes in variants.values():
        for shape in shapes:
            pts = np.concatenate([corners(b) for b in shape.leaf_boxes()])
            assert np.linalg.norm(pts, axis=1).max() == pytest.approx(1.0, abs=1e-9)
            np.testing.assert_allclose((pts.min(0) + pts.max(0)) / 2, 0, atol=1e-9)


def test_x_stretchers_rotated_45_degrees_about_y(variants):
    base = variants["chair"][3 * 3].root.children[-1]  # back 0, leg 0, stretcher X, arm 0
    bars = [c for c in base.children if c.label == "bar_stretcher"]
    assert len(bars) == 2
    for bar in bars:
        w, x, y, z = bar.quat
        assert x == pytest.approx(0) and z == pytest.approx(0)
        assert 2 * np.degrees(np.arccos(w)) == pytest.approx(45)
    assert bars[0].quat[2] == pytest.approx(-bars[1].quat[2])


def test_plausible_layout(variants):
    """Legs on the floor under the seat, back on the seat's rear, arms at the sides over the seat,
    and no two axis-aligned leaves overlapping by more than a touch."""
    for kind, shapes in variants.items():
        for v, shape in enumerate(shapes):
            boxes = {}
            for path, part in shape.walk():
                if part.is_leaf:
                    c = corners(part.box)
                    boxes.setdefault(path.rsplit("/", 1)[1], []).append((c.min(0), c.max(0), part))
            (seat_lo, seat_hi, _), = boxes["chair_seat"]
            for lo, hi, _ in boxes.get("leg", []):
                assert hi[1] == pytest.approx(seat_lo[1]) and lo[1] < seat_lo[1]
                assert (lo[[0, 2]] >= seat_lo[[0, 2]] - 1e-9).all() and (hi[[0, 2]] <= seat_hi[[0, 2]] + 1e-9).all()
            for label in ("back_single_surface", "back_frame_vertical_bar", "back_surface_vertical_bar"):
                for lo, hi, _ in boxes.get(label, []):
                    assert lo[1] == pytest.approx(seat_hi[1]) and lo[2] >= seat_lo[2] - 1e-9
            for lo, hi, _ in boxes.get("armrest", []) + boxes.get("armsupport", []):
                assert lo[1] >= seat_hi[1] - 1e-9 and seat_lo[0] - 1e-9 <= lo[0] and hi[0] <= seat_hi[0] + 1e-9
            upright = [(lo, hi) for items in boxes.values() for lo, hi, p in items
                       if np.allclose(np.abs(p.quat), [1, 0, 0, 0])]
            for i in range(len(upright)):
                for j in range(i + 1, len(upright)):
                    overlap = np.minimum(upright[i][1], upright[j][1]) - np.maximum(upright[i][0], upright[j][0])
                    assert (overlap < 1e-9).any(), (kind, v, i, j)


def test_seeded_params():
    assert source_params(0, "chair", 3) == source_params(0, "chair", 3)
    assert source_params(0, "chair", 3) != source_params(1, "chair", 3)
    assert source_params(0, "chair", 3) != source_params(0, "sofa", 3)
    a = build_shape("chair", source_params(0, "chair", 3), 50)
    b = build_shape("chair", source_params(0, "chair", 3), 50)
    assert all(np.array_equal(p.box, q.box) for p, q in zip(a.parts(), b.parts()))
    assert SourceParams.from_dict(source_params(0, "stool", 2).to_dict()) == source_params(0, "stool", 2)


def test_param_ranges():
    rng = np.random.default_rng(0)
    draws = [sample_params(rng) for _ in range(500)]
    for name, (lo, hi) in RANGES.items():
        values = np.array([getattr(d, name) for d in draws])
        assert lo <= values.min() and values.max() <= hi and values.max() - values.min() > 0.8 * (hi - lo)
    for d in draws:
        assert d.seat_width - 0.1 <= d.back_width <= d.seat_width


def test_delta_round_trip_within_a_block(variants, one_torch_thread):
    rng = np.random.default_rng(0)
    for shapes in variants.values():
        for a, b in rng.integers(NUM_VARIANTS, size=(8, 2)):
            assert shapes_equal(apply_delta(shapes[a], compute_delta(shapes[a], shapes[b])).root, shapes[b].root)


def test_bad_arguments():
    p = source_params(0, "chair", 0)
    with pytest.raises(ValueError, match="kind"):
        build_shape("table", p, 0)
    with pytest.raises(ValueError, match="variant"):
        build_shape("chair", p, -1)
    with pytest.raises(ValueError, match="kind"):
        source_params(0, "bench", 0)
