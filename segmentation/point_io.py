"""Point clouds and meshes on disk: the one reader and writer stack of every command.

Clouds: PLY (ascii, binary little/big endian), XYZ/PTS/TXT/ASC text, NPY/NPZ, PCD (with open3d).
Meshes: OBJ, OFF, STL, GLB/GLTF and a PLY with faces are sampled with trimesh, area-weighted
(``points`` samples, 10,000 by default, seeded; a scene's meshes are merged with their transforms),
each sample with its face's normal and, where the mesh has them, its colour; a mesh file without
faces (an OBJ of vertices alone) is read as the cloud of its vertices. A sampled mesh is written
back as a PLY (``output_suffix``).

A ``PointCloud`` holds points (N, 3), optional normals (N, 3), colours (N, 3) uint8 and extra
per-point properties (``label``, ``part``, ``intensity`` ...). ``read_cloud`` remembers how the
file was laid out (``CloudFormat``: kind, PLY encoding, column order, dtypes, NPZ keys) so that
``write_cloud(cloud, path, cloud.format)`` writes the same format back. Writes are atomic. Every
bad input raises ``PointCloudError`` (an ``InputError``) with one line naming the file; files
that cannot be opened raise ``OSError``.

Text columns are interpreted by count (3: xyz; 4: xyz intensity; 6: xyz + normals when the three
extra columns are unit vectors, else colours when they look like colours (0..255 integers or
[0, 1] floats); 7: xyz intensity rgb; 9: xyz normals rgb; anything else: xyz + ``column_<k>``).
A PTS file may start with a line holding the point count; blank lines and ``#`` / ``//`` comments
are skipped and commas count as spaces. Colours read as floats in [0, 1] are stored as uint8 and
written back as floats. NPY/NPZ files are never unpickled.

This module needs nothing beyond numpy (trimesh for meshes, open3d for PCD, both imported when
used), so ``segmentation`` reads files without importing ``pipeline``.
"""
from __future__ import annotations

import io
import re
import warnings
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Sequence

import numpy as np

from structedit.atomic import atomic_path
from structedit.errors import InputError

CLOUD_SUFFIXES = (".ply", ".xyz", ".xyzn", ".xyzrgb", ".pts", ".txt", ".asc", ".npy", ".npz", ".pcd")
MESH_SUFFIXES = (".obj", ".off", ".stl", ".glb", ".gltf")
TEXT_CHUNK = 65536  # rows formatted at a time when a text cloud is written
TEXT_RESOLUTION = 1e-8  # text coordinates keep this share of the cloud's extent, whatever its offset
SUPPORTED = CLOUD_SUFFIXES + MESH_SUFFIXES
MESH_POINTS = 10_000  # default number of points sampled on a mesh
OPEN3D_HINT = "pip install 'structedit-toolkit[open3d]' (in a clone: pip install -e '.[open3d]')"


class PointCloudError(InputError):
    """A point-cloud or mesh file, or an array, that cannot be used; the message names the file or the problem."""


@dataclass
class CloudFormat:
    """How a cloud was stored, so that it can be written back the same way.

    kind : "ply" | "xyz" | "pts" | "npy" | "npz" | "pcd".
    encoding : PLY "ascii" | "binary_little_endian" | "binary_big_endian".
    columns : text / NPY column names in file order (x, y, z, nx.., red.., other property names).
    point_dtype : dtype of the coordinates in the file.
    color_scale : 255 for 0..255 colours, 1 for [0, 1] float colours in the file.
    points_key : the NPZ key of the coordinates ("points" or "xyz"); colors_key likewise.
    count_line : a PTS file whose first line is the point count.
    header : a text file's line of column names (``x y z red green blue label``, ``//X,Y,Z,R,G,B``),
        written back as it was above the same columns.
    separator : between a text file's values, as its rows had them: ",", ";", a tab or " ".
    decimal : a text file's decimal mark ("," in a European CSV of semicolons), else ".".
    newline : a text file's line ending ("\r\n" for a Windows file), else "\n".
    other_arrays : NPZ entries that are not per-point, written back verbatim.
    mesh_points : the number of points sampled when the file was a mesh (0: a cloud).
    source : the path it was read from ("" for a cloud made in memory), for messages.
    """

    kind: str = "ply"
    encoding: str = "binary_little_endian"
    columns: tuple[str, ...] = ()
    point_dtype: str = "float32"
    color_scale: int = 255
    points_key: str = "points"
    colors_key: str = "colors"
    count_line: bool = False
    header: str = ""
    separator: str = " "
    decimal: str = "."
    newline: str = "\n"
    other_arrays: dict = field(default_factory=dict)
    mesh_points: int = 0
    source: str = ""


@dataclass(eq=False)
class PointCloud:
    """points : (N, 3) float64; normals : (N, 3) float64 or None; colors : (N, 3) uint8 or None;
    properties : name -> (N,) or (N, k) array of any other per-point values;
    format : how it was stored (``CloudFormat``); new clouds default to binary PLY.
    """

    points: np.ndarray
    normals: np.ndarray | None = None
    colors: np.ndarray | None = None
    properties: dict[str, np.ndarray] = field(default_factory=dict)
    format: CloudFormat = field(default_factory=CloudFormat)

    def __post_init__(self):
        self.points = np.asarray(self.points, dtype=np.float64)
        if self.points.ndim != 2 or self.points.shape[1] != 3:
            raise PointCloudError(f"points must be an (N, 3) array, got shape {self.points.shape}")
        n = len(self.points)
        if self.normals is not None:
            self.normals = np.asarray(self.normals, dtype=np.float64)
            if self.normals.shape != (n, 3):
                raise PointCloudError(f"normals must be ({n}, 3), got {self.normals.shape}")
        if self.colors is not None:
            self.colors = np.asarray(self.colors)
            if self.colors.shape != (n, 3):
                raise PointCloudError(f"colors must be ({n}, 3), got {self.colors.shape}")
            if self.colors.dtype != np.uint8:
                self.colors = _to_uint8_colors(self.colors)
        self.properties = {k: np.asarray(v) for k, v in self.properties.items()}
        for k, v in self.properties.items():
            if v.ndim == 0 or len(v) != n:
                raise PointCloudError(f"property {k!r} has {v.shape} values for {n} points")

    def __len__(self) -> int:
        return len(self.points)

    def subset(self, index: np.ndarray) -> "PointCloud":
        """The cloud of the points selected by a boolean mask or an index array (same format)."""
        return PointCloud(self.points[index],
                          None if self.normals is None else self.normals[index],
                          None if self.colors is None else self.colors[index],
                          {k: v[index] for k, v in self.properties.items()}, self.format)

    def with_points(self, points: np.ndarray, normals: np.ndarray | None = None) -> "PointCloud":
        """The same cloud with new coordinates (and normals, when given)."""
        return replace(self, points=points, normals=self.normals if normals is None else normals,
                       properties=dict(self.properties))


def concatenate(clouds: list[PointCloud]) -> PointCloud:
    """One cloud of all points, in the format of the first. Normals, colours and properties
    are kept when every cloud has them."""
    first = clouds[0]

    def cat(get):
        values = [get(c) for c in clouds]
        return None if any(v is None for v in values) else np.concatenate(values)

    names = [k for k in first.properties if all(k in c.properties for c in clouds)]
    props = {k: np.concatenate([c.properties[k] for c in clouds]) for k in names}
    return PointCloud(cat(lambda c: c.points), cat(lambda c: c.normals), cat(lambda c: c.colors),
                      props, first.format)


def check_points(points: np.ndarray, min_points: int = 256, where: str = "point cloud") -> np.ndarray:
    """Raise ``PointCloudError`` for clouds the pipeline cannot edit; return (N, 3) float64.

    Errors: not an (N, 3) array, no points, fewer than ``min_points``, NaN or infinite coordinates.
    """
    a = np.asarray(points)
    if a.ndim != 2 or a.shape[-1] != 3:
        raise PointCloudError(f"{where}: expected an (N, 3) array of points, got shape {a.shape}")
    if not np.issubdtype(a.dtype, np.number):
        raise PointCloudError(f"{where}: coordinates must be numbers, got dtype {a.dtype}")
    if len(a) == 0:
        raise PointCloudError(f"{where}: the cloud has no points")
    if len(a) < min_points:
        raise PointCloudError(f"{where}: only {len(a)} points, at least {min_points} are needed")
    bad = ~np.isfinite(a).all(axis=1)
    if bad.any():
        raise PointCloudError(f"{where}: {int(bad.sum())} points have NaN or infinite coordinates "
                              f"(first at index {int(np.argmax(bad))})")
    return a.astype(np.float64, copy=False)


def cloud_format_kind(path: str | Path) -> str:
    """The format kind of a file name by its extension ("mesh" for the mesh formats other than
    PLY); ``PointCloudError`` if unsupported."""
    suffix = Path(path).suffix.lower()
    kinds = {".ply": "ply", ".xyz": "xyz", ".xyzn": "xyz", ".xyzrgb": "xyz", ".txt": "xyz", ".asc": "xyz", ".pts": "pts",
             ".npy": "npy", ".npz": "npz", ".pcd": "pcd", **{s: "mesh" for s in MESH_SUFFIXES}}
    if suffix not in kinds:
        raise PointCloudError(f"{path}: unsupported point-cloud format {suffix or '(no extension)'!r} "
                              f"(supported: {', '.join(SUPPORTED)})")
    return kinds[suffix]


def output_suffix(path: str | Path) -> str:
    """The extension of the clouds written for an input file: its own for a cloud format, ``.ply``
    for a mesh."""
    suffix = Path(path).suffix.lower()
    return ".ply" if suffix in MESH_SUFFIXES else Path(path).suffix


def read_cloud(path: str | Path, points: int = MESH_POINTS, seed: int = 0) -> PointCloud:
    """Read a point cloud, or sample ``points`` points on a mesh (seeded by ``seed``); the format
    comes from the extension (a PLY with faces is a mesh). The file is never modified.

    Raises FileNotFoundError / IsADirectoryError / PermissionError (OSError) for files that
    cannot be opened and ``PointCloudError`` for unsupported or corrupt contents.
    """
    path = Path(path)
    kind = cloud_format_kind(path)
    if not path.exists():
        raise FileNotFoundError(f"{path}: no such file")
    if path.is_dir():
        raise IsADirectoryError(f"{path}: is a directory, not a point-cloud file")
    if path.stat().st_size == 0:
        raise PointCloudError(f"{path}: the file is empty")
    if points < 1:
        raise PointCloudError(f"the number of points to sample on a mesh must be at least 1, got {points}")
    cloud = _read_kind(path, kind, points, seed)
    cloud.format = replace(cloud.format, source=str(path))
    return cloud


def _read_kind(path: Path, kind: str, points: int, seed: int) -> PointCloud:
    """``read_cloud`` of an existing, non-empty file of format ``kind``."""
    if kind == "mesh":
        return _read_mesh(path, points, seed)
    if kind == "pcd":
        return _read_pcd(path)
    data = path.read_bytes()
    if kind == "ply":
        if _ply_has_faces(data, path):
            return _read_mesh(path, points, seed)
        return _read_ply(data, path)
    try:
        return {"xyz": _read_text, "pts": _read_text, "npy": _read_npy, "npz": _read_npz}[kind](data, kind)
    except PointCloudError as e:
        raise PointCloudError(f"{path}: {e}") from None


def write_cloud(cloud: PointCloud, path: str | Path, fmt: CloudFormat | None = None) -> None:
    """Write ``cloud`` atomically in ``fmt`` (default: ``cloud.format`` when its kind matches the
    extension, else the extension's kind with default settings and the cloud's coordinate type);
    clouds only, not meshes."""
    path = Path(path)
    kind = cloud_format_kind(path)
    if kind == "mesh":
        raise PointCloudError(f"{path}: clouds are written as {', '.join(CLOUD_SUFFIXES)}, not as a mesh")
    fmt = _format_for(fmt or cloud.format, kind)
    if kind == "pcd":
        return _write_pcd(cloud, path)
    writer = {"ply": _write_ply, "xyz": _write_text, "pts": _write_text, "npy": _write_npy, "npz": _write_npz}[kind]
    with atomic_path(path) as tmp:
        with open(tmp, "wb") as f:
            writer(cloud, fmt, f)


def _format_for(fmt: CloudFormat, kind: str) -> CloudFormat:
    """``fmt`` when it is of ``kind``, else that kind's default settings with ``fmt``'s coordinate
    type (a float64 cloud is not rounded to float32 by a change of format)."""
    if fmt.kind == kind:
        return fmt
    return CloudFormat(kind=kind, point_dtype=written_point_dtype(fmt.point_dtype))


def format_with_properties(cloud: PointCloud, path: str | Path, names: Sequence[str]) -> CloudFormat:
    """The format ``write_cloud`` gives ``cloud`` at ``path``, with its per-point properties ``names``
    as the last columns where the format has columns (XYZ/PTS/TXT, NPY; PLY and NPZ write every
    property by name); ``PointCloudError`` for a mesh or a PCD file, which hold no such values."""
    try:
        kind = cloud_format_kind(path)
    except PointCloudError:
        raise PointCloudError(f"{path}: labels are written as .ply, .npz, .xyz, .txt, .pts or .npy, not "
                              f"{Path(path).suffix.lower() or 'a file without an extension'}") from None
    if kind in ("mesh", "pcd"):
        raise PointCloudError(f"{path}: {'a mesh' if kind == 'mesh' else 'a PCD file'} ({Path(path).suffix.lower()}) "
                              "holds no per-point values here; write them as "
                              ".ply, .npz, .xyz or .npy")
    fmt = _format_for(cloud.format, kind)
    if kind in ("xyz", "pts", "npy"):
        base = list(fmt.columns) or _default_columns(cloud, colors=kind != "npy")
        fmt = replace(fmt, columns=tuple(base + [n for n in names if n not in base]))
    return fmt


# ---------------------------------------------------------------------------------------- PLY

PLY_TYPES = {
    "char": "i1", "int8": "i1", "uchar": "u1", "uint8": "u1",
    "short": "i2", "int16": "i2", "ushort": "u2", "uint16": "u2",
    "int": "i4", "int32": "i4", "uint": "u4", "uint32": "u4",
    "float": "f4", "float32": "f4", "double": "f8", "float64": "f8",
}
PLY_FORMATS = {"ascii": None, "binary_little_endian": "<", "binary_big_endian": ">"}
NUMPY_TO_PLY = {"i1": "char", "u1": "uchar", "i2": "short", "u2": "ushort", "i4": "int", "u4": "uint",
                "f4": "float", "f8": "double"}
COLOR_NAMES = (("red", "green", "blue"), ("r", "g", "b"), ("diffuse_red", "diffuse_green", "diffuse_blue"))
NORMAL_NAMES = ("nx", "ny", "nz")


def _read_ply(data: bytes, path: Path) -> PointCloud:
    """A PLY cloud: its vertex properties (``read_ply``) and its encoding."""
    columns = read_ply(data, path)
    if not {"x", "y", "z"} <= set(columns):
        raise PointCloudError(f"{path}: PLY vertices lack x, y or z")
    fmt = CloudFormat(kind="ply", encoding=_ply_header(data, path)[0], columns=tuple(columns),
                      point_dtype=columns["x"].dtype.name)
    return _cloud_from_columns(columns, fmt)


def _ply_header(data: bytes, path: Path) -> tuple[str, list, int]:
    """(format, elements [name, count, [(property, dtype or None for a list)]], body offset)."""
    end = data.find(b"end_header")
    if not data.startswith(b"ply") or end < 0:
        raise PointCloudError(f"{path}: not a PLY file (no 'ply' magic or no 'end_header')")
    body_start = data.index(b"\n", end) + 1 if b"\n" in data[end:] else len(data)
    header = data[:end].decode("ascii", errors="replace").splitlines()
    fmt, elements = None, []
    for line in header[1:]:
        tokens = line.split()
        if not tokens or tokens[0] in ("comment", "obj_info"):
            continue
        if tokens[0] == "format" and len(tokens) >= 2:
            if tokens[1] not in PLY_FORMATS:
                raise PointCloudError(f"{path}: unknown PLY format {tokens[1]!r}")
            fmt = tokens[1]
        elif tokens[0] == "element" and len(tokens) == 3 and tokens[2].isdigit():
            elements.append([tokens[1], int(tokens[2]), []])
        elif tokens[0] == "property" and elements and len(tokens) >= 3:
            if tokens[1] == "list":
                elements[-1][2].append((tokens[-1], None))
            elif tokens[1] in PLY_TYPES:
                elements[-1][2].append((tokens[2], PLY_TYPES[tokens[1]]))
            else:
                raise PointCloudError(f"{path}: unknown PLY property type {tokens[1]!r}")
        else:
            raise PointCloudError(f"{path}: bad PLY header line {line.strip()!r}")
    if fmt is None:
        raise PointCloudError(f"{path}: PLY header has no format line")
    if "vertex" not in [e[0] for e in elements]:
        raise PointCloudError(f"{path}: PLY file has no vertex element")
    return fmt, elements, body_start


def _ply_has_faces(data: bytes, path: Path) -> bool:
    return any(name == "face" and count > 0 for name, count, _ in _ply_header(data, path)[1])


def read_ply(data: bytes, path: str | Path = "PLY") -> dict[str, np.ndarray]:
    """All scalar vertex properties of a PLY file's bytes (ascii or binary) -> {name: (N,) array};
    ``path`` names the file in errors."""
    fmt, elements, body_start = _ply_header(data, path)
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
                raise PointCloudError(f"{path}: list properties in PLY vertices are not supported")
            if count == 0:
                return {pname: np.zeros(0, dtype=dtype) for pname, dtype in props}
            rows = lines[start:start + count]
            if len(rows) < count:
                raise PointCloudError(f"{path}: PLY declares {count} vertices, the file holds {len(rows)}")
            try:
                table = np.loadtxt(io.StringIO("\n".join(rows)), dtype=np.float64, ndmin=2)
            except ValueError:
                raise PointCloudError(f"{path}: PLY vertex lines are not numbers") from None
            if count and table.shape[1] != len(props):
                raise PointCloudError(f"{path}: PLY vertex lines have {table.shape[1]} values, "
                                     f"the header declares {len(props)}")
            table = table.reshape(count, len(props))
            return {pname: table[:, k].astype(dtype) for k, (pname, dtype) in enumerate(props)}
        start += count
    raise AssertionError("unreachable: vertex element checked by the caller")


def _ply_binary_vertices(body: bytes, elements: list, order: str, path: Path) -> dict[str, np.ndarray]:
    offset = 0
    for name, count, props in elements:
        if any(dtype is None for _, dtype in props):
            raise PointCloudError(f"{path}: list properties in a binary PLY {name} element before or in "
                                 "the vertices are not supported")
        dtype = np.dtype([(pname, order + code) for pname, code in props])
        if name == "vertex":
            if len(body) < offset + count * dtype.itemsize:
                raise PointCloudError(f"{path}: binary PLY is truncated (declares {count} vertices)")
            table = np.frombuffer(body, dtype=dtype, count=count, offset=offset)
            return {pname: table[pname].astype(table[pname].dtype.newbyteorder("=")) for pname, _ in props}
        offset += count * dtype.itemsize
    raise AssertionError("unreachable: vertex element checked by the caller")


def written_point_dtype(point_dtype: str) -> str:
    """The float type the edited coordinates of a file with ``point_dtype`` coordinates are written in:
    the same float type; float32 for types it holds exactly (float16, 8- and 16-bit integers);
    float64 for wider integers (millimetres at a survey offset lose whole units in float32)."""
    if point_dtype in ("float32", "float64"):
        return point_dtype
    try:
        dtype = np.dtype(point_dtype)
    except TypeError:
        return "float32"
    return "float32" if dtype.itemsize <= 2 else "float64"


def _write_ply(cloud: PointCloud, fmt: CloudFormat, f) -> None:
    point_code = np.dtype(written_point_dtype(fmt.point_dtype)).str[1:]
    columns: list[tuple[str, np.ndarray]] = [(a, cloud.points[:, i].astype(point_code)) for i, a in enumerate("xyz")]
    if cloud.normals is not None:
        columns += [(a, cloud.normals[:, i].astype("f4")) for i, a in enumerate(NORMAL_NAMES)]
    read_as = next((c for c in COLOR_NAMES if c[0] in fmt.columns), COLOR_NAMES[0])
    if cloud.colors is not None:  # always red green blue (what MeshLab and CloudCompare read), where the input's were
        columns += [(a, cloud.colors[:, i]) for i, a in enumerate(COLOR_NAMES[0])]
    for name, values in cloud.properties.items():
        if values.ndim != 1:
            warnings.warn(f"property {name!r} is not one value per point; not written to PLY", stacklevel=3)
            continue
        columns.append((name, _ply_storable(values)))
    renamed = [dict(zip(read_as, COLOR_NAMES[0])).get(n, n) for n in fmt.columns]
    order = renamed + [n for n, _ in columns if n not in renamed]
    rank = {n: i for i, n in enumerate(order)}
    columns.sort(key=lambda c: rank[c[0]])
    encoding = fmt.encoding if fmt.encoding in ("ascii", "binary_little_endian", "binary_big_endian") else "binary_little_endian"
    header = ["ply", f"format {encoding} 1.0", "comment written by structedit-toolkit", f"element vertex {len(cloud)}"]
    header += [f"property {NUMPY_TO_PLY[v.dtype.str[1:]]} {n}" for n, v in columns]
    f.write(("\n".join(header) + "\nend_header\n").encode("ascii"))
    if encoding == "ascii":
        coordinate = _coordinate_format(cloud.points)
        formats = [coordinate if n in ("x", "y", "z") else "%.9g" if v.dtype.kind == "f" else "%d" for n, v in columns]
        np.savetxt(f, np.stack([v.astype(np.float64) for _, v in columns], axis=1), fmt=formats)
    else:
        bo = "<" if encoding == "binary_little_endian" else ">"
        dtype = np.dtype([(n, bo + v.dtype.str[1:]) for n, v in columns])
        table = np.empty(len(cloud), dtype=dtype)
        for n, v in columns:
            table[n] = v
        f.write(table.tobytes())


def _ply_storable(values: np.ndarray) -> np.ndarray:
    """The same values in a dtype PLY can store (64-bit integers become 32-bit, bools uchar)."""
    if values.dtype == bool:
        return values.astype("u1")
    if values.dtype.kind in "iu" and values.dtype.itemsize == 8:
        return values.astype("i4" if values.dtype.kind == "i" else "u4")
    if values.dtype.str[1:] not in NUMPY_TO_PLY:
        return values.astype("f8")
    return values


# ---------------------------------------------------------------------------------------- text

def read_text_table(data: bytes) -> tuple[np.ndarray, bool]:
    """The numbers of an XYZ/PTS/TXT file -> ((N, k) float64 rows, whether line 1 was a point count).

    Blank lines and comments (``#``, ``//``) are skipped, commas and semicolons count as spaces (but
    in a file of semicolons and decimal commas, ``0,25;1,5;2``, the commas are decimal points), a
    byte-order mark and a header line of column names (``x y z r g b``: no number in it) are skipped;
    every row must hold the same number k >= 3 of values. A PTS file may start with a line holding the
    point count. Raises ``PointCloudError`` (without the file name; callers add it).
    """
    text = data.decode("utf-8-sig", errors="replace")
    if ";" in text and re.search(r"\d,\d", text) and not re.search(r"\d\.\d", text):
        text = text.replace(",", ".")  # a European CSV: values separated by semicolons, decimal commas
    text = text.replace(",", " ").replace(";", " ")
    table = _plain_table(text)
    if table is not None:
        return table
    lines = [ln for ln in text.splitlines() if ln.strip() and not ln.lstrip().startswith(("#", "//"))]
    if lines and not any(_all_numbers(token) for token in lines[0].split()):  # a header of column names
        lines = lines[1:]
    count_line = len(lines) > 1 and len(lines[0].split()) == 1 and len(lines[1].split()) > 1
    if count_line:
        if not lines[0].strip().isdigit():
            raise PointCloudError(f"cannot read the first line {lines[0].strip()!r} as a point count")
        lines = lines[1:]
    if not lines:
        return np.zeros((0, 3)), count_line
    k = len(lines[0].split())
    counts = [len(ln.split()) for ln in lines]
    if k < 3:
        raise PointCloudError(f"row 1 holds {k} value{'s' if k > 1 else ''}; a point needs at least 3 (x y z)")
    if any(c != k for c in counts):
        row = next(i for i, c in enumerate(counts) if c != k)
        raise PointCloudError(f"row {row + 1}: every row needs the same number of values, "
                             f"row 1 holds {k} and row {row + 1} holds {counts[row]}")
    try:
        values = np.array(" ".join(lines).split(), dtype=np.float64)
    except ValueError:
        row = next(i for i, ln in enumerate(lines) if not _all_numbers(ln))
        raise PointCloudError(f"row {row + 1}: not a number in {lines[row].strip()[:60]!r}") from None
    return values.reshape(len(lines), k), count_line


def _plain_table(text: str) -> tuple[np.ndarray, bool] | None:
    """``read_text_table`` of a file of numbers alone (rows of k >= 3, blank lines, perhaps a
    point count first), parsed by numpy's C reader (1,000,000 rows in about a second, a fifth of
    the line-by-line path); None for anything else (comments, ragged rows, words), which the line-
    by-line path reads or words its error for."""
    head, _, rest = text.partition("\n")
    count_line = head.strip().isdigit() and bool(rest.strip())
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("error")  # numpy warns, not raises, on a file without rows
            values = np.loadtxt(io.StringIO(rest if count_line else text), dtype=np.float64, comments=None, ndmin=2)
    except (ValueError, UserWarning):
        return None
    return (values, count_line) if values.shape[1] >= 3 else None


def _all_numbers(line: str) -> bool:
    try:
        [float(t) for t in line.split()]
    except ValueError:
        return False
    return True


def _read_text(data: bytes, kind: str) -> PointCloud:
    values, count_line = read_text_table(data)
    names, scale = _guess_columns(values)
    header, named = _header_names(data, values.shape[1])
    if named:  # the file names its columns: x y z wherever they stand, its colours, its own properties
        names = named
        color = next((c for c in COLOR_NAMES if set(c) <= set(named)), None)
        scale = 255 if color is None else _color_scale(values[:, [named.index(c) for c in color]]) or 255
    columns = {n: values[:, i] for i, n in enumerate(names)}
    fmt = CloudFormat(kind=kind, columns=tuple(names), point_dtype="float64", color_scale=scale, count_line=count_line,
                      header=header, **_row_layout(data))
    return _cloud_from_columns(columns, fmt)


def _row_layout(data: bytes) -> dict[str, str]:
    """How a text cloud's rows are written back, read from its last line: {"separator": ",", ";",
    a tab or " "; "decimal": "," for a European CSV (semicolons and decimal commas), else ".";
    "newline": "\r\n" for a Windows file, else "\n"}."""
    tail = data[-4096:]
    lines = tail.decode("utf-8", errors="replace").strip().splitlines()
    last = lines[-1] if lines else ""
    separator = ";" if ";" in last else "\t" if "\t" in last else "," if "," in last else " "
    return {"separator": separator, "decimal": "," if separator == ";" and "," in last else ".",
            "newline": "\r\n" if b"\r\n" in tail else "\n"}


def _header_names(data: bytes, k: int | None) -> tuple[str, list[str] | None]:
    """(the first line, its k lower-case column names; any number for k None) when the text's first line names its k
    columns, x, y and z among them (``x y z r g b``, ``//X,Y,Z,R,G,B``, ``# x y z label``); else ("", None)."""
    first = data[:4096].decode("utf-8-sig", errors="replace").lstrip("\r\n").split("\n", 1)[0].rstrip("\r")
    names = [t.lower() for t in re.split(r"[\s,;]+", first.strip().lstrip("#/").strip()) if t]
    if (k is not None and len(names) != k) or not {"x", "y", "z"} <= set(names) or len(set(names)) != len(names):
        return "", None
    return first, names


def _color_scale(block: np.ndarray) -> int:
    """255 for a block of 0..255 integers, 1 for one of [0, 1] values, 0 for neither (not colours)."""
    if block.size and ((block >= 0) & (block <= 255) & (block == np.round(block))).all() and block.max() > 1:
        return 255
    if block.size and ((block >= 0) & (block <= 1)).all():
        return 1
    return 0


def _guess_columns(values: np.ndarray) -> tuple[list[str], int]:
    """Column names of an (N, k) table (see the module docstring) and the colour scale."""
    k = values.shape[1]
    names = ["x", "y", "z"] + [f"column_{i}" for i in range(3, k)]

    color_scale = _color_scale
    unit = lambda block: bool(np.allclose(np.linalg.norm(block, axis=1), 1, atol=1e-3))
    scale = 255
    if k == 4:
        names[3] = "intensity"
    elif k == 6 and unit(values[:, 3:6]):
        names[3:6] = NORMAL_NAMES
    elif k == 6 and color_scale(values[:, 3:6]):
        names[3:6], scale = COLOR_NAMES[0], color_scale(values[:, 3:6])
    elif k == 7 and color_scale(values[:, 4:7]):
        names[3], names[4:7], scale = "intensity", COLOR_NAMES[0], color_scale(values[:, 4:7])
    elif k == 9 and unit(values[:, 3:6]) and color_scale(values[:, 6:9]):
        names[3:9], scale = NORMAL_NAMES + COLOR_NAMES[0], color_scale(values[:, 6:9])
    return names, scale


def _default_columns(cloud: PointCloud, colors: bool) -> list[str]:
    """x, y, z, then the normals and (when ``colors``) the colours the cloud has."""
    names = ["x", "y", "z"] + (list(NORMAL_NAMES) if cloud.normals is not None else [])
    return names + (list(COLOR_NAMES[0]) if colors and cloud.colors is not None else [])


def _coordinate_format(points: np.ndarray) -> str:
    """The %-format of a cloud's x, y and z in text: nine significant digits, or, for a cloud far from
    the origin (survey coordinates: 5e6 m), which they would round to centimetres, fixed decimals
    down to ``TEXT_RESOLUTION`` of its extent. points (N, 3)."""
    extent = float(np.ptp(points, axis=0).max()) if len(points) else 0.0
    farthest = float(np.abs(points).max()) if len(points) else 0.0
    if not (np.isfinite(extent) and extent > 0) or farthest * 1e-9 <= extent * TEXT_RESOLUTION:
        return "%.9g"
    return f"%.{int(np.clip(np.ceil(-np.log10(extent * TEXT_RESOLUTION)), 0, 17))}f"


def _write_text(cloud: PointCloud, fmt: CloudFormat, f) -> None:
    names = list(fmt.columns) or _default_columns(cloud, colors=True)
    table = np.empty((len(cloud), len(names)))
    formats = []
    coordinate = _coordinate_format(cloud.points)
    for i, n in enumerate(names):
        table[:, i], is_int = _column(cloud, n, fmt.color_scale)
        formats.append("%d" if is_int else coordinate if n in ("x", "y", "z") else "%.9g")
    if fmt.count_line:
        f.write(f"{len(cloud)}{fmt.newline}".encode())
    if fmt.header:  # the input's line of names, and the names of any columns added after its own
        extra = names[len(_header_names(fmt.header.encode(), None)[1] or ()):]
        f.write((fmt.header + "".join(fmt.separator + n for n in extra) + fmt.newline).encode())
    row = fmt.separator.join(formats) + fmt.newline
    for start in range(0, len(table), TEXT_CHUNK):  # one %-format per chunk: np.savetxt's text, 3x faster
        chunk = table[start:start + TEXT_CHUNK]
        text = (row * len(chunk)) % tuple(chunk.ravel().tolist())
        f.write((text.replace(".", ",") if fmt.decimal == "," else text).encode())


def _column(cloud: PointCloud, name: str, color_scale: int) -> tuple[np.ndarray, bool]:
    """The values of one named column of ``cloud`` (zeros where the cloud lacks it), and whether
    they are integers."""
    n = len(cloud)
    if name in "xyz" and len(name) == 1:
        return cloud.points[:, "xyz".index(name)], False
    if name in NORMAL_NAMES:
        return (np.zeros(n) if cloud.normals is None else cloud.normals[:, NORMAL_NAMES.index(name)]), False
    for names in COLOR_NAMES:
        if name in names:
            c = np.zeros(n) if cloud.colors is None else cloud.colors[:, names.index(name)].astype(np.float64)
            return (c, True) if color_scale == 255 else (c / 255.0, False)
    v = cloud.properties.get(name)
    if v is None:
        return np.zeros(n), True
    return v.astype(np.float64), v.dtype.kind in "iub"


# ---------------------------------------------------------------------------------------- NPY / NPZ

def load_numpy(data: bytes, what: str = "NPY"):
    """An array (``.npy``) or an archive (``.npz``) from a file's bytes, never unpickling; a
    ``PointCloudError`` (without the file name) for anything unreadable."""
    try:
        return np.load(io.BytesIO(data), allow_pickle=False)
    except (ValueError, EOFError, OSError) as e:
        reason = str(e).splitlines()[0] if str(e) else type(e).__name__
        raise PointCloudError(f"corrupt {what} file: not a readable numpy file ({reason})") from None



def _read_npy(data: bytes, kind: str) -> PointCloud:
    a = load_numpy(data, "NPY")
    if not isinstance(a, np.ndarray) or a.ndim != 2 or a.shape[1] < 3 or not np.issubdtype(a.dtype, np.number):
        raise PointCloudError(f"expected an (N, 3) (or (N, k >= 3)) numeric array, got shape {getattr(a, 'shape', '?')}")
    if a.shape[0] in (3, 4, 6, 7, 9) and a.shape[1] > 9 * a.shape[0]:
        raise PointCloudError(f"an array of shape {a.shape}: {a.shape[0]} rows of {a.shape[1]} values looks like "
                              f"the points' transpose; save it as ({a.shape[1]}, {a.shape[0]}), a point per row")
    names, scale = _guess_columns(a.astype(np.float64))
    columns = {n: a[:, i] for i, n in enumerate(names)}
    return _cloud_from_columns(columns, CloudFormat(kind="npy", columns=tuple(names), point_dtype=a.dtype.name,
                                                    color_scale=scale))


def _write_npy(cloud: PointCloud, fmt: CloudFormat, f) -> None:
    names = list(fmt.columns) or _default_columns(cloud, colors=False)
    table = np.stack([_column(cloud, n, fmt.color_scale)[0] for n in names], axis=1)
    np.save(f, table.astype(written_point_dtype(fmt.point_dtype)))


POINT_KEYS = ("points", "xyz", "pts", "pos", "positions", "vertices", "coords")
COLOR_KEYS = ("colors", "rgb", "colours")


def _read_npz(data: bytes, kind: str) -> PointCloud:
    z = load_numpy(data, "NPZ")
    if not hasattr(z, "files"):
        raise PointCloudError("not an NPZ archive")
    try:
        arrays = {k: z[k] for k in z.files}
    except (ValueError, OSError, EOFError) as e:
        raise PointCloudError(f"corrupt NPZ archive ({e})") from None
    key = next((k for k in POINT_KEYS if k in arrays), next(iter(arrays)) if len(arrays) == 1 else None)
    if key is None:
        raise PointCloudError(f"NPZ has no points: name the points array one of {', '.join(POINT_KEYS)} "
                              f"(it holds {', '.join(sorted(arrays)) or 'nothing'})")
    points = arrays.pop(key)
    if points.ndim != 2 or points.shape[1] < 3 or not np.issubdtype(points.dtype, np.number):
        raise PointCloudError(f"NPZ {key!r}: expected an (N, 3) (or (N, k >= 3)) numeric array, got shape {points.shape}")
    n = len(points)
    if points.shape[1] > 3:  # a table (x y z, then colours, normals...), as an NPY holds it: read and written back so
        names, scale = _guess_columns(points.astype(np.float64))
        columns = {name: points[:, i] for i, name in enumerate(names)}
        columns.update({k: v for k, v in arrays.items() if v.ndim >= 1 and len(v) == n and k not in columns})
        other = {k: v for k, v in arrays.items() if k not in columns}
        return _cloud_from_columns(columns, CloudFormat(kind="npz", columns=tuple(names), point_dtype=points.dtype.name,
                                                        points_key=key, color_scale=scale, other_arrays=other))
    normals = arrays.pop("normals", None)
    ckey = next((k for k in COLOR_KEYS if k in arrays), "colors")
    colors = arrays.pop(ckey, None)
    scale = 255
    if colors is not None and colors.dtype.kind == "f":
        scale = 1
    per_point = {k: v for k, v in arrays.items() if v.ndim >= 1 and len(v) == n}
    other = {k: v for k, v in arrays.items() if k not in per_point}
    fmt = CloudFormat(kind="npz", point_dtype=points.dtype.name, points_key=key, colors_key=ckey,
                      color_scale=scale, other_arrays=other)
    try:
        return PointCloud(points, normals, None if colors is None else _to_uint8_colors(colors), per_point, fmt)
    except PointCloudError as e:
        raise PointCloudError(f"NPZ: {e}") from None


def _write_npz(cloud: PointCloud, fmt: CloudFormat, f) -> None:
    dtype = written_point_dtype(fmt.point_dtype)
    arrays = dict(fmt.other_arrays)
    if fmt.columns:  # the points were a table: the same table, the other properties beside it
        arrays[fmt.points_key] = np.stack([_column(cloud, n, fmt.color_scale)[0] for n in fmt.columns], 1).astype(dtype)
        arrays.update({k: v for k, v in cloud.properties.items() if k not in fmt.columns})
        np.savez(f, **arrays)
        return
    arrays[fmt.points_key] = cloud.points.astype(dtype)
    if cloud.normals is not None:
        arrays["normals"] = cloud.normals.astype(dtype)
    if cloud.colors is not None:
        arrays[fmt.colors_key] = cloud.colors if fmt.color_scale == 255 else (cloud.colors / 255.0).astype(np.float32)
    arrays.update(cloud.properties)
    np.savez(f, **arrays)


# ---------------------------------------------------------------------------------------- meshes

def _read_mesh(path: Path, n_points: int, seed: int) -> PointCloud:
    """``n_points`` area-weighted samples of a mesh's surface (seeded), with face normals and the
    mesh's colours where it has them (``_face_colors``); the vertices alone (with their colours)
    for a mesh without faces."""
    import trimesh

    loaded = _load_mesh(path)
    parts = loaded.dump() if isinstance(loaded, trimesh.Scene) else [loaded]  # a scene's meshes, transformed
    meshes = [m for m in parts if isinstance(m, trimesh.Trimesh) and len(m.faces)]
    fmt = CloudFormat(kind="ply", mesh_points=n_points)
    if not meshes:
        clouds = [m for m in parts if len(getattr(m, "vertices", ()))]
        if not clouds:
            raise PointCloudError(f"{path}: the mesh has neither faces nor vertices")
        colors = [getattr(m, "colors", None) for m in clouds]  # a trimesh.PointCloud's (n, 4), else None
        rgb = np.concatenate([c[:, :3] for c in colors]) if all(c is not None and len(c) for c in colors) else None
        return PointCloud(np.concatenate([np.asarray(m.vertices) for m in clouds]), colors=rgb,
                          format=replace(fmt, mesh_points=0))
    colors = [_face_colors(m) for m in meshes]
    mesh = meshes[0] if len(meshes) == 1 else trimesh.util.concatenate(meshes)
    face_colors = np.concatenate(colors) if all(c is not None for c in colors) else None
    vertices = np.asarray(mesh.vertices)
    if not np.isfinite(vertices).all():
        raise PointCloudError(f"{path}: the mesh has NaN or infinite vertex coordinates")
    if not mesh.area > 0:
        raise PointCloudError(f"{path}: the mesh's faces have no area to sample")
    points, face = trimesh.sample.sample_surface(mesh, n_points, seed=seed)
    return PointCloud(points, np.asarray(mesh.face_normals)[face],
                      None if face_colors is None else face_colors[face], format=fmt)


def _load_mesh(path: Path):
    """``trimesh.load`` of a mesh file, with three repairs: an OBJ's tabs and relative (negative)
    indices, which trimesh misreads (``_obj_for_trimesh``), and a binary PLY whose faces mix
    triangles and quads, which it refuses (``_ply_polygon_mesh``)."""
    import trimesh

    suffix = path.suffix.lower()
    text = _obj_for_trimesh(path.read_bytes(), path) if suffix == ".obj" else None  # our repair: outside the try
    try:  # trimesh raises many kinds of exception for a corrupt file; each is an input error here
        if text is not None:
            return trimesh.load(io.BytesIO(text), file_type="obj",
                                resolver=trimesh.resolvers.FilePathResolver(str(path)), process=False)
        return trimesh.load(str(path), process=False)
    except Exception as e:
        if suffix == ".ply":
            mesh = _ply_polygon_mesh(path.read_bytes(), path)
            if mesh is not None:
                return mesh
        reason = str(e).strip().splitlines()[0] if str(e).strip() else type(e).__name__
        raise PointCloudError(f"{path}: cannot read the mesh ({reason})") from None


def _obj_for_trimesh(data: bytes, path: Path) -> bytes:
    """An OBJ's text with tabs as spaces and every relative index (``f -4 -3 -2 -1``: counted back
    from the last vertex read so far) made absolute, in ``f``, ``l`` and ``p`` lines and for
    ``vt``/``vn`` references alike; ``PointCloudError`` naming the line for a relative index that is
    not a number."""
    data = data.replace(b"\t", b" ")
    if not re.search(rb"^[ ]*[flp] [^\n]*-\d", data, re.M):
        return data
    counts = {b"v": 0, b"vt": 0, b"vn": 0}
    kinds = (b"v", b"vt", b"vn")  # the index slots of a face corner: vertex / texture / normal
    out = []
    for number, line in enumerate(data.splitlines(), 1):
        tokens = line.split()
        if tokens and tokens[0] in counts:
            counts[tokens[0]] += 1
        elif tokens and tokens[0] in (b"f", b"l", b"p"):
            corners = []
            for corner in tokens[1:]:
                slots = corner.split(b"/")
                if any(v.startswith(b"-") and not v[1:].isdigit() for v in slots[:3]):
                    raise PointCloudError(f"{path}: line {number}: a face index is not a whole number "
                                          f"({corner.decode(errors='replace')!r})")
                slots = [str(counts[kinds[k]] + 1 + int(v)).encode() if v.startswith(b"-") else v
                         for k, v in enumerate(slots[:3])]
                corners.append(b"/".join(slots))
            line = b" ".join([tokens[0], *corners])
        out.append(line)
    return b"\n".join(out) + b"\n"


def _ply_polygon_mesh(data: bytes, path: Path):
    """A binary PLY mesh whose faces have different vertex counts (Blender writes quads and
    triangles in one list), read here and fanned into triangles, with the vertex colours; None for
    any other layout (trimesh's error stands then)."""
    import trimesh

    fmt, elements, body_start = _ply_header(data, path)
    if fmt == "ascii" or [e[0] for e in elements[:2]] != ["vertex", "face"]:
        return None
    header = data[:body_start].decode("ascii", errors="replace").splitlines()
    face_line = next(i for i, line in enumerate(header) if line.split()[:2] == ["element", "face"])
    face_props = [line.split() for line in header[face_line + 1:] if line.split()[:1] == ["property"]]
    face_props = face_props[:len(elements[1][2])]
    if [p[-1] for p in face_props if p[1] == "list"] not in (["vertex_indices"], ["vertex_index"]):
        return None
    order = PLY_FORMATS[fmt]
    columns = read_ply(data, path)
    vertex_size = np.dtype([(n, order + c) for n, c in elements[0][2]]).itemsize
    offset, triangles = body_start + elements[0][1] * vertex_size, []
    try:
        for _ in range(elements[1][1]):
            for prop in face_props:
                if prop[1] != "list":
                    offset += np.dtype(PLY_TYPES[prop[1]]).itemsize
                    continue
                count_type, item_type = np.dtype(order + PLY_TYPES[prop[2]]), np.dtype(order + PLY_TYPES[prop[3]])
                n = int(np.frombuffer(data, count_type, 1, offset)[0])
                corners = np.frombuffer(data, item_type, n, offset + count_type.itemsize).tolist()
                offset += count_type.itemsize + n * item_type.itemsize
                triangles += [(corners[0], corners[k], corners[k + 1]) for k in range(1, n - 1)]
    except ValueError:  # np.frombuffer past the end
        raise PointCloudError(f"{path}: binary PLY is truncated (declares {elements[1][1]} faces)") from None
    cloud = _cloud_from_columns(columns, CloudFormat(kind="ply"))
    faces = np.asarray(triangles, dtype=np.int64).reshape(-1, 3)
    if len(faces) and (faces.min() < 0 or faces.max() >= len(cloud)):
        raise PointCloudError(f"{path}: PLY faces index vertices outside 0..{len(cloud) - 1}")
    return trimesh.Trimesh(cloud.points, faces, vertex_colors=cloud.colors, process=False)


def _face_colors(mesh) -> np.ndarray | None:
    """(F, 3) uint8 colour of each face of a trimesh mesh: its vertex or face colours, its texture
    sampled at its corners' UVs (a face the mean of its corners), or its material's own colour (a
    glTF base colour, an OBJ ``Kd``); None where it carries none: no visual, trimesh's placeholder
    texture (a 2 x 2 grey image it makes for UVs without a material) or its default material grey."""
    import trimesh

    visual = mesh.visual
    if visual.kind in ("vertex", "face"):
        return np.asarray(visual.face_colors)[:, :3]
    if visual.kind != "texture":
        return None
    material = visual.material
    image = getattr(material, "image", None) or getattr(material, "baseColorTexture", None)
    if image is not None and visual.uv is not None and len(visual.uv) == len(mesh.vertices):
        corner = trimesh.visual.uv_to_color(visual.uv, image)[:, :3]  # (V, 3)
        if not (image.size == (2, 2) and (corner == 100).all()):  # trimesh.visual.material.color_image()
            return np.rint(corner[mesh.faces].mean(axis=1)).astype(np.uint8)
    color = np.asarray(getattr(material, "main_color", trimesh.visual.color.DEFAULT_COLOR))[:3]
    if (color == trimesh.visual.color.DEFAULT_COLOR[:3]).all():
        return None
    return np.tile(color.astype(np.uint8), (len(mesh.faces), 1))


# ---------------------------------------------------------------------------------------- PCD

def _open3d():
    try:
        import open3d
    except ImportError:
        raise PointCloudError(f"PCD files need the optional open3d package: {OPEN3D_HINT}") from None
    return open3d


def _read_pcd(path: Path) -> PointCloud:
    o3d = _open3d()
    pc = o3d.io.read_point_cloud(str(path), format="pcd")
    points = np.asarray(pc.points)
    if len(points) == 0 and path.stat().st_size > 0:
        raise PointCloudError(f"{path}: corrupt or empty PCD file")
    normals = np.asarray(pc.normals) if pc.has_normals() else None
    colors = np.asarray(pc.colors) if pc.has_colors() else None
    return PointCloud(points, normals, None if colors is None else _to_uint8_colors(colors),
                      format=CloudFormat(kind="pcd", point_dtype="float64"))


def _write_pcd(cloud: PointCloud, path: Path) -> None:
    o3d = _open3d()
    pc = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(cloud.points))
    if cloud.normals is not None:
        pc.normals = o3d.utility.Vector3dVector(cloud.normals)
    if cloud.colors is not None:
        pc.colors = o3d.utility.Vector3dVector(cloud.colors / 255.0)
    with atomic_path(path) as tmp:
        if not o3d.io.write_point_cloud(str(tmp), pc):
            raise OSError(f"{path}: open3d could not write the PCD file")


# ---------------------------------------------------------------------------------------- shared

def _to_uint8_colors(c: np.ndarray) -> np.ndarray:
    """Colours as uint8: floats in [0, 1] are scaled by 255, colours above 255 are 16-bit ones
    (0..65535, a PLY ``ushort``) scaled by 255 / 65535, anything else clipped to 0..255."""
    c = np.asarray(c)
    top = np.nanmax(c) if c.size and np.isfinite(c).any() else 0
    if c.dtype.kind == "f" and top <= 1.0:
        c = c * 255.0
    elif top > 255:
        c = c * (255.0 / 65535.0)
    return np.clip(np.round(np.nan_to_num(c.astype(np.float64))), 0, 255).astype(np.uint8)


def _cloud_from_columns(columns: dict[str, np.ndarray], fmt: CloudFormat) -> PointCloud:
    """Split named columns into points, normals, colours and the other properties."""
    points = np.stack([columns.pop(a) for a in "xyz"], axis=1)
    normals = np.stack([columns.pop(a) for a in NORMAL_NAMES], axis=1) if set(NORMAL_NAMES) <= set(columns) else None
    colors = None
    for names in COLOR_NAMES:
        if set(names) <= set(columns):
            colors = _to_uint8_colors(np.stack([columns.pop(a) for a in names], axis=1))
            break
    return PointCloud(points, normals, colors, columns, fmt)
