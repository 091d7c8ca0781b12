"""The box and point renderer: sizes, coverage, occlusion, colours, determinism."""
import numpy as np
import pytest

from imaging.camera import Camera
from imaging.render import (CYLINDER, ROUNDED, label_color, rasterize_boxes, render_boxes, render_mask,
                            render_points, render_shape)
from structedit.taxonomy import load_taxonomy
from imaging_fixtures import box, single_box_shape, tiny_chair

FRONT = Camera(azimuth=0, elevation=0, distance=3.2, fov=40)


def test_render_shape_size_dtype_and_not_blank():
    image = render_shape(tiny_chair(), size=64)
    assert image.shape == (64, 64, 3) and image.dtype == np.uint8
    foreground = (image != 255).any(-1)
    assert 0.05 < foreground.mean() < 0.8


def test_render_is_deterministic():
    a = render_shape(tiny_chair(), Camera(azimuth=123, elevation=-10), size=48, colors="shaded")
    b = render_shape(tiny_chair(), Camera(azimuth=123, elevation=-10), size=48, colors="shaded")
    assert np.array_equal(a, b)


def test_front_box_mask_is_the_projected_front_face():
    # front face at z = 0.2 is 3.0 from the eye; only that face is visible straight on
    mask = render_mask(single_box_shape([0, 0, 0], [0.8, 0.6, 0.4]), FRONT, size=128)
    f = FRONT.focal(128)
    half_w, half_h = 0.4 / 3.0 * f, 0.3 / 3.0 * f
    centers = np.arange(128) + 0.5
    cols = np.abs(centers - 64) <= half_w
    rows = np.abs(centers - 64) <= half_h
    expected = rows[:, None] & cols[None, :]
    assert np.array_equal(mask, expected)


def test_near_box_occludes_far_box_whatever_the_order():
    near = box([0, 0, 0.6], [0.3, 0.3, 0.3])
    far = box([0, 0, -0.6], [1.0, 1.0, 0.3])
    red, blue = [255, 0, 0], [0, 0, 255]
    for boxes, colors in (([near, far], [red, blue]), ([far, near], [blue, red])):
        image = render_boxes(np.stack(boxes), np.array(colors), FRONT, size=64, ambient=1.0, edges=False,
                             supersample=1)
        assert tuple(image[32, 32]) == (255, 0, 0)  # the near box at the centre
        assert tuple(image[32, 24]) == (0, 0, 255)  # the far box around it


def test_rasterize_depth_is_distance_to_front_face():
    fragments = rasterize_boxes(box([0, 0, 0], [0.5, 0.5, 0.5])[None], FRONT, 33)
    assert fragments.depth[16, 16] == pytest.approx(3.2 - 0.25, abs=1e-6)
    assert np.allclose(fragments.normal[16, 16], [0, 0, 1])
    assert fragments.index[0, 0] == -1 and np.isinf(fragments.depth[0, 0])


def test_cylinder_and_rounded_parts_lie_inside_their_box():
    shape = single_box_shape([0, 0, 0], [0.3, 1.2, 0.3])
    cam = Camera(azimuth=30, elevation=25)
    full = render_mask(shape, cam, 64)
    for kind in (CYLINDER, ROUNDED):
        mask = render_mask(shape, cam, 64, kinds=np.array([kind]))
        assert mask.sum() > 0.5 * full.sum() and mask.sum() < full.sum()
        assert not (mask & ~full).any()


def test_semantic_colours_distinct_and_deterministic():
    tax = load_taxonomy("synthetic")
    colors = np.stack([label_color(p, tax) for p in tax.paths]).astype(float)
    gaps = np.linalg.norm(colors[:, None] - colors[None], axis=-1) + np.eye(len(colors)) * 1e9
    assert gaps.min() > 25
    assert np.array_equal(label_color("chair/chair_seat", tax), label_color("chair/chair_seat", tax))
    assert label_color("not/in/taxonomy").dtype == np.uint8


def test_semantic_render_uses_several_colours_and_rgb_option_one():
    semantic = render_shape(tiny_chair(), size=64, edges=False, supersample=1)
    uniform = render_shape(tiny_chair(), size=64, colors=(200, 50, 50), edges=False, supersample=1)
    fg = (uniform != 255).any(-1)
    hue = lambda im: np.round(im[fg] / np.maximum(im[fg].max(1, keepdims=True), 1) * 8)
    assert len(np.unique(hue(semantic), axis=0)) > len(np.unique(hue(uniform), axis=0))


def test_background_colour_and_image():
    shape = tiny_chair()
    grey = render_shape(shape, size=32, background=(10, 20, 30))
    assert tuple(grey[0, 0]) == (10, 20, 30)
    texture = np.random.default_rng(0).integers(0, 255, (50, 70, 3), dtype=np.uint8)
    textured = render_shape(shape, size=32, background=texture, supersample=1)
    assert textured.shape == (32, 32, 3) and not np.array_equal(textured[0, 0], grey[0, 0])
    with pytest.raises(ValueError):
        render_shape(shape, size=32, colors="rainbow")


def test_render_points_depth_order_and_colours():
    points = np.array([[0, 0, 0.5], [0, 0, -0.5]])
    colors = np.array([[255, 0, 0], [0, 255, 0]], dtype=np.uint8)
    for order in ([0, 1], [1, 0]):
        image = render_points(points[order], colors[order], FRONT, size=32, radius=3, supersample=1)
        assert tuple(image[16, 16]) == (255, 0, 0)
    cloud = np.random.default_rng(0).normal(size=(500, 3)) * 0.3
    default = render_points(cloud, size=40)
    assert default.shape == (40, 40, 3) and (default != 255).any(-1).mean() > 0.05
    assert np.array_equal(default, render_points(cloud, size=40))


def test_camera_projects_origin_to_centre_and_rejects_bad_values():
    uv, depth = Camera(azimuth=77, elevation=33, distance=2.5).project(np.zeros((1, 3)), 100)
    assert np.allclose(uv, 50) and depth[0] == pytest.approx(2.5)
    for bad in (dict(elevation=90), dict(distance=0), dict(fov=0)):
        with pytest.raises(ValueError):
            Camera(**bad)
