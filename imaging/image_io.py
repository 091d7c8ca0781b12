"""Reading images of any size and format into RGB, and cropping the object on a plain background.

``load_image`` accepts a path (PNG, JPG, anything OpenCV reads; a photo turned by its EXIF orientation,
as viewers show it) or an array: grey, RGB or RGBA,
uint8, uint16 or floats in [0, 1]; RGBA is composited on a background colour. ``crop_to_foreground``
compares every pixel with the border's colour, crops a square around the pixels that differ and
resizes it, so a render and a photo of an object on a plain backdrop end up framed alike.
"""
from __future__ import annotations

import os
import sys
from contextlib import contextmanager
from pathlib import Path
from typing import Iterator, Sequence, Union

import cv2
import numpy as np

from structedit.errors import InputError

ImageInput = Union[str, os.PathLike, np.ndarray]
FOREGROUND_THRESHOLD = 40  # sum of |channel - border colour| above which a pixel is the object
CROP_MARGIN = 0.08  # fraction of the object's larger side added on every side


def load_image(image: ImageInput, background: Sequence[int] = (255, 255, 255)) -> np.ndarray:
    """Path or array -> (H, W, 3) uint8 RGB. Arrays are taken as grey/RGB/RGBA (not BGR).

    Raises FileNotFoundError for a missing file and ValueError for unreadable or empty images.
    """
    if isinstance(image, np.ndarray):
        array = image
    else:
        path = Path(image)
        if path.is_dir():
            raise IsADirectoryError(f"{path}: is a directory, not an image file")
        if not path.is_file():
            raise FileNotFoundError(f"image not found: {path}")
        with native_stderr_silenced():  # libpng's own "libpng warning: iCCP ..." lines
            array = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)  # keeps alpha and 16 bits, ignores EXIF orientation
            if array is not None and (array.ndim == 2 or array.shape[2] == 3) and _has_exif(path):
                array = cv2.imread(str(path), cv2.IMREAD_ANYDEPTH | cv2.IMREAD_ANYCOLOR)  # a phone photo, turned
        if array is None:
            raise InputError(f"cannot read image {path}: not an image file or corrupt")
        if array.ndim == 3 and array.shape[2] == 3:
            array = cv2.cvtColor(array, cv2.COLOR_BGR2RGB)
        elif array.ndim == 3 and array.shape[2] == 4:
            array = cv2.cvtColor(array, cv2.COLOR_BGRA2RGBA)
    return to_rgb(array, background)


@contextmanager
def native_stderr_silenced() -> Iterator[None]:
    """File descriptor 2 sent to the null device while the block runs: what C libraries print
    there (libpng's warnings and errors about a damaged chunk) does not reach the terminal; the
    caller words its own error when the read fails."""
    sys.stderr.flush()
    saved, null = os.dup(2), os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(null, 2)
        yield
    finally:
        os.dup2(saved, 2)
        os.close(saved)
        os.close(null)


def load_photo(image: ImageInput) -> np.ndarray:
    """``load_image`` of an image a command reads an object from: InputError when every pixel has
    one colour (a blank or fully transparent image shows nothing to read)."""
    rgb = load_image(image)
    if (rgb == rgb.reshape(-1, 3)[0]).all():
        where = image if isinstance(image, (str, Path)) else "the image"
        raise InputError(f"{where}: every pixel has one colour: no object to read")
    return rgb


def _has_exif(path: Path) -> bool:
    """Whether the file's first 64 KiB hold an EXIF block (where a camera writes its orientation)."""
    with open(path, "rb") as f:
        return b"Exif\x00\x00" in f.read(65536)


def to_rgb(array: np.ndarray, background: Sequence[int] = (255, 255, 255)) -> np.ndarray:
    """Grey (H, W) / (H, W, 1), RGB or RGBA array of uint8, uint16 or float -> (H, W, 3) uint8."""
    a = np.asarray(array)
    if a.ndim == 2:
        a = a[..., None]
    if a.ndim != 3 or a.shape[2] not in (1, 3, 4) or a.shape[0] == 0 or a.shape[1] == 0:
        raise InputError(f"an image must be (H, W), (H, W, 3) or (H, W, 4), got shape {a.shape}")
    if a.dtype == np.uint8 and a.shape[2] == 3:
        return a.copy()  # no float copy: a 24-megapixel photo needs 72 MB, not 600
    if a.dtype == np.uint8:
        f = a.astype(np.float32)
    elif a.dtype == np.uint16:
        f = a.astype(np.float32) / 257.0
    elif np.issubdtype(a.dtype, np.floating) or a.dtype == bool:
        f = a.astype(np.float32)
        f = f * 255.0 if f.size and np.nanmax(f) <= 1.0 else f
        f = np.nan_to_num(f)
    else:
        f = a.astype(np.float32)
    f = np.clip(f, 0, 255)
    if f.shape[2] == 1:
        f = np.repeat(f, 3, axis=2)
    elif f.shape[2] == 4:
        alpha = f[..., 3:] / 255.0
        f = f[..., :3] * alpha + np.asarray(background, dtype=np.float32) * (1 - alpha)
    return np.round(f).astype(np.uint8)


def border_color(image: np.ndarray) -> np.ndarray:
    """(3,) median colour of the outermost rows and columns of an (H, W, 3) image."""
    border = np.concatenate([image[0], image[-1], image[:, 0], image[:, -1]])
    return np.median(border, axis=0)


def foreground_mask(image: np.ndarray, threshold: float = FOREGROUND_THRESHOLD) -> np.ndarray:
    """(H, W) bool: pixels whose colour differs from the border colour (specks removed)."""
    diff = np.abs(image.astype(np.int16) - np.round(border_color(image)).astype(np.int16)).sum(-1, dtype=np.int32)
    mask = (diff > threshold).astype(np.uint8)
    if min(mask.shape) >= 32:
        mask = cv2.morphologyEx(mask, cv2.MORPH_OPEN, np.ones((3, 3), np.uint8))
    return mask.astype(bool)


def crop_to_foreground(image: np.ndarray, size: int, margin: float = CROP_MARGIN,
                       threshold: float = FOREGROUND_THRESHOLD) -> np.ndarray:
    """(H, W, 3) uint8 -> (size, size, 3): a square around the pixels that differ from the border
    colour, padded with that colour, resized. An image with no foreground is squared whole."""
    h, w = image.shape[:2]
    mask = foreground_mask(image, threshold)
    rows, cols = np.flatnonzero(mask.any(1)), np.flatnonzero(mask.any(0))
    bbox = (0, h, 0, w) if len(rows) == 0 else (rows[0], rows[-1] + 1, cols[0], cols[-1] + 1)
    return square_crop(image, bbox, size, margin, border_color(image))


def square_crop(image: np.ndarray, bbox: tuple[float, float, float, float], size: int,
                margin: float = CROP_MARGIN, fill: Sequence[float] | None = None) -> np.ndarray:
    """(H, W, 3) -> (size, size, 3): the square around bbox = (top, bottom, left, right) (pixels, end
    exclusive) grown by ``margin`` of its larger side on every side, padded with ``fill`` (default:
    the border colour) where it leaves the image, resized to ``size``."""
    h, w = image.shape[:2]
    top, bottom, left, right = bbox
    side = max(int(round(max(bottom - top, right - left) * (1 + 2 * margin))), 1)
    y0 = int(round((top + bottom) / 2 - side / 2))
    x0 = int(round((left + right) / 2 - side / 2))
    fill = border_color(image) if fill is None else fill
    pad = max(0, -y0, -x0, y0 + side - h, x0 + side - w)
    if pad:
        image = cv2.copyMakeBorder(image, pad, pad, pad, pad, cv2.BORDER_CONSTANT,
                                   value=tuple(float(v) for v in fill))
    square = np.ascontiguousarray(image[y0 + pad:y0 + pad + side, x0 + pad:x0 + pad + side])
    interpolation = cv2.INTER_AREA if side > size else cv2.INTER_LINEAR
    return cv2.resize(square, (size, size), interpolation=interpolation)
