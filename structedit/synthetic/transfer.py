"""Edit-transfer ground truth: tuples (A, B, C, D) where the edit A -> B applied to C gives D.

Columns: "chair", "sofa", "stool" (within a kind) and "chair->sofa", "chair->stool" (A, B chairs;
C, D of the target kind). Every tuple comes from the test sources: A and B share a source, C and D
share another one (A's source != C's source), C has A's variant (``A % 96 == C % 96``), and D's
variant is derived per component (back, leg, stretcher, arm):

    D's sub-index = B's  if the component carries over to the target kind and B changed it from A,
                    C's  otherwise (that part of the edit maps to the identity, as the paper does).

A component carries over when its sub-index changes the geometry of both kinds
(``GEOMETRY_COMPONENTS``). Within a kind that is every component, so ``D % 96 == B % 96`` (the
original's eval list). From chairs to sofas the back, leg and arm indices carry over and the
stretcher index maps to the identity: a sofa has no legs, but the leg index also makes the seat
thicker and the back and arms larger (``layout.py``), and those parts a sofa has, so that part of a
leg edit does have a counterpart. From chairs to stools the leg and stretcher indices carry over and
back and arm edits map to the identity. Either way D is the same variant switch as in the
original's eval list, up to sub-indices that change nothing on the target kind. A within-kind tuple
never has A and B identical shapes (for sofas and stools many variants coincide); a cross-kind tuple
has A != B but may have D == C: an edit with no counterpart in the target kind.

Sampling (``sample_tuples``): a stream seeded by (seed, column); each draw picks two different test
sources uniformly, then A's and B's variants uniformly (rejected if the edit is empty as above);
duplicates are dropped; up to ``n`` tuples (default 2000) per column, in draw order.
"""
from __future__ import annotations

from typing import Sequence

import numpy as np

from ..errors import InputError
from .variants import COMPONENTS, GEOMETRY_COMPONENTS, NUM_VARIANTS, decode_variant, encode_variant, \
    first_identical_variant

COLUMNS = ("chair", "sofa", "stool", "chair->sofa", "chair->stool")
TUPLES_PER_COLUMN = 2000
TRANSFER_STREAM = 7  # keeps the tuple streams apart from the parameter streams
MAX_DRAWS_PER_TUPLE = 20


def column_kinds(column: str) -> tuple[str, str]:
    """'chair->sofa' -> ('chair', 'sofa'); 'sofa' -> ('sofa', 'sofa')."""
    if column not in COLUMNS:
        raise InputError(f"unknown transfer column {column!r}: use one of {', '.join(COLUMNS)}")
    source, _, target = column.partition("->")
    return source, target or source


def column_filename(column: str) -> str:
    """The file of a column inside DIR/transfer/ ('chair->sofa' -> 'chair_to_sofa.txt')."""
    column_kinds(column)
    return column.replace("->", "_to_") + ".txt"


def transferable_components(source_kind: str, target_kind: str) -> tuple[str, ...]:
    """Components whose change carries over from a ``source_kind`` edit to a ``target_kind`` shape:
    every component within a kind, else those that change the geometry of both kinds."""
    if source_kind == target_kind:
        return COMPONENTS
    return tuple(c for c in GEOMETRY_COMPONENTS[source_kind] if c in GEOMETRY_COMPONENTS[target_kind])


def transfer_variant(source_kind: str, target_kind: str, a: int, b: int, c: int) -> int:
    """D's variant for the edit of variant ``a`` -> ``b`` applied to variant ``c`` (rule above)."""
    carried = transferable_components(source_kind, target_kind)
    sa, sb, sc = decode_variant(a), decode_variant(b), decode_variant(c)
    return encode_variant({k: sb[k] if k in carried and sb[k] != sa[k] else sc[k] for k in COMPONENTS})


def sample_tuples(column: str, test_sources: Sequence[int], seed: int,
                  n: int = TUPLES_PER_COLUMN) -> list[tuple[int, int, int, int]]:
    """Up to ``n`` distinct (A, B, C, D) id tuples of a column; empty if under 2 test sources."""
    source_kind, target_kind = column_kinds(column)
    sources = np.asarray(sorted(test_sources), dtype=np.int64)
    if len(sources) < 2 or n <= 0:
        return []
    rng = np.random.default_rng([seed, TRANSFER_STREAM, COLUMNS.index(column)])
    tuples: list[tuple[int, int, int, int]] = []
    seen: set[tuple[int, int, int, int]] = set()
    for _ in range(MAX_DRAWS_PER_TUPLE * n):
        if len(tuples) == n:
            break
        s_ab, s_cd = (int(s) for s in rng.choice(sources, size=2, replace=False))
        a, b = (int(v) for v in rng.integers(NUM_VARIANTS, size=2))
        if source_kind == target_kind:
            if first_identical_variant(source_kind, a) == first_identical_variant(source_kind, b):
                continue
        elif a == b:
            continue
        c = a
        d = transfer_variant(source_kind, target_kind, a, b, c)
        t = (s_ab * NUM_VARIANTS + a, s_ab * NUM_VARIANTS + b, s_cd * NUM_VARIANTS + c, s_cd * NUM_VARIANTS + d)
        if t not in seen:
            seen.add(t)
            tuples.append(t)
    return tuples
