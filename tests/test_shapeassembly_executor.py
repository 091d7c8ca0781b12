"""ShapeAssembly: the parser's errors and the executor's semantics, on programs the tests write."""

import numpy as np
import pytest

from structedit.shapeassembly import ProgramError, execute_program, parse_program
from structedit.shapeassembly.executor import min_rotation

from shapeassembly_fixtures import CHAIR


def run(body: str, bbox=(1.0, 2.0, 1.0), extra: str = ""):
    """Execute a one-block program (plus ``extra`` blocks); {name: leaf}."""
    text = f"Assembly Program_0 {{\n\tbbox = Cuboid({bbox[0]}, {bbox[1]}, {bbox[2]}, True)\n"
    text += "".join(f"\t{line.strip()}\n" for line in body.strip().splitlines()) + "}\n" + extra
    result = execute_program(parse_program(text, "test.txt"))
    return {"/".join(leaf.path): leaf for leaf in result.leaves}, result


def corner_world(leaf, q):
    return leaf.center + leaf.axes @ ((np.asarray(q) - 0.5) * leaf.size)


# -- parser ---------------------------------------------------------------------------------------

@pytest.mark.parametrize("text, line, words", [
    ("Assembly Program_0 {\n\tbbox = Cuboid(1, 1, 1, True)\n\tjump(a)\n}\n", 3, "not a declaration or a command"),
    ("Assembly Program_0 {\n\tbbox = Cuboid(1, 1, 1, True)\n\ta = Cuboid(1, x, 1, True)\n}\n", 3, "not a number"),
    ("Assembly Program_0 {\n\tbbox = Cuboid(1, 1, 1, True)\n\ta = Cuboid(1, 0, 1, True)\n}\n", 3, "<= 0"),
    ("Assembly Program_0 {\n\tbbox = Cuboid(1, 1, 1, True)\n\ta = Cuboid(1, 1, 1, Yes)\n}\n", 3, "True or False"),
    ("Assembly Program_0 {\n\tbbox = Cuboid(1, 1, 1, True)\n\ta = Cuboid(1, 1, 1, True)\n"
     "\tattach(a, bbox, 0, 0, 0)\n}\n", 4, "attach takes 8 arguments"),
    ("Assembly Program_0 {\n\tbbox = Cuboid(1, 1, 1, True)\n\ta = Cuboid(1, 1, 1, True)\n"
     "\tsqueeze(a, bbox, bbox, up, 0, 0)\n}\n", 4, "squeeze face"),
    ("Assembly Program_0 {\n\tbbox = Cuboid(1, 1, 1, True)\n\ta = Cuboid(1, 1, 1, True)\n\treflect(a, W)\n}\n",
     4, "axis must be X, Y or Z"),
    ("Assembly Program_0 {\n\tbbox = Cuboid(1, 1, 1, True)\n\ta = Cuboid(1, 1, 1, True)\n"
     "\ttranslate(a, X, 1.5, 0.5)\n}\n", 4, "must be an integer"),
    ("Assembly Program_0 {\n\ta = Cuboid(1, 1, 1, True)\n}\n", 2, "must be 'bbox = Cuboid"),
    ("Assembly Program_0 {\n\tbbox = Cuboid(1, 1, 1, True)\n", 1, "no closing"),
    ("bbox = Cuboid(1, 1, 1, True)\n", 1, "expected 'Assembly"),
    ("Assembly Program_0 {\n\tbbox = Cuboid(1, 1, 1, True)\n\tProgram_1 = Cuboid(1, 1, 1, True)\n}\n", 3,
     "has no block Program_1"),
    ("Assembly Program_0 {\n\tbbox = Cuboid(1, 1, 1, True)\n\tProgram_1 = Cuboid(1, 1, 1, True)\n}\n"
     "Assembly Program_1 {\n\tbbox = Cuboid(1, 1, 1, True)\n\tProgram_1 = Cuboid(1, 1, 1, True)\n}\n", 7,
     "expanded twice"),
])
def test_malformed_programs_name_the_file_and_line(text, line, words):
    with pytest.raises(ProgramError) as info:
        parse_program(text, "bad.txt")
    message = str(info.value)
    assert message.startswith(f"bad.txt:{line}: ") and words in message and "\n" not in message


@pytest.mark.parametrize("body, line, words", [
    ("a = Cuboid(1, 1, 1, True)\nattach(a, ghost, 0, 0, 0, 0, 0, 0)", 4, "no cuboid ghost"),
    ("a = Cuboid(1, 1, 1, True)\nattach(bbox, a, 0, 0, 0, 0, 0, 0)", 4, "bbox cannot be moved"),
    ("a = Cuboid(1, 1, 1, True)\nreflect(bbox, X)", 4, "bbox cannot be copied"),
])
def test_execution_errors_name_the_line(body, line, words):
    with pytest.raises(ProgramError, match=rf"^test.txt:{line}: block Program_0: .*{words}"):
        run(body)


def test_blank_lines_and_comments_are_skipped():
    text = "# a comment\nAssembly Program_0 {\n\n\tbbox = Cuboid(1, 1, 1, True)\n\ta = Cuboid(0.5, 0.5, 0.5, True)\n}\n"
    assert [b.name for b in parse_program(text).blocks.values()] == ["Program_0"]


# -- commands -------------------------------------------------------------------------------------

def test_first_attach_translates_onto_the_target_point():
    leaves, _ = run("a = Cuboid(0.2, 0.4, 0.2, False)\nattach(a, bbox, 0.5, 0.0, 0.5, 0.25, 0.0, 0.75)")
    a = leaves["a"]
    np.testing.assert_allclose(a.center, [-0.25, -1.0 + 0.2, 0.25])  # bottom centre on the floor y = -H/2
    np.testing.assert_allclose(a.size, [0.2, 0.4, 0.2])
    np.testing.assert_allclose(a.axes, np.eye(3))


def test_free_squeeze_stretches_between_floor_and_seat():
    leaves, _ = run("""
        seat = Cuboid(1.0, 0.1, 1.0, True)
        leg = Cuboid(0.1, 0.3, 0.1, False)
        attach(seat, bbox, 0.5, 0.0, 0.5, 0.5, 0.5, 0.5)
        squeeze(leg, bbox, seat, bot, 0.1, 0.1)""")
    leg = leaves["leg"]
    np.testing.assert_allclose(leg.size[1], 1.0, atol=1e-9)  # floor -1 to the seat's underside 0
    np.testing.assert_allclose(corner_world(leg, [0.5, 0, 0.5]), [-0.4, -1.0, -0.4], atol=1e-9)
    np.testing.assert_allclose(corner_world(leg, [0.5, 1, 0.5]), [-0.4, 0.0, -0.4], atol=1e-6)


def test_aligned_squeeze_keeps_its_length_below_a_small_gap_and_closes_a_large_one():
    body = """
        seat = Cuboid(1.0, 0.1, 1.0, True)
        leg = Cuboid(0.1, {h}, 0.1, True)
        attach(seat, bbox, 0.5, 0.0, 0.5, 0.5, 0.5, 0.5)
        squeeze(leg, bbox, seat, bot, 0.5, 0.5)"""
    small, _ = run(body.format(h=0.97))  # gap 0.03 < 5% of the largest dim (1.0): left open
    np.testing.assert_allclose(small["leg"].size[1], 0.97)
    np.testing.assert_allclose(small["leg"].center[1], -1.0 + 0.97 / 2)
    large, _ = run(body.format(h=0.5))  # gap 0.5: the leg grows to the seat, its bottom stays
    leg = large["leg"]
    assert leg.size[1] > 0.9 and corner_world(leg, [0.5, 0, 0.5])[1] == pytest.approx(-1.0)
    np.testing.assert_allclose(leg.axes, np.eye(3))  # aligned cuboids never rotate


def test_second_attach_of_a_free_cuboid_rotates_about_the_first_point():
    leaves, _ = run("""
        bar = Cuboid(0.1, 1.0, 0.1, False)
        attach(bar, bbox, 0.5, 0.0, 0.5, 0.5, 0.0, 0.5)
        attach(bar, bbox, 0.5, 1.0, 0.5, 0.9, 0.5, 0.5)""")
    bar = leaves["bar"]
    np.testing.assert_allclose(corner_world(bar, [0.5, 0, 0.5]), [0, -1, 0], atol=1e-9)
    np.testing.assert_allclose(corner_world(bar, [0.5, 1, 0.5]), [0.4, 0, 0], atol=1e-6)
    np.testing.assert_allclose(bar.axes.T @ bar.axes, np.eye(3), atol=1e-9)
    assert np.linalg.det(bar.axes) == pytest.approx(1.0)


def test_reflect_mirrors_about_the_block_centre_and_names_the_copy():
    leaves, _ = run("""
        a = Cuboid(0.2, 0.2, 0.2, False)
        b = Cuboid(0.3, 0.3, 0.3, True)
        attach(a, bbox, 0.5, 0.5, 0.5, 0.1, 0.3, 0.8)
        reflect(a, X)""")
    assert set(leaves) == {"a", "b", "cube2"}
    np.testing.assert_allclose(leaves["cube2"].center, leaves["a"].center * [-1, 1, 1])
    assert leaves["cube2"].made_by == "reflect" and leaves["cube2"].source == "a"


def test_translate_makes_evenly_spaced_copies():
    leaves, _ = run("""
        a = Cuboid(0.1, 0.1, 0.1, True)
        attach(a, bbox, 0.5, 0.5, 0.5, 0.1, 0.5, 0.5)
        translate(a, X, 4, 0.8)""")
    xs = [leaves[n].center[0] for n in ("a", "cube1", "cube2", "cube3", "cube4")]
    np.testing.assert_allclose(np.diff(xs), 0.2)  # step D * frac / n = 1.0 * 0.8 / 4
    np.testing.assert_allclose(xs[-1] - xs[0], 0.8)


def test_sub_programs_are_placed_on_their_cuboid_and_reflected_ones_flipped():
    leaves, result = run("""
        Program_1 = Cuboid(0.4, 1.0, 0.4, True)
        attach(Program_1, bbox, 0.5, 0.0, 0.5, 0.2, 0.0, 0.5)
        reflect(Program_1, X)""", extra="""Assembly Program_1 {
\tbbox = Cuboid(0.4, 1.0, 0.4, True)
\tpost = Cuboid(0.1, 1.0, 0.1, False)
\tattach(post, bbox, 0.5, 0.0, 0.5, 0.0, 0.0, 0.5)
}
""")
    post, mirrored = leaves["Program_1/post"], leaves["cube1/post"]
    np.testing.assert_allclose(post.center, [-0.3 - 0.2, -0.5, 0.0])  # block at x = -0.3, post at its left edge
    np.testing.assert_allclose(mirrored.center, post.center * [-1, 1, 1])
    assert mirrored.flip == "X" and np.linalg.det(mirrored.axes) == pytest.approx(1.0)
    assert [c.program for c in result.root.children] == ["Program_1", "Program_1"]
    assert [len(c.children) for c in result.root.children] == [1, 1]


def test_a_hierarchy_of_sub_programs_is_returned():
    result = execute_program(parse_program(CHAIR, "chair.txt"))
    assert [c.cuboid.name for c in result.root.children] == ["Program_1", "seat", "back", "arm", "cube4"]
    base = result.root.children[0]
    assert base.program == "Program_1" and len(base.children) == 4 and all(c.is_leaf for c in base.children)
    assert len(result.leaves) == 8 and result.leaves[0].path == ("seat",)  # blocks breadth-first


def test_min_rotation_turns_u_onto_v():
    rng = np.random.default_rng(1)
    for _ in range(20):
        u, v = rng.standard_normal(3), rng.standard_normal(3)
        m = min_rotation(u, v)
        np.testing.assert_allclose(m @ (u / np.linalg.norm(u)), v / np.linalg.norm(v), atol=1e-9)
        np.testing.assert_allclose(m @ m.T, np.eye(3), atol=1e-9)
