"""The point reader: PLY ascii / binary (both endians), XYZ/PTS, NPY/NPZ, and one-line errors."""
import numpy as np
import pytest

from segmentation.point_io import PointFileError, read_ply, read_points, write_labelled_ply

POINTS = np.array([[0.0, 1.0, 2.0], [-1.5, 0.25, 3.0], [1e3, -2e-3, 0.5]])


def ply_bytes(fmt: str, points=POINTS, extra_face=True) -> bytes:
    n = len(points)
    header = (f"ply\nformat {fmt} 1.0\ncomment test\nelement vertex {n}\nproperty float x\nproperty float y\n"
              "property float z\nproperty uchar red\n")
    header += ("element face 1\nproperty list uchar int vertex_indices\n" if extra_face else "") + "end_header\n"
    if fmt == "ascii":
        body = "".join(f"{x} {y} {z} 7\n" for x, y, z in points) + ("3 0 1 2\n" if extra_face else "")
        return (header + body).encode()
    order = "<" if fmt == "binary_little_endian" else ">"
    table = np.empty(n, dtype=[("x", order + "f4"), ("y", order + "f4"), ("z", order + "f4"), ("r", "u1")])
    table["x"], table["y"], table["z"], table["r"] = points[:, 0], points[:, 1], points[:, 2], 7
    face = bytes([3]) + np.array([0, 1, 2], dtype=order + "i4").tobytes() if extra_face else b""
    return header.encode() + table.tobytes() + face


@pytest.mark.parametrize("fmt", ["ascii", "binary_little_endian", "binary_big_endian"])
def test_ply_formats(tmp_path, fmt):
    path = tmp_path / "cloud.ply"
    path.write_bytes(ply_bytes(fmt))
    pts = read_points(path)
    assert pts.shape == (3, 3) and pts.dtype == np.float64
    assert np.allclose(pts, POINTS.astype(np.float32))
    assert (read_ply(path)["red"] == 7).all()


def test_text_formats(tmp_path):
    (tmp_path / "a.xyz").write_text("# comment\n" + "".join(f"{x} {y} {z} 0.1 0.2 0.3\n" for x, y, z in POINTS))
    (tmp_path / "b.pts").write_text("3\n" + "".join(f"{x},{y},{z}\n" for x, y, z in POINTS))
    assert np.allclose(read_points(tmp_path / "a.xyz"), POINTS)
    assert np.allclose(read_points(tmp_path / "b.pts"), POINTS)


def test_numpy_formats(tmp_path):
    np.save(tmp_path / "a.npy", np.hstack([POINTS, np.ones((3, 3))]).astype(np.float32))
    np.savez(tmp_path / "b.npz", points=POINTS, normals=np.ones((3, 3)))
    np.savez(tmp_path / "c.npz", whatever=POINTS)
    for name in ("a.npy", "b.npz", "c.npz"):
        assert np.allclose(read_points(tmp_path / name), POINTS, rtol=1e-6)


def test_labelled_ply_round_trip(tmp_path):
    path = tmp_path / "labelled.ply"
    write_labelled_ply(path, POINTS, np.array([1, 2, 3]), np.array([0, -1, 1]), np.array([4, 5, 6]))
    props = read_ply(path)
    assert np.allclose(read_points(path), POINTS.astype(np.float32))
    assert props["instance"].tolist() == [0, -1, 1] and props["part"].tolist() == [4, 5, 6]
    with pytest.raises(ValueError, match="semantic"):
        write_labelled_ply(path, POINTS, np.array([1]), np.zeros(3), np.zeros(3))


@pytest.mark.parametrize("name, content, message", [
    ("empty.xyz", "", "no points"),
    ("nan.xyz", "0 0 0\nnan 1 2\n", "NaN"),
    ("short.xyz", "0 0\n", "at least 3 numbers"),
    ("words.xyz", "a b c\n", "not a number"),
    ("bad.ply", "hello", "not a PLY"),
    ("nov.ply", "ply\nformat ascii 1.0\nelement face 0\nend_header\n", "no vertex"),
    ("trunc.ply", "ply\nformat binary_little_endian 1.0\nelement vertex 5\nproperty float x\nproperty float y\n"
                  "property float z\nend_header\n\0\0", "truncated"),
    ("noz.ply", "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\nend_header\n1 2\n",
     "lack"),
    ("cloud.obj", "v 0 0 0\n", "unknown point format"),
    ("bad.npy", "not numpy", "not a readable numpy"),
])
def test_errors_are_one_line(tmp_path, name, content, message):
    path = tmp_path / name
    path.write_text(content)
    with pytest.raises(PointFileError, match=message) as e:
        read_points(path)
    assert "\n" not in str(e.value) and name in str(e.value)


def test_missing_file_and_bad_arrays(tmp_path):
    with pytest.raises(PointFileError, match="no such file"):
        read_points(tmp_path / "missing.ply")
    np.save(tmp_path / "flat.npy", np.zeros(5))
    with pytest.raises(PointFileError, match=r"\(N, 3\)"):
        read_points(tmp_path / "flat.npy")
    np.savez(tmp_path / "two.npz", a=np.zeros((2, 3)), b=np.zeros((2, 3)))
    with pytest.raises(PointFileError, match="name the points array"):
        read_points(tmp_path / "two.npz")
