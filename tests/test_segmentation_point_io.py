"""Point-cloud and mesh files: every cloud format round-trips its points, normals, colours and extra
properties; meshes are sampled; bad files give one-line errors."""
import struct

import numpy as np
import pytest

from segmentation.point_io import (CloudFormat, PointCloud, PointCloudError, check_points, concatenate,
                                   output_suffix, read_cloud, write_cloud)
from structedit.errors import InputError


def make_cloud(n=300, seed=0) -> PointCloud:
    rng = np.random.default_rng(seed)
    normals = rng.normal(size=(n, 3))
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    return PointCloud(rng.normal(size=(n, 3)), normals, rng.integers(0, 256, (n, 3)).astype(np.uint8),
                      {"label": rng.integers(0, 7, n).astype(np.int32), "confidence": rng.random(n).astype(np.float32)})


@pytest.mark.parametrize("encoding", ["ascii", "binary_little_endian", "binary_big_endian"])
def test_ply_round_trip_keeps_everything(tmp_path, encoding):
    cloud = make_cloud()
    path = tmp_path / "c.ply"
    write_cloud(cloud, path, CloudFormat(kind="ply", encoding=encoding))
    back = read_cloud(path)
    assert back.format.encoding == encoding
    np.testing.assert_allclose(back.points, cloud.points, atol=1e-6)
    np.testing.assert_allclose(back.normals, cloud.normals, atol=1e-6)
    np.testing.assert_array_equal(back.colors, cloud.colors)
    np.testing.assert_array_equal(back.properties["label"], cloud.properties["label"])
    assert back.properties["label"].dtype == np.int32
    np.testing.assert_allclose(back.properties["confidence"], cloud.properties["confidence"], atol=1e-6)
    write_cloud(back, tmp_path / "again.ply")  # its own format, remembered
    assert read_cloud(tmp_path / "again.ply").format.encoding == encoding


def test_reads_handwritten_ascii_ply_with_rgb_names_and_an_empty_face_element(tmp_path):
    text = ("ply\nformat ascii 1.0\ncomment by hand\nelement vertex 3\nproperty float x\nproperty float y\n"
            "property float z\nproperty uchar r\nproperty uchar g\nproperty uchar b\nproperty int part\n"
            "element face 0\nproperty list uchar int vertex_indices\nend_header\n"
            "0 0 0 255 0 0 1\n1 0 0 0 255 0 2\n0 1 0 0 0 255 3\n")
    (tmp_path / "h.ply").write_text(text)
    cloud = read_cloud(tmp_path / "h.ply")
    np.testing.assert_array_equal(cloud.points, [[0, 0, 0], [1, 0, 0], [0, 1, 0]])
    np.testing.assert_array_equal(cloud.colors, [[255, 0, 0], [0, 255, 0], [0, 0, 255]])
    np.testing.assert_array_equal(cloud.properties["part"], [1, 2, 3])


def test_reads_handwritten_big_endian_ply(tmp_path):
    header = b"ply\nformat binary_big_endian 1.0\nelement vertex 2\nproperty double x\nproperty double y\nproperty double z\nend_header\n"
    (tmp_path / "b.ply").write_bytes(header + struct.pack(">6d", 1, 2, 3, 4, 5, 6))
    cloud = read_cloud(tmp_path / "b.ply")
    np.testing.assert_array_equal(cloud.points, [[1, 2, 3], [4, 5, 6]])
    assert cloud.format.point_dtype == "float64"


@pytest.mark.parametrize("columns,expect", [(3, (None, None)), (6, ("normals", None)), (9, ("normals", "colors"))])
def test_xyz_columns_are_interpreted_and_written_back(tmp_path, columns, expect):
    cloud = make_cloud()
    table = np.concatenate([cloud.points, cloud.normals, cloud.colors], axis=1)[:, :columns]
    np.savetxt(tmp_path / "c.xyz", table, fmt="%.10g")
    back = read_cloud(tmp_path / "c.xyz")
    np.testing.assert_allclose(back.points, cloud.points, atol=1e-8)
    assert (back.normals is not None) == (expect[0] == "normals")
    assert (back.colors is not None) == (expect[1] == "colors")
    write_cloud(back, tmp_path / "out.xyz")
    assert np.loadtxt(tmp_path / "out.xyz").shape == (len(cloud), columns)


def test_pts_with_count_line_intensity_and_colours(tmp_path):
    rows = ["3", "0 0 0 -120 10 20 30", "1 0 0 5 40 50 60", "0 1 0 7 70 80 90"]
    (tmp_path / "s.pts").write_text("\n".join(rows) + "\n")
    cloud = read_cloud(tmp_path / "s.pts")
    np.testing.assert_array_equal(cloud.colors, [[10, 20, 30], [40, 50, 60], [70, 80, 90]])
    np.testing.assert_array_equal(cloud.properties["intensity"], [-120, 5, 7])
    write_cloud(cloud, tmp_path / "o.pts")
    assert (tmp_path / "o.pts").read_text().split("\n") == rows + [""]


def test_plain_and_commented_text_read_alike_and_write_as_savetxt_would(tmp_path, monkeypatch):
    """Numbers alone take numpy's reader, comments and commas the line-by-line one: one result;
    the writer's text is np.savetxt's, beyond one formatting chunk too."""
    import segmentation.point_io as point_io

    rng = np.random.default_rng(3)
    table = np.concatenate([rng.normal(size=(40, 3)), rng.integers(0, 256, (40, 3))], axis=1)
    np.savetxt(tmp_path / "plain.xyz", table, fmt="%.9g")
    rows = [", ".join(f"{v:.9g}" for v in r) for r in table]
    (tmp_path / "noted.xyz").write_text("# scanner export\n" + "\n".join(rows[:20] + ["// half", ""] + rows[20:]) + "\n")
    plain, noted = read_cloud(tmp_path / "plain.xyz"), read_cloud(tmp_path / "noted.xyz")
    np.testing.assert_array_equal(plain.points, noted.points)
    np.testing.assert_array_equal(plain.colors, noted.colors)
    monkeypatch.setattr(point_io, "TEXT_CHUNK", 7)  # several chunks and a short last one
    write_cloud(plain, tmp_path / "out.xyz")
    np.savetxt(tmp_path / "want.xyz", table, fmt=["%.9g"] * 3 + ["%d"] * 3)
    assert (tmp_path / "out.xyz").read_bytes() == (tmp_path / "want.xyz").read_bytes()


def test_xyz_float_colours_in_unit_range(tmp_path):
    (tmp_path / "c.xyzrgb").write_text("0 0 0 1 0.5 0\n1 1 1 0 0 1\n")
    cloud = read_cloud(tmp_path / "c.xyzrgb")
    np.testing.assert_array_equal(cloud.colors, [[255, 128, 0], [0, 0, 255]])
    write_cloud(cloud, tmp_path / "o.xyzrgb")
    np.testing.assert_allclose(np.loadtxt(tmp_path / "o.xyzrgb")[:, 3:], [[1, 128 / 255, 0], [0, 0, 1]], atol=1e-6)


def test_npy_round_trip_keeps_dtype(tmp_path):
    points = np.random.default_rng(0).normal(size=(50, 3)).astype(np.float32)
    np.save(tmp_path / "p.npy", points)
    cloud = read_cloud(tmp_path / "p.npy")
    write_cloud(cloud, tmp_path / "o.npy")
    out = np.load(tmp_path / "o.npy")
    assert out.dtype == np.float32
    np.testing.assert_array_equal(out, points)


def test_npz_keys_round_trip(tmp_path):
    cloud = make_cloud(40)
    np.savez(tmp_path / "c.npz", xyz=cloud.points, normals=cloud.normals, colors=cloud.colors,
             label=cloud.properties["label"], scale=np.float64(2.5))
    back = read_cloud(tmp_path / "c.npz")
    np.testing.assert_array_equal(back.properties["label"], cloud.properties["label"])
    write_cloud(back, tmp_path / "o.npz")
    out = np.load(tmp_path / "o.npz")
    assert set(out.files) == {"xyz", "normals", "colors", "label", "scale"}
    np.testing.assert_array_equal(out["xyz"], cloud.points)
    assert float(out["scale"]) == 2.5


def test_pcd_without_open3d_names_the_extra(tmp_path):
    try:
        import open3d  # noqa: F401
        pytest.skip("open3d is installed")
    except ImportError:
        pass
    (tmp_path / "c.pcd").write_text("# .PCD v0.7\n")
    with pytest.raises(PointCloudError, match=r"pip install 'structedit-toolkit\[open3d\]'"):
        read_cloud(tmp_path / "c.pcd")


class FakeOpen3d:
    """The part of open3d's API that ``point_io`` calls, storing clouds as .npz behind a .pcd
    name: it checks our wiring (frames, normals, colours scaled to [0, 1], atomic writes), not PCD."""

    class utility:
        Vector3dVector = staticmethod(lambda a: np.asarray(a, dtype=np.float64))

    class geometry:
        class PointCloud:
            def __init__(self, points=None):
                self.points = np.zeros((0, 3)) if points is None else points
                self.normals = np.zeros((0, 3))
                self.colors = np.zeros((0, 3))

            def has_normals(self):
                return len(self.normals) > 0

            def has_colors(self):
                return len(self.colors) > 0

    class io:
        @staticmethod
        def write_point_cloud(path, pc):
            with open(path, "wb") as f:
                np.savez(f, points=pc.points, normals=pc.normals, colors=pc.colors)
            return True

        @staticmethod
        def read_point_cloud(path, format):
            assert format == "pcd"
            pc = FakeOpen3d.geometry.PointCloud()
            with np.load(path) as z:
                pc.points, pc.normals, pc.colors = z["points"], z["normals"], z["colors"]
            return pc


def test_pcd_round_trip_through_open3d(tmp_path, monkeypatch):
    monkeypatch.setitem(__import__("sys").modules, "open3d", FakeOpen3d)
    cloud = make_cloud(50)
    write_cloud(cloud, tmp_path / "c.pcd")
    assert [p.name for p in tmp_path.iterdir()] == ["c.pcd"]
    back = read_cloud(tmp_path / "c.pcd")
    assert back.format.kind == "pcd"
    np.testing.assert_allclose(back.points, cloud.points)
    np.testing.assert_allclose(back.normals, cloud.normals)
    np.testing.assert_array_equal(back.colors, cloud.colors)


@pytest.mark.parametrize("name,content,error,match", [
    ("missing.ply", None, FileNotFoundError, "no such file"),
    ("c.ply2", b"v 0 0 0\n", PointCloudError, "unsupported point-cloud format"),
    ("empty.ply", b"", PointCloudError, "empty"),
    ("junk.ply", b"hello world\n", PointCloudError, "not a PLY file"),
    ("short.ply", b"ply\nformat binary_little_endian 1.0\nelement vertex 10\nproperty float x\n"
                  b"property float y\nproperty float z\nend_header\n\x00\x00", PointCloudError, "truncated"),
    ("nov.ply", b"ply\nformat ascii 1.0\nelement face 0\nend_header\n", PointCloudError, "no vertex"),
    ("noz.ply", b"ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\nend_header\n1 2\n",
     PointCloudError, "lack"),
    ("short.xyz", b"0 0\n", PointCloudError, "a point needs at least 3"),
    ("junk.obj", b"\x00\x01garbage", PointCloudError, "junk.obj"),
    ("flat.stl", b"solid s\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\nvertex 2 0 0\n"
                 b"endloop\nendfacet\nendsolid s\n", PointCloudError, "no area"),
    ("words.xyz", b"1 2 3\n4 five 6\n", PointCloudError, "not a number"),
    ("ragged.xyz", b"1 2 3\n4 5\n", PointCloudError, "same number"),
    ("bad.npy", b"\x93NUMPY garbage", PointCloudError, "corrupt NPY"),
])
def test_bad_files_give_one_clear_error(tmp_path, name, content, error, match):
    path = tmp_path / name
    if content is not None:
        path.write_bytes(content)
    with pytest.raises(error, match=match) as info:
        read_cloud(path)
    assert "\n" not in str(info.value) and name in str(info.value)
    assert isinstance(info.value, (InputError, OSError))


@pytest.mark.parametrize("array,match", [
    (np.zeros((0, 3)), "no points"),
    (np.zeros((100, 3)), "only 100 points"),
    (np.zeros((300, 2)), r"\(N, 3\)"),
    (np.zeros((300, 3, 1)), r"\(N, 3\)"),
    (np.where(np.arange(900).reshape(300, 3) == 31, np.nan, 0.0), "1 points have NaN"),
])
def test_check_points_rejects(array, match):
    with pytest.raises(PointCloudError, match=match):
        check_points(array, min_points=256)


def test_npy_of_wrong_rank_is_rejected(tmp_path):
    np.save(tmp_path / "flat.npy", np.zeros(30))
    with pytest.raises(PointCloudError, match="expected an"):
        read_cloud(tmp_path / "flat.npy")


def test_write_is_atomic_and_leaves_nothing_on_failure(tmp_path):
    cloud = make_cloud(10)
    with pytest.raises(OSError):
        write_cloud(cloud, tmp_path / "no_such_dir" / "c.ply")
    (tmp_path / "c.ply").write_text("old")
    bad = PointCloud(cloud.points, properties={"name": np.array(["abc"] * 10)})
    with pytest.raises(ValueError):
        write_cloud(bad, tmp_path / "c.ply")
    assert (tmp_path / "c.ply").read_text() == "old"
    assert [p.name for p in tmp_path.iterdir()] == ["c.ply"]


def test_subset_and_concatenate_keep_fields():
    cloud = make_cloud(20)
    parts = concatenate([cloud.subset(np.arange(5)), cloud.subset(np.arange(5, 20))])
    np.testing.assert_array_equal(parts.points, cloud.points)
    np.testing.assert_array_equal(parts.colors, cloud.colors)
    np.testing.assert_array_equal(parts.properties["label"], cloud.properties["label"])


def test_npz_with_one_array_or_unknown_keys(tmp_path):
    np.savez(tmp_path / "one.npz", whatever=np.ones((4, 3)))
    np.testing.assert_array_equal(read_cloud(tmp_path / "one.npz").points, np.ones((4, 3)))
    np.savez(tmp_path / "two.npz", a=np.zeros((2, 3)), b=np.zeros((2, 3)))
    with pytest.raises(PointCloudError, match="name the points array"):
        read_cloud(tmp_path / "two.npz")


def box_mesh():
    import trimesh

    mesh = trimesh.creation.box(extents=(2.0, 1.0, 0.5))
    mesh.visual.face_colors = np.tile([200, 30, 10, 255], (len(mesh.faces), 1))
    return mesh


@pytest.mark.parametrize("suffix", [".obj", ".off", ".stl", ".glb", ".ply"])
def test_meshes_are_sampled_on_their_surface(tmp_path, suffix):
    mesh = box_mesh()
    path = tmp_path / f"box{suffix}"
    mesh.export(path)
    cloud = read_cloud(path, points=3000, seed=4)
    assert len(cloud) == 3000 and cloud.format.kind == "ply" and cloud.format.mesh_points == 3000
    half = np.array([1.0, 0.5, 0.25])
    # every sample lies on the box surface, and area-weighted: the big faces (2 x 1) get most points
    assert np.allclose(np.abs(cloud.points).max(axis=0), half, atol=1e-6)
    on_face = np.isclose(np.abs(cloud.points), half, atol=1e-6)
    assert on_face.any(axis=1).all()
    share_big = on_face[:, 2].mean()  # the faces z = +-0.25 hold 2 * 2 of the 7 units of area
    assert abs(share_big - 4 / 7) < 0.05
    np.testing.assert_allclose(np.linalg.norm(cloud.normals, axis=1), 1, atol=1e-6)
    if suffix in (".obj", ".ply", ".glb"):  # formats whose trimesh export keeps the face colours
        assert cloud.colors is not None
    again = read_cloud(path, points=3000, seed=4)
    np.testing.assert_array_equal(again.points, cloud.points)
    assert not np.array_equal(read_cloud(path, points=3000, seed=5).points, cloud.points)
    assert output_suffix(path) == ".ply"


def test_gltf_scene_is_merged_with_its_transforms(tmp_path):
    import trimesh

    scene = trimesh.Scene()
    scene.add_geometry(box_mesh(), transform=trimesh.transformations.translation_matrix([10, 0, 0]))
    scene.export(tmp_path / "s.gltf")
    cloud = read_cloud(tmp_path / "s.gltf", points=500)
    assert len(cloud) == 500 and np.allclose(cloud.points[:, 0].mean(), 10, atol=0.1)


def test_obj_of_vertices_alone_is_a_cloud(tmp_path):
    (tmp_path / "v.obj").write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\n")
    cloud = read_cloud(tmp_path / "v.obj")
    assert len(cloud) == 4 and cloud.format.mesh_points == 0
    assert output_suffix(tmp_path / "c.xyz") == ".xyz"


def test_an_obj_that_is_not_utf8_is_read(tmp_path):
    box_mesh().export(tmp_path / "box.obj")
    text = (tmp_path / "box.obj").read_bytes()
    (tmp_path / "latin1.obj").write_bytes("# St\u00fchle von M\u00fcller\n".encode("latin-1") + text)
    np.testing.assert_array_equal(read_cloud(tmp_path / "latin1.obj", points=500).points,
                                  read_cloud(tmp_path / "box.obj", points=500).points)


@pytest.mark.parametrize("text", ["x y z\n{rows}", "\ufeff{rows}", "X,Y,Z\n{rows}", "{semicolons}"])
def test_text_with_a_header_a_byte_order_mark_or_semicolons(tmp_path, text):
    rows = np.random.default_rng(0).random((300, 3))
    body = "".join(f"{a} {b} {c}\n" for a, b, c in rows)
    semicolons = "".join(f"{a};{b};{c}\n" for a, b, c in rows)
    (tmp_path / "c.txt").write_bytes(text.format(rows=body, semicolons=semicolons).encode("utf-8"))
    np.testing.assert_allclose(read_cloud(tmp_path / "c.txt").points, rows)


def test_clouds_are_not_written_as_meshes(tmp_path):
    with pytest.raises(PointCloudError, match="not as a mesh"):
        write_cloud(make_cloud(5), tmp_path / "c.obj")


def _box_obj_lines(relative: bool) -> list[str]:
    """An OBJ of the box [0, 2] x [0, 1] x [0, 0.5] as six quads, its faces by absolute or relative indices."""
    corners = [(x, y, z) for x in (0, 2) for y in (0, 1) for z in (0, 0.5)]
    quads = [(1, 2, 4, 3), (5, 7, 8, 6), (1, 5, 6, 2), (3, 4, 8, 7), (1, 3, 7, 5), (2, 6, 8, 4)]
    lines = [f"v {x} {y} {z}" for x, y, z in corners]
    return lines + ["f " + " ".join(str(i - 9 if relative else i) for i in q) for q in quads]


def test_obj_with_relative_indices_tabs_and_uvs_is_read_right(tmp_path):
    """trimesh alone misreads the first two (all faces on the last vertices; nothing) and fails on the third."""
    expected = 2 * (2 * 1 + 2 * 0.5 + 1 * 0.5)  # the box's area: 7
    relative = "\n".join(_box_obj_lines(True)) + "\n"
    tabbed = "\n".join(line.replace(" ", "\t") for line in _box_obj_lines(False)) + "\n"
    uvs = "\n".join(_box_obj_lines(False)[:8] + [f"vt {u} {v}" for u in (0, 1) for v in (0, 1)]
                    + [" ".join(["f"] + [f"{i}/{1 + k}" for k, i in enumerate(q.split()[1:])])
                       for q in _box_obj_lines(False)[8:]]) + "\n"
    from segmentation.point_io import _load_mesh

    for name, text in (("relative", relative), ("tabs", tabbed), ("uvs", uvs)):
        (tmp_path / f"{name}.obj").write_text(text)
        assert np.isclose(_load_mesh(tmp_path / f"{name}.obj").area, expected), name
        cloud = read_cloud(tmp_path / f"{name}.obj", points=2000)
        assert np.allclose(cloud.points.min(axis=0), 0, atol=1e-6) and np.allclose(cloud.points.max(axis=0), [2, 1, 0.5])
        assert cloud.colors is None, name  # no colour in the file: none invented (trimesh's placeholder grey)


def test_an_obj_whose_relative_face_index_is_no_number_names_its_line(tmp_path):
    lines = _box_obj_lines(True)
    lines[9] = "f -a -7 -6 -5"
    (tmp_path / "bad.obj").write_text("\n".join(lines) + "\n")
    with pytest.raises(PointCloudError, match=r"bad.obj: line 10: a face index is not a whole number \('-a'\)"):
        read_cloud(tmp_path / "bad.obj")


def test_a_binary_ply_of_quads_and_triangles_is_fanned(tmp_path):
    corners = np.array([(x, y, z) for x in (0, 2) for y in (0, 1) for z in (0, 0.5)], dtype="<f4")
    quads = [(0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6)]
    triangles = [(0, 2, 6), (0, 6, 4), (1, 5, 7), (1, 7, 3)]  # the last two faces as two triangles each
    header = ("ply\nformat binary_little_endian 1.0\nelement vertex 8\nproperty float x\nproperty float y\n"
              "property float z\nproperty uchar red\nproperty uchar green\nproperty uchar blue\n"
              f"element face {len(quads) + len(triangles)}\nproperty list uchar int vertex_indices\nend_header\n")
    vertices = b"".join(struct.pack("<fffBBB", *c, 10, 200, 30) for c in corners)
    faces = b"".join(struct.pack(f"<B{len(f)}i", len(f), *f) for f in quads + triangles)
    (tmp_path / "m.ply").write_bytes(header.encode() + vertices + faces)
    cloud = read_cloud(tmp_path / "m.ply", points=1000)
    assert np.allclose(cloud.points.max(axis=0), [2, 1, 0.5]) and len(np.unique(cloud.points[:, 0].round(6))) > 10
    assert (cloud.colors == [10, 200, 30]).all()
    (tmp_path / "cut.ply").write_bytes(header.encode() + vertices + faces[:-5])
    with pytest.raises(PointCloudError, match="truncated"):
        read_cloud(tmp_path / "cut.ply")


def test_mesh_colours_from_a_material_and_a_texture(tmp_path):
    import trimesh

    plain = trimesh.creation.box(extents=(2.0, 1.0, 0.5))
    pbr = plain.copy()
    pbr.visual = trimesh.visual.TextureVisuals(material=trimesh.visual.material.PBRMaterial(
        baseColorFactor=[200, 30, 30, 255]))  # a glTF colour without UVs: trimesh's to_color() fails on it
    pbr.export(tmp_path / "pbr.glb")
    assert (read_cloud(tmp_path / "pbr.glb", points=500).colors == [200, 30, 30]).all()
    (tmp_path / "kd.mtl").write_text("newmtl red\nKd 0.8 0.1 0.1\n")
    (tmp_path / "kd.obj").write_text("mtllib kd.mtl\nusemtl red\n" + "\n".join(_box_obj_lines(False)) + "\n")
    assert (read_cloud(tmp_path / "kd.obj", points=500).colors == [204, 26, 26]).all()
    image = np.zeros((8, 8, 3), np.uint8)
    image[:, :4] = (255, 0, 0)  # left half red, right half blue
    image[:, 4:] = (0, 0, 255)
    textured = plain.copy()
    uv = np.where(textured.vertices[:, :1] < 0, 0.2, 0.8) * [1, 0] + [0, 0.5]  # x < 0 -> red, x > 0 -> blue
    from PIL import Image

    textured.visual = trimesh.visual.TextureVisuals(uv=uv, image=Image.fromarray(image))
    textured.export(tmp_path / "tex.glb")
    cloud = read_cloud(tmp_path / "tex.glb", points=2000)
    left, right = cloud.colors[cloud.normals[:, 0] < -0.9], cloud.colors[cloud.normals[:, 0] > 0.9]  # the x = -+1 faces
    assert (left[:, 0] > 200).all() and (right[:, 2] > 200).all()


def test_coloured_obj_and_glb_points_keep_their_colours(tmp_path):
    import trimesh

    points = np.random.default_rng(0).random((300, 3))
    colors = np.random.default_rng(1).integers(0, 256, (300, 3)).astype(np.uint8)
    (tmp_path / "c.obj").write_text("".join(f"v {x} {y} {z} {r / 255} {g / 255} {b / 255}\n"
                                            for (x, y, z), (r, g, b) in zip(points, colors)))
    trimesh.Scene(trimesh.PointCloud(points, colors=np.c_[colors, np.full(300, 255)])).export(tmp_path / "c.glb")
    for name in ("c.obj", "c.glb"):
        cloud = read_cloud(tmp_path / name)
        assert len(cloud) == 300 and np.abs(cloud.colors.astype(int) - colors).max() <= 1, name


def test_sixteen_bit_colours_are_scaled_and_colours_written_as_red_green_blue(tmp_path):
    text = ("ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nproperty float y\nproperty float z\n"
            "property ushort r\nproperty ushort g\nproperty ushort b\nend_header\n"
            "0 0 0 65535 32896 0\n1 0 0 257 0 65535\n")
    (tmp_path / "c.ply").write_text(text)
    cloud = read_cloud(tmp_path / "c.ply")
    np.testing.assert_array_equal(cloud.colors, [[255, 128, 0], [1, 0, 255]])
    write_cloud(cloud, tmp_path / "out.ply")
    header = (tmp_path / "out.ply").read_bytes().split(b"end_header")[0].decode()
    assert "uchar red" in header and "uchar blue" in header and " r\n" not in header
    assert header.index(" red") < header.index(" blue")


def test_an_empty_ascii_ply_is_one_clear_error(tmp_path, recwarn):
    (tmp_path / "e.ply").write_text("ply\nformat ascii 1.0\nelement vertex 0\nproperty float x\nproperty float y\n"
                                    "property float z\nend_header\n")
    assert len(read_cloud(tmp_path / "e.ply")) == 0
    assert not [w for w in recwarn if "loadtxt" in str(w.message)]


def test_a_transposed_npy_is_named_so(tmp_path):
    np.save(tmp_path / "t.npy", np.random.default_rng(0).random((3, 500)))
    with pytest.raises(PointCloudError, match=r"transpose; save it as \(500, 3\)"):
        read_cloud(tmp_path / "t.npy")
    np.save(tmp_path / "few.npy", np.random.default_rng(0).random((4, 3)))  # four points, not a transpose
    assert len(read_cloud(tmp_path / "few.npy")) == 4


def test_an_npz_table_of_points_and_colours_is_read_and_written_back_alike(tmp_path):
    rng = np.random.default_rng(0)
    table = np.c_[rng.random((400, 3)), rng.integers(0, 256, (400, 3))].astype(np.float64)
    np.savez(tmp_path / "t.npz", data=table)
    cloud = read_cloud(tmp_path / "t.npz")
    np.testing.assert_allclose(cloud.points, table[:, :3])
    np.testing.assert_array_equal(cloud.colors, table[:, 3:].astype(np.uint8))
    cloud.properties["part"] = np.arange(400, dtype=np.int32)
    write_cloud(cloud, tmp_path / "out.npz")
    back = np.load(tmp_path / "out.npz")
    assert set(back.files) == {"data", "part"} and back["data"].shape == (400, 6)
    np.testing.assert_allclose(back["data"], table)


def test_a_european_csv_reads_its_decimal_commas(tmp_path):
    (tmp_path / "e.txt").write_text("x;y;z\n0,25;1,5;-2\n1;0,125;3,75\n2,5;4;0\n")
    np.testing.assert_allclose(read_cloud(tmp_path / "e.txt").points, [[0.25, 1.5, -2], [1, 0.125, 3.75], [2.5, 4, 0]])
    (tmp_path / "c.txt").write_text("0.25,1.5,-2\n1,0.125,3.75\n2.5,4,0\n")  # commas as separators, decimal points
    np.testing.assert_allclose(read_cloud(tmp_path / "c.txt").points, [[0.25, 1.5, -2], [1, 0.125, 3.75], [2.5, 4, 0]])


def test_a_text_header_names_the_columns_and_is_written_back(tmp_path):
    rng = np.random.default_rng(0)
    points, colors, label = rng.random((50, 3)), rng.integers(0, 256, (50, 3)), rng.integers(0, 9, 50)
    rows = "".join(f"{l} {x:.6f} {y:.6f} {z:.6f} {r} {g} {b}\n" for l, (x, y, z), (r, g, b) in zip(label, points, colors))
    (tmp_path / "h.txt").write_text("//label,X,Y,Z,R,G,B\n" + rows)  # seven columns that no guess would read right
    cloud = read_cloud(tmp_path / "h.txt")
    np.testing.assert_allclose(cloud.points, points, atol=1e-6)
    np.testing.assert_array_equal(cloud.colors, colors)
    np.testing.assert_array_equal(cloud.properties["label"], label)
    write_cloud(cloud, tmp_path / "out.txt")
    text = (tmp_path / "out.txt").read_text()
    assert text.startswith("//label,X,Y,Z,R,G,B\n")
    again = read_cloud(tmp_path / "out.txt")
    np.testing.assert_allclose(again.points, points, atol=1e-6) and np.testing.assert_array_equal(again.colors, colors)


@pytest.mark.parametrize("name", ["scan.xyz", "scan.txt", "scan.pts", "scan_ascii.ply"])
def test_text_keeps_the_detail_of_a_cloud_far_from_the_origin(tmp_path, name):
    """Survey coordinates (5e6 m) with millimetre detail: significant digits alone would round it to 1 cm."""
    points = np.random.default_rng(0).random((500, 3)) + [5e5, 100.0, 5e6]
    path = tmp_path / name
    fmt = CloudFormat(kind="ply", encoding="ascii", point_dtype="float64") if name.endswith(".ply") else None
    write_cloud(PointCloud(points), path, fmt)
    back = read_cloud(path).points
    assert np.abs(back - points).max() < 1e-7 and len(np.unique(back[:, 2])) == 500


def test_a_csv_is_written_back_with_commas_and_a_spaced_table_with_spaces(tmp_path):
    table = np.random.default_rng(1).random((20, 4))
    np.savetxt(tmp_path / "c.txt", table, delimiter=",", header="x,y,z,intensity", comments="")
    np.savetxt(tmp_path / "s.txt", table, header="//X,Y,Z,Intensity", comments="")  # CloudCompare's: spaces
    for name, separator in (("c.txt", ","), ("s.txt", " ")):
        cloud = read_cloud(tmp_path / name)
        write_cloud(cloud, tmp_path / f"out_{name}")
        rows = (tmp_path / f"out_{name}").read_text().splitlines()
        assert len(rows[1].split(separator)) == 4 and rows[0] == (tmp_path / name).read_text().splitlines()[0]
        np.testing.assert_allclose(np.loadtxt(tmp_path / f"out_{name}", delimiter=separator.strip() or None,
                                              skiprows=1), table, atol=1e-8)


@pytest.mark.parametrize("dtype, written", [("int64", "float64"), ("int32", "float64"), ("int16", "float32"),
                                            ("float16", "float32"), ("float64", "float64")])
def test_integer_coordinates_are_written_in_a_float_type_that_holds_them(tmp_path, dtype, written):
    """Millimetres at a survey offset (6e7) lost whole units in float32."""
    from segmentation.point_io import write_cloud

    offset = 0 if dtype in ("int16", "float16") else 60_000_000  # beyond float32's whole numbers (2^24)
    points = (np.array([[1, 2, 3], [3, 5, 7], [11, 13, 17]]) + [offset, 0, 0]).astype(dtype)
    np.save(tmp_path / "in.npy", points)
    cloud = read_cloud(tmp_path / "in.npy")
    for name in ("out.npy", "out.ply", "out.npz"):
        write_cloud(cloud, tmp_path / name)
        back = read_cloud(tmp_path / name)
        assert back.format.point_dtype == written, name
        np.testing.assert_array_equal(back.points, points.astype(np.float64))


@pytest.mark.parametrize("name, text", [
    ("semi.txt", "x;y;z\n1.5;2.25;3\n4;5.5;6\n7;8;9.75\n"),
    ("euro.txt", "x;y;z\n1,5;2,25;3\n4;5,5;6\n7;8;9,75\n"),
    ("tabs.xyz", "x\ty\tz\n1.5\t2.25\t3\n4\t5.5\t6\n7\t8\t9.75\n"),
    ("crlf.xyz", "1.5 2.25 3\r\n4 5.5 6\r\n7 8 9.75\r\n"),
])
def test_text_rows_are_written_back_with_their_separator_decimal_mark_and_line_ending(tmp_path, name, text):
    from segmentation.point_io import write_cloud

    (tmp_path / name).write_bytes(text.encode())
    cloud = read_cloud(tmp_path / name)
    write_cloud(cloud, tmp_path / f"out_{name}")
    written = (tmp_path / f"out_{name}").read_bytes().decode()
    lines = written.split("\r\n" if "\r\n" in text else "\n")
    separator = ";" if ";" in text else "\t" if "\t" in text else " "
    assert all(line.count(separator) == 2 for line in lines if line), written
    assert ("," in lines[-2]) == (name == "euro.txt") and ("\r\n" in written) == ("\r\n" in text)
    np.testing.assert_allclose(read_cloud(tmp_path / f"out_{name}").points, cloud.points, atol=1e-6)
