"""Derived dimensions of one source under one leg mode (before normalisation).

Frame: y up, x across the seat (width), z front-to-back with the front at +z; the floor is y = 0.
The leg mode is 0 (short legs) or 0.7 (long legs) as in the original generator: long legs are
``leg_width*(1+m)`` thick and ``leg_height*(1+m)`` long, the seat is ``1+1.5m`` times thicker and the
back ``1+0.8m`` times taller and ``1+1.2m`` times thicker (the original scales the back by the same
mode: a long-legged variant is a heavier chair). Every other size derives from these.
"""
from __future__ import annotations

from dataclasses import dataclass

from .params import SourceParams

LEG_MODES = (0.0, 0.7)  # leg sub-index 0 (short), 1 (long)
STRETCHER_HEIGHT = 0.03  # fixed vertical size of every stretcher bar
STRETCHER_WIDTH_FACTOR = 0.6  # stretcher width = 0.6 * leg thickness
STRETCHER_LEVEL = 0.3  # stretcher centres at this fraction of the leg length above the floor


@dataclass(frozen=True)
class Layout:
    """Sizes and positions shared by the part builders."""

    params: SourceParams
    leg_mode: float

    @property
    def leg_thickness(self) -> float:
        return self.params.leg_width * (1 + self.leg_mode)

    @property
    def leg_length(self) -> float:
        return self.params.leg_height * (1 + self.leg_mode)

    @property
    def seat_thickness(self) -> float:
        return self.params.seat_height * (1 + 1.5 * self.leg_mode)

    @property
    def seat_bottom(self) -> float:
        return self.leg_length

    @property
    def seat_top(self) -> float:
        return self.seat_bottom + self.seat_thickness

    @property
    def back_height(self) -> float:
        return self.params.back_height * (1 + 0.8 * self.leg_mode)

    @property
    def back_depth(self) -> float:
        return self.params.back_depth * (1 + 1.2 * self.leg_mode)

    @property
    def leg_offsets(self) -> tuple[float, float]:
        """|x| and |z| of the leg centres: legs stand under the seat's corners."""
        t = self.leg_thickness
        return self.params.seat_width / 2 - t / 2, self.params.seat_depth / 2 - t / 2
