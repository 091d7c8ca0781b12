"""Where a checkpoint came from: the data, the split, the seed, the steps, the schedule, the
commands and the code version, stored in the checkpoint itself (``"provenance"``).

A provenance record is a plain dict (strings, numbers, None, lists, dicts), so a checkpoint that
holds one still loads with ``torch.load(weights_only=True)``:

- ``data``: the data folder as given; ``data_fingerprint``: ``data_fingerprint(data)``;
  ``data_files``: how many files it holds; ``split``: the split trained (or fitted) on;
- ``seed``, ``steps`` (the optimizer steps done), ``schedule`` (a short description of the lr
  schedule);
- ``invocations``: one entry per command that worked on the run, oldest first
  (``{"command", "cwd", "git_commit", "git_dirty", "date", "start_step", "end_step"}``: ``cwd``, the
  folder the command ran in, reads its relative paths and ``data``), so a resumed run lists each
  resume; ``git_commit`` is None when the code is not in a git checkout;
- ``parent`` (optional): ``parent_record(path)`` of the checkpoint a run started from (``--init``,
  the calibrated model, the frozen StructureNet whose codes an encoder regresses).

Files written before provenance existed carry none; ``structedit info`` says so and invents nothing.
"""
from __future__ import annotations

import datetime
import hashlib
import os
import shlex
import subprocess
from pathlib import Path
from typing import Any, Sequence

from .errors import InputError

KEY = "provenance"
TEXT_LIMIT = 1 << 20  # *.txt lists up to 1 MiB are hashed whole (index.json always)


def data_fingerprint(folder: str | os.PathLike) -> tuple[str, int]:
    """(``"sha256:<hex>"``, number of files) of a data folder: a hash of every file's relative path
    and size, plus the bytes of its index and list files (``index.json``, and ``*.txt`` up to 1 MiB
    each: the split lists, the transfer tuples).

    Deterministic (sorted paths; modification times are left out, so a folder regenerated with
    the same content keeps its fingerprint) and cheap: one ``stat`` per file (the 57,600-shape set:
    about 2 s on the shared 2-core machine under load). Hidden files (atomic writes' temporaries)
    are skipped.
    """
    root = Path(folder)
    if not root.is_dir():
        raise FileNotFoundError(f"{root}: no such data folder")
    files, pending = [], [""]  # (relative posix path, size, path); folders still to list
    while pending:  # plain os calls: pathlib costs 5x more per file here
        rel_dir = pending.pop()
        with os.scandir(os.path.join(root, rel_dir)) as listing:
            for entry in listing:
                if entry.name.startswith("."):
                    continue
                rel = f"{rel_dir}/{entry.name}" if rel_dir else entry.name
                if entry.is_dir():
                    pending.append(rel)
                else:
                    files.append((rel, entry.stat().st_size, entry.path))
    digest = hashlib.sha256()
    for rel, size, path in sorted(files):
        digest.update(f"{rel}\t{size}\n".encode())
        name = rel.rsplit("/", 1)[-1]
        if name == "index.json" or (name.endswith(".txt") and size <= TEXT_LIMIT):
            with open(path, "rb") as f:
                digest.update(f.read())
    return f"sha256:{digest.hexdigest()}", len(files)


def git_state(where: str | os.PathLike | None = None) -> tuple[str | None, bool | None]:
    """(commit, dirty) of the git checkout that holds ``where`` (default: this package's code);
    (None, None) when it is not in one or git is not installed. ``dirty``: tracked files differ
    from the commit."""
    where = Path(where) if where is not None else Path(__file__).resolve().parent

    def git(*args: str) -> str | None:
        try:
            done = subprocess.run(["git", "-C", str(where), *args], capture_output=True, text=True, timeout=10)
        except (OSError, subprocess.SubprocessError):
            return None
        return done.stdout.strip() if done.returncode == 0 else None

    commit = git("rev-parse", "HEAD")
    if commit is None:
        return None, None
    status = git("status", "--porcelain", "--untracked-files=no")
    return commit, (bool(status) if status is not None else None)


def command_line(prog: str, argv: Sequence[str]) -> str:
    """The command as a user would type it again: ``prog`` and the shell-quoted arguments."""
    return " ".join([prog, *(shlex.quote(str(a)) for a in argv)])


def invocation(command: str, start_step: int) -> dict[str, Any]:
    """The record of one command working on a run (``end_step`` is filled in when it saves)."""
    commit, dirty = git_state()
    return {"command": command, "cwd": os.getcwd(), "git_commit": commit, "git_dirty": dirty,
            "date": datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M:%S UTC"),
            "start_step": int(start_step), "end_step": int(start_step)}


def run_record(*, data: str | os.PathLike, split: str, seed: int, steps: int, schedule: str,
               invocations: list[dict[str, Any]], **extra: Any) -> dict[str, Any]:
    """A provenance record (fields in the module docstring); ``extra`` adds run-specific fields."""
    fingerprint, files = data_fingerprint(data)
    return {"data": str(data), "data_fingerprint": fingerprint, "data_files": files, "split": split,
            "seed": int(seed), "steps": int(steps), "schedule": schedule, "invocations": list(invocations), **extra}


def previous_invocations(checkpoint: dict[str, Any] | None) -> list[dict[str, Any]]:
    """The invocations recorded in a checkpoint being resumed; a checkpoint without provenance
    gives one entry that says its earlier commands were not recorded."""
    if checkpoint is None:
        return []
    record = checkpoint.get(KEY)
    if record is None:
        return [{"command": "not recorded (written before provenance)", "end_step": checkpoint.get("step")}]
    return list(record.get("invocations", []))


def check_resumed_data(data: str | os.PathLike, record: dict[str, Any] | None) -> None:
    """InputError when ``data`` is not the data folder the resumed run of provenance ``record`` trained
    on (another fingerprint): a resumed run keeps its data, so that its record stays true."""
    if not record or "data_fingerprint" not in record:
        return
    if data_fingerprint(data)[0] != record["data_fingerprint"]:
        raise InputError(f"--data {data} is not the resumed run's data ({record.get('data')}: its files differ); "
                         "a resumed run keeps its data: name another --out to train on this folder")

def parent_record(path: str | os.PathLike, checkpoint: dict[str, Any] | None = None) -> dict[str, Any]:
    """Which file a run started from: its path, SHA-256 and its own provenance (None if it has none)."""
    path = Path(path)
    digest = hashlib.sha256(path.read_bytes()).hexdigest()
    if checkpoint is None:
        import torch

        checkpoint = torch.load(path, map_location="cpu", weights_only=True)
    record = checkpoint.get(KEY) if isinstance(checkpoint, dict) else None
    return {"file": str(path), "sha256": digest, KEY: record}
