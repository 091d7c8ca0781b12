"""ShapeAssembly programs -> a StructureNet folder of labelled, unit-sphere, y-up part hierarchies.

Output layout (what ``StructureNetDataset`` reads)::

    DIR/<cat>_hier/<id>.json          one PartNet-format hierarchy per program (``label_program``)
    DIR/<cat>_hier/train.txt          ids of the train split (successfully imported ones)
    DIR/<cat>_hier/test.txt           ids of the held-out test split
    DIR/<cat>_hier/import_failures.txt   "<id>\\t<reason>" per program that failed (skipped)
    DIR/<cat>_hier/taxonomy.txt       the taxonomy's name, when it is not the category's PartNet one

``taxonomy="synthetic"`` (chairs only) writes the shapes in the segmenter's vocabulary
(``structedit.vocabulary.coarsen_chair``), the form the pipeline's bundled real-chair models use.

``<cat>`` is ``chair``, ``table`` or ``storagefurniture`` (category ``storage``; root label
``storage_furniture``). The test split is our own, since only PartNet's train programs are public:
the ``round(test_fraction * n)`` ids of the source folder with the smallest SHA-256 of
``"<seed>:<id>"``, so it depends only on the seed, the fraction and the set of ids (not on their
order, nor on which programs fail). The folder is written whole or not at all; a failing program leaves no
file. Programs fail when they cannot be parsed or executed, or when the labelled tree breaks the
limits (a node with more than 10 children, as StructureNet's lists leave out).
"""
from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Iterable

import numpy as np

from ..atomic import atomic_write_text, staged_dir
from ..errors import InputError
from ..partnet_io import shape_to_dict
from ..shape import ShapeError
from .executor import execute_file
from .labels import label_program
from .program import ProgramError
from ..vocabulary import coarsen_chair

FOLDERS = {"chair": "chair_hier", "table": "table_hier", "storage": "storagefurniture_hier"}
SPLITS = ("train", "test", "all")
TAXONOMIES = ("partnet", "synthetic")


@dataclass
class ImportReport:
    """What one import did: ids written per split, and (id, reason) of the programs skipped."""

    folder: Path
    written: dict[str, list[str]] = field(default_factory=lambda: {"train": [], "test": []})
    failures: list[tuple[str, str]] = field(default_factory=list)


def program_ids(source: Path) -> dict[str, Path]:
    """The programs of a folder (``<id>.txt``) or a single file, by id, sorted by id."""
    if source.is_file():
        return {source.stem: source}
    if not source.is_dir():
        raise FileNotFoundError(f"{source}: no such file or folder")
    files = sorted(source.glob("*.txt"), key=lambda p: (not p.stem.isdigit(), int(p.stem) if p.stem.isdigit() else 0,
                                                         p.stem))
    if not files:
        raise InputError(f"{source}: no program files (<id>.txt)")
    return {p.stem: p for p in files}


def held_out_ids(ids: Iterable[str], fraction: float, seed: int) -> set[str]:
    """The held-out ids: the ``round(fraction * n)`` with the smallest SHA-256 of ``"<seed>:<id>"``."""
    if not 0 <= fraction < 1:
        raise InputError(f"the test fraction must be in [0, 1), got {fraction}")
    ids = list(ids)
    ranked = sorted(ids, key=lambda i: hashlib.sha256(f"{seed}:{i}".encode()).hexdigest())
    return set(ranked[: round(fraction * len(ids))])


def import_programs(source: str | Path, category: str, out: str | Path, split: str = "all",
                    test_fraction: float = 0.15, seed: int = 0, progress: bool = False,
                    taxonomy: str = "partnet") -> ImportReport:
    """Execute, label, normalise and write every program of ``source`` of the chosen ``split``, in the
    category's PartNet taxonomy or (chairs) the synthetic one, into ``out/<cat>_hier`` through
    ``staged_dir`` (a stopped import leaves the folder as it was; files of an earlier import that
    this one does not write stay)."""
    if category not in FOLDERS:
        raise InputError(f"unknown category {category!r}: use one of {', '.join(FOLDERS)}")
    if split not in SPLITS:
        raise InputError(f"unknown split {split!r}: use one of {', '.join(SPLITS)}")
    if taxonomy not in TAXONOMIES or (taxonomy == "synthetic" and category != "chair"):
        raise InputError(f"taxonomy {taxonomy!r} is not available for {category}: use 'partnet'"
                         + (" or 'synthetic'" if category == "chair" else ""))
    programs = program_ids(Path(source))
    held_out = held_out_ids(programs, test_fraction, seed)
    folder = Path(out) / FOLDERS[category]
    check_taxonomy(folder, taxonomy)
    report = ImportReport(folder)
    chosen = [i for i in programs if split == "all" or (i in held_out) == (split == "test")]
    with staged_dir(folder, keep_others=True) as stage:
        _write_programs(stage, programs, chosen, held_out, category, split, taxonomy, report, progress)
    return report


def check_taxonomy(folder: Path, taxonomy: str) -> None:
    """InputError if ``folder`` already holds hierarchies of another taxonomy than ``taxonomy`` (an
    import of the other split goes into the folder of the first; one of another vocabulary may not)."""
    if not folder.is_dir() or not any(folder.glob("*.json")):
        return
    marker = folder / "taxonomy.txt"
    existing = marker.read_text().strip() if marker.is_file() else "partnet"
    if existing != taxonomy:
        raise InputError(f"{folder} holds {existing} hierarchies; import the {taxonomy} ones into another --out")


def _write_programs(stage: Path, programs: dict[str, Path], chosen: list[str], held_out: set[str], category: str,
                    split: str, taxonomy: str, report: ImportReport, progress: bool) -> None:
    """Execute, label and write the ``chosen`` programs into ``stage`` (``report`` collects what happened)."""
    from tqdm import tqdm

    if taxonomy != "partnet":
        atomic_write_text(stage / "taxonomy.txt", f"{taxonomy}\n")
    for shape_id in tqdm(chosen, unit="program", disable=not progress, desc=f"import {category}"):
        try:
            with np.errstate(over="raise"):  # an overflow is this program's failure, not a warning and a flat shape
                shape = label_program(execute_file(programs[shape_id]), category, normalize=True, name=shape_id)
            if taxonomy == "synthetic":
                shape = coarsen_chair(shape)
            text = json.dumps(shape_to_dict(shape), indent=1)
        except (ProgramError, ShapeError) as e:
            report.failures.append((shape_id, str(e)))
            continue
        except FloatingPointError:
            report.failures.append((shape_id, "its numbers overflow (a size or place beyond floating point)"))
            continue
        atomic_write_text(stage / f"{shape_id}.json", text)
        report.written["test" if shape_id in held_out else "train"].append(shape_id)
    for name in ("train", "test"):
        if split in (name, "all"):
            atomic_write_text(stage / f"{name}.txt", "".join(f"{i}\n" for i in report.written[name]))
    atomic_write_text(stage / "import_failures.txt", "".join(f"{i}\t{why}\n" for i, why in report.failures))
