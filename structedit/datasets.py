"""Shape datasets on disk: the synthetic set of ``structedit synth`` and StructureNet/PartNet folders.

Both readers offer the same minimal interface (``ShapeDataset``), so training and evaluation code
takes either:

- ``kinds`` : tuple of str, the shape kinds (synthetic: "chair", "sofa", "stool"; StructureNet: the
  categories, e.g. "chair" for ``chair_hier/``).
- ``taxonomy`` : the ``Taxonomy`` of the labels (one for the whole dataset).
- ``ids(kind=None)`` : list of str, the ids of the split for one kind (``kind`` may be left out when
  the dataset has a single kind).
- ``entries()`` : list of (kind, id) over all kinds of the split, in ``kinds`` order.
- ``load(kind, id)`` : the ``Shape``; parsed once and cached in memory (the cached object is shared:
  copy it before modifying it). Any id present in the folder loads, whatever the split.
- ``shapes(kind=None)`` : list of ``Shape`` of ``ids(kind)``, or of all ``entries()`` when ``kind``
  is None.
- ``path(kind, id)`` : the JSON file; ``len(dataset)`` : the number of entries.

``SynthDataset`` adds the variant structure (``source``, ``variant``, ``sub_indices``, ``block``,
``first_identical``, ``params``) and the edit-transfer tuples (``transfer_tuples``).
"""
from __future__ import annotations

import json
import warnings
from pathlib import Path
from typing import Protocol, Sequence

from .errors import InputError
from .partnet_io import guess_taxonomy, load_shape, part_from_dict
from .shape import Shape
from .taxonomy import Taxonomy, load_taxonomy

SPLITS = ("train", "test", "all")
FILTERED_SUFFIX = "_no_other_less_than_10_parts"  # StructureNet's lists of shapes within the limits
CATEGORY_TAXONOMIES = {"chair": "partnet_chair", "table": "partnet_table", "storage": "partnet_storage",
                       "storagefurniture": "partnet_storage", "storage_furniture": "partnet_storage"}


class ShapeDataset(Protocol):
    """The interface both readers satisfy (see the module docstring)."""

    kinds: tuple[str, ...]
    taxonomy: Taxonomy

    def ids(self, kind: str | None = None) -> list[str]: ...
    def entries(self) -> list[tuple[str, str]]: ...
    def path(self, kind: str, id: str) -> Path: ...
    def load(self, kind: str, id: str) -> Shape: ...
    def shapes(self, kind: str | None = None) -> list[Shape]: ...
    def __len__(self) -> int: ...


class _CachedShapes:
    """Shared part of the readers: ids per kind, the file cache and the list methods."""

    kinds: tuple[str, ...]
    taxonomy: Taxonomy
    _ids: dict[str, list[str]]

    def __init__(self):
        self._cache: dict[tuple[str, str], Shape] = {}

    def _kind(self, kind: str | None) -> str:
        if kind is None:
            if len(self.kinds) != 1:
                raise InputError(f"the dataset holds several kinds ({', '.join(self.kinds)}); name one")
            return self.kinds[0]
        if kind not in self.kinds:
            raise InputError(f"kind {kind!r} is not in this dataset (kinds: {', '.join(self.kinds)})")
        return kind

    def path(self, kind: str, id: str) -> Path:
        raise NotImplementedError

    def ids(self, kind: str | None = None) -> list[str]:
        return list(self._ids[self._kind(kind)])

    def entries(self) -> list[tuple[str, str]]:
        return [(k, i) for k in self.kinds for i in self._ids[k]]

    def __len__(self) -> int:
        return sum(len(v) for v in self._ids.values())

    def load(self, kind: str, id: str) -> Shape:
        key = (self._kind(kind), str(id))
        if key not in self._cache:
            self._cache[key] = load_shape(self.path(*key), self.taxonomy)
        return self._cache[key]

    def shapes(self, kind: str | None = None) -> list[Shape]:
        keys = self.entries() if kind is None else [(self._kind(kind), i) for i in self.ids(kind)]
        return [self.load(k, i) for k, i in keys]


class SynthDataset(_CachedShapes):
    """A folder written by ``structedit synth`` (layout in ``structedit.synthetic.writer``).

    split: "train" | "test" | "all"; kinds: a subset of the kinds written (default: all of them).
    Ids are 5-digit strings, ``source = int(id) // 96`` and ``variant = int(id) % 96``.
    """

    def __init__(self, root: str | Path, split: str = "train", kinds: Sequence[str] | None = None):
        super().__init__()
        from .synthetic.writer import INDEX_FORMAT

        self.root = Path(root)
        index_path = self.root / "index.json"
        if not index_path.is_file():
            raise FileNotFoundError(f"{self.root}: not a synthetic dataset folder (no index.json)")
        try:
            self.index = json.loads(index_path.read_text())
        except json.JSONDecodeError as e:
            raise InputError(f"{index_path}: malformed JSON at line {e.lineno}") from None
        except UnicodeDecodeError:  # a binary file in its place
            raise InputError(f"{index_path}: not text, so not a {INDEX_FORMAT} index") from None
        if not isinstance(self.index, dict) or self.index.get("format") != INDEX_FORMAT:
            raise InputError(f"{index_path}: not a {INDEX_FORMAT} index")
        if split not in SPLITS:
            raise InputError(f"unknown split {split!r}: use one of {', '.join(SPLITS)}")
        written = tuple(self.index["kinds"])
        kinds = written if kinds is None else tuple(kinds)
        missing = [k for k in kinds if k not in written]
        if missing:
            raise InputError(f"{self.root}: holds no {', '.join(missing)} (kinds: {', '.join(written)})")
        self.split = split
        self.kinds = kinds
        self.taxonomy = load_taxonomy("synthetic")
        self.variants_per_source = int(self.index["variants_per_source"])
        self._ids = {k: self._split_ids(k) for k in kinds}

    def _split_ids(self, kind: str) -> list[str]:
        if self.split == "all":
            return list(self.index["data"][kind]["shapes"])
        return _read_list(self.root / kind / f"{self.split}.txt")

    def path(self, kind: str, id: str) -> Path:
        return self.root / self._kind(kind) / f"{id}.json"

    def source(self, id: str) -> int:
        return int(id) // self.variants_per_source

    def variant(self, id: str) -> int:
        return int(id) % self.variants_per_source

    def sub_indices(self, id: str) -> dict[str, int]:
        """{"back", "leg", "stretcher", "arm"} of the id's variant."""
        from .synthetic.variants import decode_variant

        return decode_variant(self.variant(id))

    def block(self, kind: str, source: int) -> list[str]:
        """The ids of all variants of one source (a group of edits with a known analogy)."""
        self._kind(kind)
        n = self.variants_per_source
        return [f"{source * n + v:05d}" for v in range(n)]

    def first_identical(self, kind: str, id: str) -> str:
        """The id of the first variant of the same source whose shape equals this one."""
        return self.index["data"][self._kind(kind)]["shapes"][id]["first_identical"]

    def params(self, kind: str, source: int):
        """The ``SourceParams`` of a source."""
        from .synthetic.params import SourceParams

        return SourceParams.from_dict(self.index["data"][self._kind(kind)]["params"][source])

    def transfer_tuples(self, column: str) -> list[tuple[str, str, str, str]]:
        """(A, B, C, D) ids of a column ("chair", "sofa", "stool", "chair->sofa", "chair->stool"):
        A, B of ``column_kinds(column)[0]``, C, D of ``[1]``; all from the test sources."""
        if column not in self.index["transfer"]:
            raise InputError(f"{self.root}: no transfer tuples for column {column!r} "
                             f"(columns: {', '.join(self.index['transfer'])})")
        rows = []
        path = self.root / self.index["transfer"][column]
        for n, line in enumerate(path.read_text().splitlines(), 1):
            t = line.split()
            if len(t) != 4:
                raise InputError(f"{path}:{n}: expected 4 ids 'A B C D'")
            rows.append(tuple(t))
        return rows

    @staticmethod
    def column_kinds(column: str) -> tuple[str, str]:
        """'chair->sofa' -> ('chair', 'sofa')."""
        from .synthetic.transfer import column_kinds

        return column_kinds(column)


class StructureNetDataset(_CachedShapes):
    """A StructureNet-format folder: ``<cat>_hier/<anno_id>.json`` plus split lists of anno_ids.

    root: a folder holding ``<cat>_hier/`` folders, or one ``<cat>_hier`` folder itself.
    split: "all" (every JSON file), a list file path, or a name resolved per category, in
    ``<cat>_hier/`` then ``root``, as ``<split>_no_other_less_than_10_parts.txt`` (StructureNet's
    lists of shapes within 10 children per node, which is what this toolkit reads) before
    ``<split>.txt``. Lines are anno_ids (a ``.json`` suffix is ignored).
    categories: the ``<cat>`` names to read (default: all found).
    taxonomy: a name/path/``Taxonomy``; default the name in ``<cat>_hier/taxonomy.txt`` (written by
    ``import-shapeassembly --taxonomy synthetic``), else from the category name (chair, table,
    storage furniture), else guessed from the first shape. One taxonomy serves every category.
    """

    def __init__(self, root: str | Path, split: str = "train", categories: Sequence[str] | None = None,
                 taxonomy: Taxonomy | str | None = None):
        super().__init__()
        self.root = Path(root)
        folders = structurenet_folders(self.root)
        if categories is not None:
            missing = [c for c in categories if c not in folders]
            if missing:
                raise InputError(f"{self.root}: no {missing[0]}_hier folder (found: {', '.join(folders)})")
            folders = {c: folders[c] for c in categories}
        self.split = split
        self.kinds = tuple(folders)
        self._folders = folders
        self._ids = {c: self._split_ids(c, split) for c in self.kinds}
        self.taxonomy = self._resolve_taxonomy(taxonomy)

    def _split_ids(self, category: str, split: str) -> list[str]:
        folder = self._folders[category]
        if split == "all":
            ids = [p.stem for p in sorted(folder.glob("*.json"))]
        else:
            listed = [i[:-5] if i.endswith(".json") else i for i in _read_list(self._split_file(folder, split))]
            ids = list(dict.fromkeys(listed))  # each shape once, in the list's order
            if len(ids) < len(listed):
                warnings.warn(f"{folder}: the {split} list names {len(listed) - len(ids)} shapes twice or more; "
                              "each is read once", stacklevel=2)
        missing = [i for i in ids if not (folder / f"{i}.json").is_file()]
        if missing:
            raise FileNotFoundError(f"{folder}: {len(missing)} listed shapes have no file, e.g. {missing[0]}.json")
        return ids

    def _split_file(self, folder: Path, split: str) -> Path:
        if Path(split).is_file():
            return Path(split)
        names = [f"{split}{FILTERED_SUFFIX}.txt", f"{split}.txt"]
        for name in names:
            for where in (folder, self.root):
                if (where / name).is_file():
                    return where / name
        found = sorted(p.name for p in {*folder.glob("*.txt"), *self.root.glob("*.txt")})
        raise FileNotFoundError(f"{folder}: no split list {' or '.join(names)} "
                                f"(lists found: {', '.join(found) or 'none'}; write one id per line, e.g. as "
                                "`structedit import-shapeassembly` does)")

    def _resolve_taxonomy(self, taxonomy: Taxonomy | str | None) -> Taxonomy:
        if isinstance(taxonomy, Taxonomy):
            return taxonomy
        if taxonomy is not None:
            return load_taxonomy(taxonomy)
        names = {_named_taxonomy(self._folders[c]) or CATEGORY_TAXONOMIES.get(c.lower()) for c in self.kinds}
        if len(names) == 1 and None not in names:
            return load_taxonomy(names.pop())
        if len(names - {None}) > 1:
            raise InputError(f"{self.root} holds {', '.join(f'{c}_hier' for c in self.kinds)}, each in its own "
                             f"vocabulary: name one category's folder, e.g. {self.root / (self.kinds[0] + '_hier')}")
        first = next(((c, i) for c, i in self.entries()), None)
        if first is None:
            raise InputError(f"{self.root}: the split is empty, cannot guess the taxonomy; pass one")
        data = json.loads(self.path(*first).read_text())
        return guess_taxonomy(part_from_dict(data, keep_edges=False))

    def path(self, kind: str, id: str) -> Path:
        return self._folders[self._kind(kind)] / f"{id}.json"

    def leave_out_over_limit(self, kinds: Sequence[str] | None = None) -> list[str]:
        """Read every shape of the split (of ``kinds``, default all) and leave out those with a node of more than ``MAX_CHILDREN``
        children (``TooManyChildren``: readable, but no model can hold them; StructureNet's release
        lists the others as ``<split>_no_other_less_than_10_parts.txt``, read first when present)
        -> one note per category that lost shapes ("N of M ... left out, e.g. ID (reason)")."""
        from .partnet_io import CrowdedShapeFile
        from .shape import MAX_CHILDREN

        notes = []
        for kind in kinds or self.kinds:
            over = {}
            for shape_id in self._ids[kind]:
                try:
                    self.load(kind, shape_id)
                except CrowdedShapeFile as e:
                    over[shape_id] = e.node
            if over:
                self._ids[kind] = [i for i in self._ids[kind] if i not in over]
                first = next(iter(over))
                notes.append(f"{len(over)} of {len(over) + len(self._ids[kind])} {kind} shapes left out: a node "
                             f"with more than {MAX_CHILDREN} children, e.g. {first} ({over[first]})")
        return notes


def is_synth_folder(root: str | Path) -> bool:
    """Whether ``root`` was written by ``structedit synth`` (it holds index.json)."""
    return (Path(root) / "index.json").is_file()


def open_split(root: str | Path, split: str, kinds: Sequence[str] | None = None) -> "SynthDataset | StructureNetDataset":
    """A split of a ``structedit synth`` folder (only ``kinds``, default all) or, otherwise, of a
    StructureNet folder (``<cat>_hier/*.json`` with split lists)."""
    if is_synth_folder(root):
        return SynthDataset(root, split, kinds=kinds)
    return StructureNetDataset(root, split)


def structurenet_folders(root: str | Path) -> dict[str, Path]:
    """{``<cat>``: its ``<cat>_hier`` folder} of a StructureNet folder (``root`` holding ``<cat>_hier/``
    folders, or one itself)."""
    root = Path(root)
    if not root.is_dir():
        raise FileNotFoundError(f"{root}: no such folder")
    if root.name.endswith("_hier"):
        return {root.name[: -len("_hier")]: root}
    folders = {p.name[: -len("_hier")]: p for p in sorted(root.glob("*_hier")) if p.is_dir()}
    if not folders:
        raise InputError(f"{root}: no <category>_hier folder (StructureNet format)")
    return folders


def _named_taxonomy(folder: Path) -> str | None:
    """The taxonomy named by ``folder/taxonomy.txt``, if there is one."""
    path = folder / "taxonomy.txt"
    return path.read_text().strip() if path.is_file() else None


def _read_list(path: Path) -> list[str]:
    """Non-blank stripped lines of a list file."""
    try:
        text = path.read_text()
    except OSError as e:
        raise OSError(f"{path}: cannot read ({e.strerror})") from None
    except UnicodeDecodeError:
        raise InputError(f"{path}: not a text (UTF-8) list of shape ids") from None
    return [line.strip() for line in text.splitlines() if line.strip()]
