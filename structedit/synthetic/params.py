"""The 8 global parameters of a synthetic source shape and their seeded sampling.

Ranges as the original generator (all uniform, lengths in the generator's units before the
unit-sphere normalisation): leg width U(0.02, 0.07), leg height U(0.1, 0.4), seat width and depth
U(0.4, 1.0), seat height (its thickness) U(0.02, 0.1), back height U(0.2, 0.5), back width
U(seat width - 0.1, seat width), back depth (thickness) U(0.02, 0.1).

Every (seed, kind, source) triple has its own random stream (``source_params``), so the sources of a
small dataset are the first sources of a larger one with the same seed, and chairs, sofas and stools
are independent draws (as the original's three separate generator runs).
"""
from __future__ import annotations

from dataclasses import asdict, dataclass, fields

import numpy as np

from ..errors import InputError

RANGES = {
    "leg_width": (0.02, 0.07),
    "leg_height": (0.1, 0.4),
    "seat_width": (0.4, 1.0),
    "seat_depth": (0.4, 1.0),
    "seat_height": (0.02, 0.1),
    "back_height": (0.2, 0.5),
    "back_depth": (0.02, 0.1),
}
BACK_WIDTH_SLACK = 0.1  # back width ~ U(seat_width - 0.1, seat_width)
KIND_STREAMS = {"chair": 0, "sofa": 1, "stool": 2}


@dataclass(frozen=True)
class SourceParams:
    """The global parameters of one source shape (all variants of a source share them)."""

    leg_width: float
    leg_height: float
    seat_width: float
    seat_depth: float
    seat_height: float  # seat thickness
    back_height: float
    back_width: float
    back_depth: float  # back thickness

    def to_dict(self) -> dict[str, float]:
        return asdict(self)

    @classmethod
    def from_dict(cls, data: dict) -> "SourceParams":
        names = [f.name for f in fields(cls)]
        missing = [n for n in names if n not in data]
        if missing:
            raise ValueError(f"source parameters lack {', '.join(missing)}")
        return cls(**{n: float(data[n]) for n in names})


def sample_params(rng: np.random.Generator) -> SourceParams:
    """Draw one source's parameters from ``rng`` (the back width depends on the seat width)."""
    v = {name: float(rng.uniform(lo, hi)) for name, (lo, hi) in RANGES.items()}
    v["back_width"] = float(rng.uniform(v["seat_width"] - BACK_WIDTH_SLACK, v["seat_width"]))
    return SourceParams(**v)


def source_params(seed: int, kind: str, source: int) -> SourceParams:
    """The parameters of source ``source`` of ``kind`` in the dataset made with ``seed``."""
    if kind not in KIND_STREAMS:
        raise InputError(f"unknown kind {kind!r}: use one of {', '.join(KIND_STREAMS)}")
    return sample_params(np.random.default_rng([seed, KIND_STREAMS[kind], source]))
