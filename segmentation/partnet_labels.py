"""PartNet chair labels -> the synthetic family's leaf labels, for evaluating on real PartNet clouds.

PartNet's ``Chair.txt`` (the ``semantics.txt`` beside a PartNet example) numbers its label paths
from 1, one per line. ``PARTNET_CHAIR_TO_SYNTHETIC`` maps each fine PartNet leaf label path to the
synthetic leaf label it plays the role of, or to None where the synthetic family has no such part
(head rests, knobs, foot rests): those points count as "other" and are ignored by the mIoU.
Seat parts all become the one ``chair_seat`` leaf; every kind of leg, foot and pedestal a ``leg``;
runners ``bar_stretcher``; arm bars ``armrest`` (horizontal) or ``armsupport`` (vertical).
"""
from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from structedit.errors import InputError

S = "chair/"
PARTNET_CHAIR_TO_SYNTHETIC: dict[str, str | None] = {
    "chair/chair_head/headrest": None,
    "chair/chair_head/head_connector": None,
    "chair/chair_back/back_surface/back_surface_vertical_bar": S + "chair_back/back_surface/back_surface_vertical_bar",
    "chair/chair_back/back_surface/back_surface_horizontal_bar": S + "chair_back/back_surface/back_surface_horizontal_bar",
    "chair/chair_back/back_surface/back_single_surface": S + "chair_back/back_surface/back_single_surface",
    "chair/chair_back/back_connector": S + "chair_back/back_frame/back_frame_vertical_bar",
    "chair/chair_back/back_support": S + "chair_back/back_frame/back_frame_vertical_bar",
    "chair/chair_back/back_frame/back_frame_vertical_bar": S + "chair_back/back_frame/back_frame_vertical_bar",
    "chair/chair_back/back_frame/back_frame_horizontal_bar": S + "chair_back/back_frame/back_frame_horizontal_bar",
    "chair/chair_back/back_frame/back_holistic_frame": S + "chair_back/back_frame/back_frame_vertical_bar",
    "chair/chair_arm/arm_sofa_style": S + "chair_arm/armrest",
    "chair/chair_arm/arm_horizontal_bar": S + "chair_arm/armrest",
    "chair/chair_arm/arm_near_vertical_bar": S + "chair_arm/armsupport",
    "chair/chair_arm/arm_writing_table": S + "chair_arm/armrest",
    "chair/chair_arm/arm_holistic_frame": S + "chair_arm/armrest",
    "chair/chair_arm/arm_connector": S + "chair_arm/armsupport",
    "chair/chair_base/star_leg_base/star_leg_set/caster/wheel": S + "chair_base/leg",
    "chair/chair_base/star_leg_base/star_leg_set/caster/caster_stem": S + "chair_base/leg",
    "chair/chair_base/star_leg_base/star_leg_set/leg": S + "chair_base/leg",
    "chair/chair_base/star_leg_base/central_support": S + "chair_base/leg",
    "chair/chair_base/star_leg_base/mechanical_control/knob": None,
    "chair/chair_base/star_leg_base/mechanical_control/lever": None,
    "chair/chair_base/regular_leg_base/foot": S + "chair_base/leg",
    "chair/chair_base/regular_leg_base/runner": S + "chair_base/bar_stretcher",
    "chair/chair_base/regular_leg_base/bar_stretcher": S + "chair_base/bar_stretcher",
    "chair/chair_base/regular_leg_base/rocker": S + "chair_base/leg",
    "chair/chair_base/regular_leg_base/leg": S + "chair_base/leg",
    "chair/chair_base/foot_base/foot": S + "chair_base/leg",
    "chair/chair_base/pedestal_base/pedestal": S + "chair_base/leg",
    "chair/chair_base/pedestal_base/central_support": S + "chair_base/leg",
    "chair/chair_seat/seat_support": S + "chair_seat",
    "chair/chair_seat/seat_frame/seat_holistic_frame": S + "chair_seat",
    "chair/chair_seat/seat_frame/seat_frame_bar": S + "chair_seat",
    "chair/chair_seat/seat_surface/seat_surface_bar": S + "chair_seat",
    "chair/chair_seat/seat_surface/seat_single_surface": S + "chair_seat",
    "chair/footrest/chair_base": None,
    "chair/footrest/chair_seat/seat_support": None,
    "chair/footrest/chair_seat/seat_surface": None,
}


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
    """PartNet label ids (N,) -> class ids (N,) into ``classes`` plus one (0 = no synthetic counterpart)."""
    index = {p: c + 1 for c, p in enumerate(classes)}
    table = {}
    for pid, path in semantics.items():
        if path in PARTNET_CHAIR_TO_SYNTHETIC:
            target = PARTNET_CHAIR_TO_SYNTHETIC[path]
            table[pid] = 0 if target is None else index[target]
    unknown = sorted(set(np.unique(labels).tolist()) - set(table))
    if unknown:
        raise InputError(f"PartNet label ids {unknown[:5]} are not leaf labels of the chair semantics")
    return np.array([table[int(v)] for v in labels], dtype=np.int64)
