"""Atomic writes: a reader never sees a half-written file, a crash leaves the old one; a folder
written by ``staged_dir`` appears whole or not at all."""
from __future__ import annotations

import os
import shutil
import tempfile
from contextlib import ExitStack, contextmanager
from pathlib import Path
from typing import Iterator


@contextmanager
def atomic_path(path: str | os.PathLike) -> Iterator[Path]:
    """Yield a temporary path beside ``path``; on success it replaces ``path`` in one step."""
    path = Path(path)
    if path.is_dir():
        raise IsADirectoryError(f"cannot write {path}: it is a folder; name a file")
    try:
        fd, tmp = tempfile.mkstemp(dir=path.parent or ".", prefix=f".{path.name}.", suffix=".tmp" + path.suffix)
    except OSError as e:  # named by the file asked for, not by the temporary one
        raise OSError(e.errno, f"cannot write {path}: {e.strerror}") from None
    os.close(fd)
    try:
        yield Path(tmp)
        os.chmod(tmp, path.stat().st_mode & 0o777 if path.exists() else 0o666 & ~_umask())  # mkstemp made it 0600
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


@contextmanager
def atomic_paths(*paths: str | os.PathLike | None) -> Iterator[list[Path | None]]:
    """``atomic_path`` of several files at once (None: no file, None yielded): each replaces its file
    only when all were written, so a failure leaves every one of them as it was."""
    with ExitStack() as stack:
        yield [None if path is None else stack.enter_context(atomic_path(path)) for path in paths]


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def atomic_write_text(path: str | os.PathLike, text: str) -> None:
    with atomic_path(path) as tmp:
        tmp.write_text(text)


@contextmanager
def staged_dir(out: str | os.PathLike, keep_others: bool = False) -> Iterator[Path]:
    """Yield an empty temporary folder; on success its entries become ``out``'s (the caller has
    checked that ``out`` may be written), so that a failure or a kill leaves no partial output.

    A new ``out`` is the temporary folder, made beside it and renamed into place. An existing one
    stays where it is, so that a mount point, a symbolic link or the working folder can be the
    output: the temporary folder is made inside it, and on success the old entries (with
    ``keep_others``, only those the new ones replace) move aside into another hidden folder there,
    the new ones move in, and the old ones go (if a move fails, what moved goes back)."""
    out = Path(out)
    existed = out.is_dir()
    home = out if existed else out.absolute().parent
    home.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(dir=home, prefix=f".{out.absolute().name}.tmp-"))
    try:
        mask = os.umask(0)
        os.umask(mask)
        os.chmod(tmp, 0o777 & ~mask)  # mkdtemp made it 0700
        yield tmp
        if not existed:
            os.replace(tmp, out)
            return
        old = Path(tempfile.mkdtemp(dir=out, prefix=f".{out.absolute().name}.old-"))
        staged = {tmp.name, old.name}
        new = {entry.name for entry in tmp.iterdir()}
        _move_entries(out, old, skip=staged | ({e.name for e in out.iterdir()} - new if keep_others else set()))
        try:
            _move_entries(tmp, out)
        except OSError:
            _move_entries(out, tmp, skip=staged)
            _move_entries(old, out)
            raise
        shutil.rmtree(old, ignore_errors=True)
        tmp.rmdir()
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise


def _move_entries(src: Path, dst: Path, skip: set[str] = frozenset()) -> None:
    """Move every entry of ``src`` (but those named in ``skip``) into ``dst`` (the same file system);
    if one fails, the ones moved go back before the error is raised."""
    moved = []
    try:
        for entry in sorted(src.iterdir()):
            if entry.name not in skip:
                os.replace(entry, dst / entry.name)
                moved.append(entry.name)
    except OSError:
        for name in moved:
            os.replace(dst / name, src / name)
        raise
