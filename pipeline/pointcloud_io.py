"""Point clouds on disk: PLY (ascii, binary little/big endian), XYZ/PTS text, NPY/NPZ, PCD (open3d).

The files are parsed by ``segmentation.point_io`` (one parser per format in the project); this
module turns the parsed columns into a ``PointCloud`` and writes clouds back.

A ``PointCloud`` holds points (N, 3), optional normals (N, 3), colours (N, 3) uint8 and extra
per-point properties (``label``, ``part``, ``intensity`` ...). ``read_cloud`` remembers how the
file was laid out (``CloudFormat``: kind, PLY encoding, column order, dtypes, NPZ keys) so that
``write_cloud(cloud, path, cloud.format)`` writes the same format back. Writes are atomic.

Text columns are interpreted by count (3: xyz; 4: xyz intensity; 6: xyz + normals when the three
extra columns are unit vectors, else colours when they look like colours (0..255 integers or
[0, 1] floats); 7: xyz intensity rgb; 9: xyz normals rgb; anything else: xyz + ``column_<k>``).
A PTS file may start with a line holding the point count. Colours read as floats in [0, 1] are
stored as uint8 and written back as floats.
"""
from __future__ import annotations

import re
import warnings
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from segmentation.point_io import load_numpy, read_ply, read_text_table
from structedit.atomic import atomic_path

SUPPORTED = (".ply", ".xyz", ".xyzn", ".xyzrgb", ".pts", ".txt", ".npy", ".npz", ".pcd")
OPEN3D_HINT = "pip install structedit-toolkit[open3d]"


class PointCloudError(ValueError):
    """A point-cloud file or array that cannot be used; the message names the file or the problem."""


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
    other_arrays : NPZ entries that are not per-point, written back verbatim.
    """

    kind: str = "ply"
    encoding: str = "binary_little_endian"
    columns: tuple[str, ...] = ()
    point_dtype: str = "float32"
    color_scale: int = 255
    points_key: str = "points"
    colors_key: str = "colors"
    count_line: bool = False
    other_arrays: dict = field(default_factory=dict)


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
    """The format kind of a file name by its extension; ``PointCloudError`` if unsupported."""
    suffix = Path(path).suffix.lower()
    kinds = {".ply": "ply", ".xyz": "xyz", ".xyzn": "xyz", ".xyzrgb": "xyz", ".txt": "xyz", ".pts": "pts",
             ".npy": "npy", ".npz": "npz", ".pcd": "pcd"}
    if suffix not in kinds:
        raise PointCloudError(f"{path}: unsupported point-cloud format {suffix or '(no extension)'!r} "
                              f"(supported: {', '.join(SUPPORTED)})")
    return kinds[suffix]


def read_cloud(path: str | Path) -> PointCloud:
    """Read a point cloud; the format comes from the extension. The file is never modified.

    Raises FileNotFoundError / IsADirectoryError / PermissionError (OSError) for files that
    cannot be opened and ``PointCloudError`` (ValueError) for unsupported or corrupt contents.
    """
    path = Path(path)
    kind = cloud_format_kind(path)
    if not path.exists():
        raise FileNotFoundError(f"{path}: no such file")
    if path.is_dir():
        raise IsADirectoryError(f"{path}: is a directory, not a point-cloud file")
    if path.stat().st_size == 0:
        raise PointCloudError(f"{path}: the file is empty")
    if kind == "pcd":
        return _read_pcd(path)
    if kind == "ply":
        try:
            return _read_ply(path)
        except ValueError as e:  # segmentation's PointFileError names the file already
            raise PointCloudError(str(e)) from None
    data = path.read_bytes()
    try:
        return {"xyz": _read_text, "pts": _read_text, "npy": _read_npy, "npz": _read_npz}[kind](data, kind)
    except ValueError as e:  # PointCloudError, or segmentation's PointFileError from the parsers
        raise PointCloudError(f"{path}: {e}") from None


def write_cloud(cloud: PointCloud, path: str | Path, fmt: CloudFormat | None = None) -> None:
    """Write ``cloud`` atomically in ``fmt`` (default: ``cloud.format`` when its kind matches the
    extension, else the extension's kind with default settings)."""
    path = Path(path)
    kind = cloud_format_kind(path)
    fmt = fmt or cloud.format
    if fmt.kind != kind:
        fmt = CloudFormat(kind=kind)
    if kind == "pcd":
        return _write_pcd(cloud, path)
    writer = {"ply": _write_ply, "xyz": _write_text, "pts": _write_text, "npy": _write_npy, "npz": _write_npz}[kind]
    with atomic_path(path) as tmp:
        with open(tmp, "wb") as f:
            writer(cloud, fmt, f)


# ---------------------------------------------------------------------------------------- PLY

NUMPY_TO_PLY = {"i1": "char", "u1": "uchar", "i2": "short", "u2": "ushort", "i4": "int", "u4": "uint",
                "f4": "float", "f8": "double"}
COLOR_NAMES = (("red", "green", "blue"), ("r", "g", "b"), ("diffuse_red", "diffuse_green", "diffuse_blue"))
NORMAL_NAMES = ("nx", "ny", "nz")


def _read_ply(path: Path) -> PointCloud:
    """Vertex properties via ``segmentation.point_io.read_ply``; the encoding from the header."""
    columns = read_ply(path)
    if not {"x", "y", "z"} <= set(columns):
        raise PointCloudError(f"{path}: PLY vertices lack x, y or z")
    with open(path, "rb") as f:
        match = re.search(rb"^format[ \t]+(\S+)", f.read(65536), re.MULTILINE)
    encoding = match.group(1).decode("ascii") if match else "binary_little_endian"
    fmt = CloudFormat(kind="ply", encoding=encoding, columns=tuple(columns),
                      point_dtype=columns["x"].dtype.name)
    return _cloud_from_columns(columns, fmt)


def _write_ply(cloud: PointCloud, fmt: CloudFormat, f) -> None:
    point_code = np.dtype(fmt.point_dtype).str[1:] if fmt.point_dtype in ("float32", "float64") else "f4"
    columns: list[tuple[str, np.ndarray]] = [(a, cloud.points[:, i].astype(point_code)) for i, a in enumerate("xyz")]
    if cloud.normals is not None:
        columns += [(a, cloud.normals[:, i].astype("f4")) for i, a in enumerate(NORMAL_NAMES)]
    if cloud.colors is not None:
        names = next((c for c in COLOR_NAMES if c[0] in fmt.columns), COLOR_NAMES[0])
        columns += [(a, cloud.colors[:, i]) for i, a in enumerate(names)]
    for name, values in cloud.properties.items():
        if values.ndim != 1:
            warnings.warn(f"property {name!r} is not one value per point; not written to PLY", stacklevel=3)
            continue
        columns.append((name, _ply_storable(values)))
    order = list(fmt.columns) + [n for n, _ in columns if n not in fmt.columns]
    rank = {n: i for i, n in enumerate(order)}
    columns.sort(key=lambda c: rank[c[0]])
    encoding = fmt.encoding if fmt.encoding in ("ascii", "binary_little_endian", "binary_big_endian") else "binary_little_endian"
    header = ["ply", f"format {encoding} 1.0", "comment written by structedit-toolkit", f"element vertex {len(cloud)}"]
    header += [f"property {NUMPY_TO_PLY[v.dtype.str[1:]]} {n}" for n, v in columns]
    f.write(("\n".join(header) + "\nend_header\n").encode("ascii"))
    if encoding == "ascii":
        formats = ["%.9g" if v.dtype.kind == "f" else "%d" for _, v in columns]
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

def _read_text(data: bytes, kind: str) -> PointCloud:
    values, count_line = read_text_table(data)
    names, scale = _guess_columns(values)
    columns = {n: values[:, i] for i, n in enumerate(names)}
    fmt = CloudFormat(kind=kind, columns=tuple(names), point_dtype="float64", color_scale=scale, count_line=count_line)
    return _cloud_from_columns(columns, fmt)


def _guess_columns(values: np.ndarray) -> tuple[list[str], int]:
    """Column names of an (N, k) table (see the module docstring) and the colour scale."""
    k = values.shape[1]
    names = ["x", "y", "z"] + [f"column_{i}" for i in range(3, k)]

    def color_scale(block):
        if block.size and ((block >= 0) & (block <= 255) & (block == np.round(block))).all() and block.max() > 1:
            return 255
        if block.size and ((block >= 0) & (block <= 1)).all():
            return 1
        return 0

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


def _write_text(cloud: PointCloud, fmt: CloudFormat, f) -> None:
    names = list(fmt.columns) or _default_columns(cloud, colors=True)
    table = np.empty((len(cloud), len(names)))
    formats = []
    for i, n in enumerate(names):
        table[:, i], is_int = _column(cloud, n, fmt.color_scale)
        formats.append("%d" if is_int else "%.9g")
    if fmt.count_line:
        f.write(f"{len(cloud)}\n".encode())
    np.savetxt(f, table, fmt=formats, delimiter=" ")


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

def _read_npy(data: bytes, kind: str) -> PointCloud:
    a = load_numpy(data, "NPY")
    if not isinstance(a, np.ndarray) or a.ndim != 2 or a.shape[1] < 3 or not np.issubdtype(a.dtype, np.number):
        raise PointCloudError(f"expected an (N, 3) (or (N, k >= 3)) numeric array, got shape {getattr(a, 'shape', '?')}")
    names, scale = _guess_columns(a.astype(np.float64))
    columns = {n: a[:, i] for i, n in enumerate(names)}
    return _cloud_from_columns(columns, CloudFormat(kind="npy", columns=tuple(names), point_dtype=a.dtype.name,
                                                    color_scale=scale))


def _write_npy(cloud: PointCloud, fmt: CloudFormat, f) -> None:
    names = list(fmt.columns) or _default_columns(cloud, colors=False)
    table = np.stack([_column(cloud, n, fmt.color_scale)[0] for n in names], axis=1)
    np.save(f, table.astype(fmt.point_dtype if fmt.point_dtype in ("float32", "float64") else "float32"))


POINT_KEYS = ("points", "xyz", "pos", "coords")
COLOR_KEYS = ("colors", "rgb", "colours")


def _read_npz(data: bytes, kind: str) -> PointCloud:
    z = load_numpy(data, "NPZ")
    if not hasattr(z, "files"):
        raise PointCloudError("not an NPZ archive")
    try:
        arrays = {k: z[k] for k in z.files}
    except (ValueError, OSError, EOFError) as e:
        raise PointCloudError(f"corrupt NPZ archive ({e})") from None
    key = next((k for k in POINT_KEYS if k in arrays), None)
    if key is None:
        raise PointCloudError(f"NPZ has no points (keys {', '.join(POINT_KEYS)}); it holds {sorted(arrays)}")
    points = arrays.pop(key)
    if points.ndim != 2 or points.shape[1] != 3 or not np.issubdtype(points.dtype, np.number):
        raise PointCloudError(f"NPZ {key!r}: expected an (N, 3) numeric array, got shape {points.shape}")
    n = len(points)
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
    dtype = fmt.point_dtype if fmt.point_dtype in ("float32", "float64") else "float32"
    arrays = dict(fmt.other_arrays)
    arrays[fmt.points_key] = cloud.points.astype(dtype)
    if cloud.normals is not None:
        arrays["normals"] = cloud.normals.astype(dtype)
    if cloud.colors is not None:
        arrays[fmt.colors_key] = cloud.colors if fmt.color_scale == 255 else (cloud.colors / 255.0).astype(np.float32)
    arrays.update(cloud.properties)
    np.savez(f, **arrays)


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
    """Colours as uint8: floats in [0, 1] are scaled by 255, anything else clipped to 0..255."""
    c = np.asarray(c)
    if c.dtype.kind == "f" and c.size and np.nanmax(c) <= 1.0:
        c = c * 255.0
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
