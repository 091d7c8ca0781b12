"""PartNet chair labels -> the synthetic family's leaf labels, for evaluating on real PartNet clouds.

PartNet's ``Chair.txt`` (the ``semantics.txt`` beside a PartNet example) numbers its label paths
from 1, one per line. Each fine PartNet leaf label path maps to the
synthetic leaf label it plays the role of (``structedit.vocabulary.PARTNET_CHAIR_TO_SYNTHETIC``), or
to None where the synthetic family has no such part (head rests, knobs, foot rests): those points
count as "other" and are ignored by the mIoU.
"""
from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from structedit.errors import InputError
from structedit.vocabulary import PARTNET_CHAIR_TO_SYNTHETIC



def read_partnet_semantics(path: str | os.PathLike) -> dict[int, str]:
    """PartNet's ``<id> <label/path> <kind>`` lines -> {id: path}."""
    ids = {}
    for n, line in enumerate(Path(path).read_text().splitlines(), 1):
        tokens = line.split()
        if not tokens:
            continue
        if len(tokens) != 3 or not tokens[0].isdigit():
            raise InputError(f"{path}:{n}: expected '<id> <label/path> <kind>'")
        ids[int(tokens[0])] = tokens[1]
    return ids


def partnet_to_classes(labels: np.ndarray, semantics: dict[int, str], classes: tuple[str, ...]) -> np.ndarray:
    """PartNet label ids (N,) -> class ids (N,) into ``classes`` plus one: the class of the same path
    when ``classes`` has it (PartNet's own vocabulary), else of the synthetic counterpart (0 = none)."""
    index = {p: c + 1 for c, p in enumerate(classes)}
    table = {}
    for pid, path in semantics.items():
        if path in index:  # the classes are PartNet's own (the furniture segmenter's)
            table[pid] = index[path]
        elif path in PARTNET_CHAIR_TO_SYNTHETIC:
            target = PARTNET_CHAIR_TO_SYNTHETIC[path]
            table[pid] = 0 if target is None else index[target]
    unknown = sorted(set(np.unique(labels).tolist()) - set(table))
    if unknown:
        raise InputError(f"PartNet label ids {unknown[:5]} are not leaf labels of the chair semantics")
    return np.array([table[int(v)] for v in labels], dtype=np.int64)
