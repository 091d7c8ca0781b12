"""The parsers of point files (PLY ascii / binary, XYZ/PTS text, NPY/NPZ) and a labelled-PLY writer.

``read_points(path) -> (N, 3) float64`` reads only the coordinates; every bad input raises
``PointFileError`` (a ``ValueError``) with a one-line message naming the file. The parsers
``read_ply``, ``read_text_table`` and ``load_numpy`` are the only ones in the project: the
pipeline's richer I/O (``pipeline.pointcloud_io``: colours, normals, properties, writing a format
back, PCD) is built on them, and this module depends on nothing beyond numpy so that
``segmentation`` needs no ``pipeline`` import.
"""
from __future__ import annotations

import io
import os
from pathlib import Path

import numpy as np

from structedit.atomic import atomic_path

PLY_TYPES = {
    "char": "i1", "int8": "i1", "uchar": "u1", "uint8": "u1",
    "short": "i2", "int16": "i2", "ushort": "u2", "uint16": "u2",
    "int": "i4", "int32": "i4", "uint": "u4", "uint32": "u4",
    "float": "f4", "float32": "f4", "double": "f8", "float64": "f8",
}
PLY_FORMATS = {"ascii": None, "binary_little_endian": "<", "binary_big_endian": ">"}
TEXT_SUFFIXES = (".xyz", ".pts", ".txt", ".asc")
NPZ_KEYS = ("points", "xyz", "pts", "pos", "positions", "vertices")


class PointFileError(ValueError):
    """A point file that cannot be read; the message names the file."""


def read_points(path: str | os.PathLike) -> np.ndarray:
    """Point coordinates of a PLY, XYZ/PTS/TXT, NPY or NPZ file -> (N, 3) float64, N >= 1, finite."""
    path = Path(path)
    if not path.is_file():
        raise PointFileError(f"{path}: no such file")
    suffix = path.suffix.lower()
    if suffix == ".ply":
        props = read_ply(path)
        missing = [a for a in "xyz" if a not in props]
        if missing:
            raise PointFileError(f"{path}: PLY vertices lack the properties {', '.join(missing)}")
        points = np.stack([props[a] for a in "xyz"], axis=1)
    elif suffix in (*TEXT_SUFFIXES, ".npy", ".npz"):
        reader = {".npy": _read_npy, ".npz": _read_npz}.get(suffix, _read_text)
        try:
            points = reader(path.read_bytes())
        except PointFileError as e:
            raise PointFileError(f"{path}: {e}") from None
    else:
        raise PointFileError(f"{path}: unknown point format {suffix or '(none)'}: use .ply, .xyz, .pts, .npy or .npz")
    return _checked(points.astype(np.float64), path)


def read_ply(path: str | os.PathLike) -> dict[str, np.ndarray]:
    """All scalar vertex properties of a PLY file (ascii or binary) -> {name: (N,) array}."""
    path = Path(path)
    data = path.read_bytes()
    end = data.find(b"end_header")
    if not data.startswith(b"ply") or end < 0:
        raise PointFileError(f"{path}: not a PLY file (no 'ply' magic or no 'end_header')")
    body_start = data.index(b"\n", end) + 1 if b"\n" in data[end:] else len(data)
    header = data[:end].decode("ascii", errors="replace").splitlines()
    fmt, elements = None, []  # elements: [name, count, [(prop name, dtype or None for a list)]]
    for line in header[1:]:
        tokens = line.split()
        if not tokens or tokens[0] in ("comment", "obj_info"):
            continue
        if tokens[0] == "format" and len(tokens) >= 2:
            if tokens[1] not in PLY_FORMATS:
                raise PointFileError(f"{path}: unknown PLY format {tokens[1]!r}")
            fmt = tokens[1]
        elif tokens[0] == "element" and len(tokens) == 3 and tokens[2].isdigit():
            elements.append([tokens[1], int(tokens[2]), []])
        elif tokens[0] == "property" and elements and len(tokens) >= 3:
            if tokens[1] == "list":
                elements[-1][2].append((tokens[-1], None))
            elif tokens[1] in PLY_TYPES:
                elements[-1][2].append((tokens[2], PLY_TYPES[tokens[1]]))
            else:
                raise PointFileError(f"{path}: unknown PLY property type {tokens[1]!r}")
        else:
            raise PointFileError(f"{path}: bad PLY header line {line.strip()!r}")
    if fmt is None:
        raise PointFileError(f"{path}: PLY header has no format line")
    names = [e[0] for e in elements]
    if "vertex" not in names:
        raise PointFileError(f"{path}: PLY file has no vertex element")
    body = data[body_start:]
    if fmt == "ascii":
        return _ply_ascii_vertices(body, elements, path)
    return _ply_binary_vertices(body, elements, PLY_FORMATS[fmt], path)


def _ply_ascii_vertices(body: bytes, elements: list, path: Path) -> dict[str, np.ndarray]:
    lines = body.decode("ascii", errors="replace").splitlines()
    start = 0
    for name, count, props in elements:
        if name == "vertex":
            if any(dtype is None for _, dtype in props):
                raise PointFileError(f"{path}: list properties in PLY vertices are not supported")
            rows = lines[start:start + count]
            if len(rows) < count:
                raise PointFileError(f"{path}: PLY declares {count} vertices, the file holds {len(rows)}")
            try:
                table = np.loadtxt(io.StringIO("\n".join(rows)), dtype=np.float64, ndmin=2)
            except ValueError:
                raise PointFileError(f"{path}: PLY vertex lines are not numbers") from None
            if count and table.shape[1] != len(props):
                raise PointFileError(f"{path}: PLY vertex lines have {table.shape[1]} values, "
                                     f"the header declares {len(props)}")
            table = table.reshape(count, len(props))
            return {pname: table[:, k].astype(dtype) for k, (pname, dtype) in enumerate(props)}
        start += count
    raise AssertionError("unreachable: vertex element checked by the caller")


def _ply_binary_vertices(body: bytes, elements: list, order: str, path: Path) -> dict[str, np.ndarray]:
    offset = 0
    for name, count, props in elements:
        if any(dtype is None for _, dtype in props):
            raise PointFileError(f"{path}: list properties in a binary PLY {name} element before or in "
                                 "the vertices are not supported")
        dtype = np.dtype([(pname, order + code) for pname, code in props])
        if name == "vertex":
            if len(body) < offset + count * dtype.itemsize:
                raise PointFileError(f"{path}: binary PLY is truncated (declares {count} vertices)")
            table = np.frombuffer(body, dtype=dtype, count=count, offset=offset)
            return {pname: table[pname].astype(table[pname].dtype.newbyteorder("=")) for pname, _ in props}
        offset += count * dtype.itemsize
    raise AssertionError("unreachable: vertex element checked by the caller")


def read_text_table(data: bytes) -> tuple[np.ndarray, bool]:
    """The numbers of an XYZ/PTS/TXT file -> ((N, k) float64 rows, whether line 1 was a point count).

    Blank lines and comments (``#``, ``//``) are skipped and commas count as spaces; every row must
    hold the same number k >= 3 of values. A PTS file may start with a line holding the point count.
    Raises ``PointFileError`` (without the file name; callers add it).
    """
    lines = [ln.replace(",", " ") for ln in data.decode("utf-8", errors="replace").splitlines()
             if ln.strip() and not ln.lstrip().startswith(("#", "//"))]
    count_line = len(lines) > 1 and len(lines[0].split()) == 1 and len(lines[1].split()) > 1
    if count_line:
        if not lines[0].strip().isdigit():
            raise PointFileError(f"cannot read the first line {lines[0].strip()!r} as a point count")
        lines = lines[1:]
    if not lines:
        return np.zeros((0, 3)), count_line
    k = len(lines[0].split())
    counts = [len(ln.split()) for ln in lines]
    if k < 3 or any(c != k for c in counts):
        row = next((i for i, c in enumerate(counts) if c != k or c < 3), 0)
        raise PointFileError(f"row {row + 1}: every row needs the same number (at least 3 numbers) of values, "
                             f"row 1 holds {k} and row {row + 1} holds {counts[row]}")
    try:
        values = np.array(" ".join(lines).split(), dtype=np.float64)
    except ValueError:
        row = next(i for i, ln in enumerate(lines) if not _all_numbers(ln))
        raise PointFileError(f"row {row + 1}: not a number in {lines[row].strip()[:60]!r}") from None
    return values.reshape(len(lines), k), count_line


def _all_numbers(line: str) -> bool:
    try:
        [float(t) for t in line.split()]
    except ValueError:
        return False
    return True


def load_numpy(data: bytes, what: str = "NPY"):
    """An array (``.npy``) or an archive (``.npz``) from a file's bytes, never unpickling; a
    ``PointFileError`` (without the file name) for anything unreadable."""
    try:
        return np.load(io.BytesIO(data), allow_pickle=False)
    except (ValueError, EOFError, OSError) as e:
        reason = str(e).splitlines()[0] if str(e) else type(e).__name__
        raise PointFileError(f"corrupt {what} file: not a readable numpy file ({reason})") from None


def _read_text(data: bytes) -> np.ndarray:
    return read_text_table(data)[0][:, :3]


def _read_npy(data: bytes) -> np.ndarray:
    return _as_points(load_numpy(data, "NPY"))


def _read_npz(data: bytes) -> np.ndarray:
    archive = load_numpy(data, "NPZ")
    if not hasattr(archive, "files"):
        raise PointFileError("not an NPZ archive")
    keys = list(archive.files)
    if not keys:
        raise PointFileError("the npz archive is empty")
    key = next((k for k in NPZ_KEYS if k in keys), keys[0] if len(keys) == 1 else None)
    if key is None:
        raise PointFileError(f"npz holds {', '.join(keys)}; name the points array one of {', '.join(NPZ_KEYS)}")
    return _as_points(archive[key])


def _as_points(array: np.ndarray) -> np.ndarray:
    if not isinstance(array, np.ndarray) or array.dtype.kind not in "fiu":
        raise PointFileError("the array is not numeric")
    if array.ndim != 2 or array.shape[1] < 3:
        raise PointFileError(f"expected an (N, 3) array, got shape {tuple(array.shape)}")
    return array[:, :3]


def _checked(points: np.ndarray, path: Path) -> np.ndarray:
    if len(points) == 0:
        raise PointFileError(f"{path}: the file holds no points")
    bad = ~np.isfinite(points).all(axis=1)
    if bad.any():
        raise PointFileError(f"{path}: {int(bad.sum())} points have NaN or infinite coordinates "
                             f"(first at row {int(np.flatnonzero(bad)[0])})")
    return points


def write_labelled_ply(path: str | os.PathLike, points: np.ndarray, semantic: np.ndarray,
                       instance: np.ndarray, part: np.ndarray) -> None:
    """Write a binary little-endian PLY with float x, y, z and int semantic, instance, part per point.

    points: (N, 3); semantic, instance, part: (N,) ints (-1 where a point has none). Atomic.
    """
    points = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    columns = {"semantic": semantic, "instance": instance, "part": part}
    n = len(points)
    for name, values in columns.items():
        if np.shape(values) != (n,):
            raise ValueError(f"{name} must have shape ({n},), got {np.shape(values)}")
    table = np.empty(n, dtype=[("x", "<f4"), ("y", "<f4"), ("z", "<f4"),
                               ("semantic", "<i4"), ("instance", "<i4"), ("part", "<i4")])
    for k, axis in enumerate("xyz"):
        table[axis] = points[:, k]
    for name, values in columns.items():
        table[name] = np.asarray(values, dtype=np.int64)
    header = ("ply\nformat binary_little_endian 1.0\ncomment structedit segment\n"
              f"element vertex {n}\n"
              "property float x\nproperty float y\nproperty float z\n"
              "property int semantic\nproperty int instance\nproperty int part\nend_header\n")
    with atomic_path(path) as tmp:
        tmp.write_bytes(header.encode("ascii") + table.tobytes())
