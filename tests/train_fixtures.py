"""Shared fixtures of the training and evaluation tests: a tiny synthetic folder and tiny runs.

The folder has the layout of ``structedit synth --sources 5`` (3 train, 2 test sources per kind)
but only the first 12 variants of each source (back 0, leg 0, every stretcher and arm), so it is
written in a fraction of a second; its transfer tuples follow the dataset's ground-truth rule.
"""
from __future__ import annotations

import functools
import json
from pathlib import Path

import pytest

TINY = ["--hidden", "16", "--latent", "16"]
SOURCES, TRAIN_SOURCES = 5, 3
VARIANTS = range(12)


@functools.lru_cache(maxsize=None)
def _synth(base: str) -> Path:
    from structedit.partnet_io import save_shape
    from structedit.synthetic import build_shape, first_identical_variant, source_params
    from structedit.synthetic.transfer import COLUMNS, column_filename, column_kinds, transfer_variant
    from structedit.synthetic.writer import build_index, shape_id

    out = Path(base) / "synth_tiny"
    kinds = ("chair", "sofa", "stool")
    for kind in kinds:
        (out / kind).mkdir(parents=True)
        for s in range(SOURCES):
            params = source_params(0, kind, s)
            for v in VARIANTS:
                save_shape(build_shape(kind, params, v), out / kind / f"{shape_id(s, v)}.json")
        for split, sources in (("train", range(TRAIN_SOURCES)), ("test", range(TRAIN_SOURCES, SOURCES))):
            (out / kind / f"{split}.txt").write_text("".join(f"{shape_id(s, v)}\n" for s in sources for v in VARIANTS))
    (out / "transfer").mkdir()
    for column in COLUMNS:
        src, dst = column_kinds(column)
        lines = []
        for a in VARIANTS:
            for b in VARIANTS:
                d = transfer_variant(src, dst, a, b, a)
                if first_identical_variant(src, a) != first_identical_variant(src, b) and d in VARIANTS:
                    lines.append(f"{shape_id(3, a)} {shape_id(3, b)} {shape_id(4, a)} {shape_id(4, d)}\n")
        (out / "transfer" / column_filename(column)).write_text("".join(lines[:6]))
    index = build_index(0, SOURCES, kinds, COLUMNS, 6)
    (out / "index.json").write_text(json.dumps(index))
    return out


@pytest.fixture
def synth_dir(tmp_path_factory) -> Path:
    """A tiny `structedit synth`-layout folder (see the module docstring), written once per session."""
    return _synth(str(tmp_path_factory.getbasetemp()))


def train_args(data: Path, out: Path, *extra: str) -> list[str]:
    """`structedit train` arguments of a tiny, quick run."""
    return ["--data", str(data), "--out", str(out), "--batch-size", "3", "--threads", "1", *TINY, *extra]
