"""Semantic hierarchies of part labels (which labels exist, which children each may have)."""
from __future__ import annotations

from dataclasses import dataclass, field
from functools import lru_cache
from importlib import resources
from pathlib import Path

from .errors import InputError

KINDS = ("subcomponents", "subtypes", "leaf")
BUILTIN = ("synthetic", "partnet_chair", "partnet_table", "partnet_storage")


@dataclass(frozen=True)
class Taxonomy:
    """A tree of semantic labels given by their full paths (``chair/chair_base/leg``).

    Semantic ids are positions in ``paths`` (0-based), so ``num_sem == len(paths)``.
    ``kinds[i]`` is ``subcomponents`` (AND node), ``subtypes`` (OR node) or ``leaf``.
    """

    name: str
    paths: tuple[str, ...]
    kinds: tuple[str, ...]
    _index: dict = field(init=False, repr=False, compare=False)
    _children: dict = field(init=False, repr=False, compare=False)

    def __post_init__(self):
        if len(self.paths) != len(self.kinds):
            raise ValueError("taxonomy: paths and kinds differ in length")
        index = {p: i for i, p in enumerate(self.paths)}
        if len(index) != len(self.paths):
            raise ValueError(f"taxonomy {self.name}: duplicate label paths")
        children: dict[str, list[int]] = {p: [] for p in self.paths}
        roots = []
        for i, p in enumerate(self.paths):
            if self.kinds[i] not in KINDS:
                raise ValueError(f"taxonomy {self.name}: unknown kind {self.kinds[i]!r} of {p}")
            parent = p.rpartition("/")[0]
            if not parent:
                roots.append(p)
            elif parent not in index:
                raise ValueError(f"taxonomy {self.name}: {p} has no parent {parent}")
            else:
                children[parent].append(i)
        if len(roots) != 1:
            raise ValueError(f"taxonomy {self.name}: expected one root label, found {roots}")
        object.__setattr__(self, "_index", index)
        object.__setattr__(self, "_children", {p: tuple(c) for p, c in children.items()})

    @property
    def root(self) -> str:
        return self.paths[0].split("/")[0]

    @property
    def num_sem(self) -> int:
        return len(self.paths)

    def __contains__(self, path: str) -> bool:
        return path in self._index

    def id(self, path: str) -> int:
        """Semantic id of a full label path; KeyError names the path."""
        try:
            return self._index[path]
        except KeyError:
            raise KeyError(f"label {path!r} is not in taxonomy {self.name}") from None

    def child_ids(self, path: str) -> tuple[int, ...]:
        """Semantic ids of the labels allowed as children of ``path``."""
        return self._children[path]

    def is_leaf(self, path: str) -> bool:
        return self.kinds[self.id(path)] == "leaf"

    def is_or_node(self, path: str) -> bool:
        """A ``subtypes`` node: one of its child labels at most in a shape (a table base is a leg base or a pedestal)."""
        return self.kinds[self.id(path)] == "subtypes"

    @classmethod
    def from_file(cls, path: str | Path, name: str | None = None) -> "Taxonomy":
        """Read ``<path> <kind>`` lines (ours) or PartNet's ``<id> <path> <kind>`` lines."""
        path = Path(path)
        paths, kinds = [], []
        for n, line in enumerate(path.read_text().splitlines(), 1):
            tokens = line.split()
            if not tokens or tokens[0].startswith("#"):
                continue
            if tokens[0].isdigit():
                tokens = tokens[1:]
            if len(tokens) != 2:
                raise InputError(f"{path}:{n}: expected '<label/path> <kind>'")
            paths.append(tokens[0])
            kinds.append(tokens[1])
        return cls(name or path.stem, tuple(paths), tuple(kinds))

    def save(self, path: str | Path) -> None:
        """Write the taxonomy file (``from_file`` reads it back), atomically."""
        from .atomic import atomic_write_text

        atomic_write_text(path, "".join(f"{p} {k}\n" for p, k in zip(self.paths, self.kinds)))


@lru_cache(maxsize=None)
def load_taxonomy(name: str = "synthetic") -> Taxonomy:
    """A bundled taxonomy by name (see ``BUILTIN``) or a taxonomy file by path."""
    if name in BUILTIN:
        with resources.as_file(resources.files("structedit") / "taxonomies" / f"{name}.txt") as f:
            return Taxonomy.from_file(f, name)
    if Path(name).is_file():
        return Taxonomy.from_file(name)
    raise InputError(f"unknown taxonomy {name!r}: use one of {', '.join(BUILTIN)} or a file path")


def check_vocabulary(shapes, taxonomy: Taxonomy) -> None:
    """InputError when a shape's labels belong to another taxonomy than ``taxonomy`` (a model's): its
    label ids would name other parts, and the model's output would be nonsense."""
    for shape in shapes:
        if shape.taxonomy is not taxonomy and shape.taxonomy.paths != taxonomy.paths:
            hint = (" or coarsen the chair first (structedit.vocabulary.coarsen_chair)"
                    if (shape.taxonomy.name, taxonomy.name) == ("partnet_chair", "synthetic") else "")
            raise InputError(f"shape {shape.name!r} is in the {shape.taxonomy.name} vocabulary and the model in "
                             f"{taxonomy.name}: use a model of the shape's vocabulary{hint}")
