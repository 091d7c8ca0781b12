"""Edit-transfer tuples: the variant rule per column and the sampling constraints."""
import pytest

from structedit.shape import shapes_equal
from structedit.synthetic import build_shape, decode_variant, encode_variant, first_identical_variant, source_params
from structedit.synthetic.transfer import (COLUMNS, column_filename, column_kinds, sample_tuples,
                                           transfer_variant)

TEST_SOURCES = range(150, 200)


def v(back, leg, stretcher, arm):
    return encode_variant({"back": back, "leg": leg, "stretcher": stretcher, "arm": arm})


def test_column_names():
    assert column_kinds("chair->sofa") == ("chair", "sofa")
    assert column_kinds("stool") == ("stool", "stool")
    assert column_filename("chair->stool") == "chair_to_stool.txt"
    with pytest.raises(ValueError, match="column"):
        column_kinds("sofa->chair")


def test_within_kind_transfer_is_the_same_variant_switch():
    for kind in ("chair", "sofa", "stool"):
        for a, b in [(0, 95), (v(1, 0, 2, 1), v(1, 1, 2, 1)), (5, 5)]:
            assert transfer_variant(kind, kind, a, b, a) == b


def test_chair_to_sofa_carries_what_shows_on_a_sofa():
    a, c = v(0, 0, 0, 0), v(0, 0, 0, 0)
    # the leg index also resizes seat, back and arms, which a sofa has; the stretchers it has not
    assert transfer_variant("chair", "sofa", a, v(2, 1, 3, 1), c) == v(2, 1, 0, 1)
    assert transfer_variant("chair", "sofa", a, v(0, 0, 3, 0), c) == c  # stretchers only: identity
    # with a C of another variant, unchanged components stay as C's
    assert transfer_variant("chair", "sofa", v(1, 0, 0, 0), v(1, 0, 0, 2), v(3, 1, 2, 1)) == v(3, 1, 2, 2)


def test_cross_kind_transfer_is_the_variant_switch_on_the_target_geometry():
    """Up to sub-indices the target kind ignores, D is C's source with B's variant (the original's list)."""
    for target in ("sofa", "stool"):
        for a in range(0, 96, 7):
            for b in range(96):
                d = transfer_variant("chair", target, a, b, a)
                assert first_identical_variant(target, d) == first_identical_variant(target, b)


def test_chair_to_stool_carries_only_the_base():
    a = v(1, 0, 1, 1)
    assert transfer_variant("chair", "stool", a, v(3, 1, 2, 0), a) == v(1, 1, 2, 1)
    assert transfer_variant("chair", "stool", a, v(3, 0, 1, 2), a) == a


@pytest.mark.parametrize("column", COLUMNS)
def test_sampled_tuples_follow_the_rules(column):
    src, tgt = column_kinds(column)
    tuples = sample_tuples(column, TEST_SOURCES, seed=0, n=300)
    assert len(tuples) == len(set(tuples)) == 300
    assert tuples == sample_tuples(column, TEST_SOURCES, seed=0, n=300)
    assert tuples != sample_tuples(column, TEST_SOURCES, seed=1, n=300)
    identity = 0
    for a, b, c, d in tuples:
        assert a // 96 == b // 96 and c // 96 == d // 96 and a // 96 != c // 96
        assert a // 96 in TEST_SOURCES and c // 96 in TEST_SOURCES
        assert a % 96 == c % 96
        assert d % 96 == transfer_variant(src, tgt, a % 96, b % 96, c % 96)
        if src == tgt:
            assert d % 96 == b % 96
            assert first_identical_variant(src, a % 96) != first_identical_variant(src, b % 96)
        else:
            assert a != b
            sa, sd = decode_variant(a % 96), decode_variant(d % 96)
            kept = ("stretcher",) if tgt == "sofa" else ("back", "arm")
            assert all(sd[k] == sa[k] for k in kept)
        identity += first_identical_variant(tgt, c % 96) == first_identical_variant(tgt, d % 96)
    assert (identity > 0) == (src != tgt)


def test_too_few_test_sources_give_no_tuples():
    assert sample_tuples("chair", [7], seed=0, n=10) == []


def test_identity_mapped_tuple_is_geometrically_the_source():
    """A chair edit that only changes stretchers, sent to a sofa, leaves the sofa as it is."""
    tuples = sample_tuples("chair->sofa", TEST_SOURCES, seed=0, n=300)
    a, b, c, d = next(t for t in tuples if all(decode_variant(t[0] % 96)[k] == decode_variant(t[1] % 96)[k]
                                               for k in ("back", "leg", "arm")))
    params = source_params(0, "sofa", c // 96)
    assert shapes_equal(build_shape("sofa", params, c % 96).root, build_shape("sofa", params, d % 96).root)
    assert not shapes_equal(build_shape("chair", source_params(0, "chair", a // 96), a % 96).root,
                            build_shape("chair", source_params(0, "chair", b // 96), b % 96).root)
