"""The 96 structural variants of a source and what each kind makes of them.

A variant index is ``j = back*24 + leg*12 + stretcher*3 + arm`` with back in 0..3 (slab, H with top
and side bars, H with side bars only, T), leg in 0..1 (short, long), stretcher in 0..3 (none, O, H,
X) and arm in 0..2 (none, T, 7); a file id is ``source*96 + j``.

A kind builds only some components, so some variants are identical: a sofa has no base, so its
stretcher index changes nothing (its leg index still changes the seat thickness and the arm size,
24 distinct sofas); a stool has no back and no arms (8 distinct stools). The first identical
variant is the one with the unused sub-indices set to 0.
"""
from __future__ import annotations

from ..errors import InputError

COMPONENTS = ("back", "leg", "stretcher", "arm")
COUNTS = (4, 2, 4, 3)
STRIDES = (24, 12, 3, 1)
NUM_VARIANTS = 96
KINDS = ("chair", "sofa", "stool")

# Sub-indices that change a kind's geometry (an edit of one kind carries over to another kind
# through the sub-indices both use).
GEOMETRY_COMPONENTS = {
    "chair": COMPONENTS,
    "sofa": ("back", "leg", "arm"),
    "stool": ("leg", "stretcher"),
}


def check_kind(kind: str) -> str:
    if kind not in KINDS:
        raise InputError(f"unknown kind {kind!r}: use one of {', '.join(KINDS)}")
    return kind


def decode_variant(variant: int) -> dict[str, int]:
    """Variant index 0..95 -> {"back", "leg", "stretcher", "arm"} sub-indices."""
    if not 0 <= int(variant) < NUM_VARIANTS:
        raise ValueError(f"variant must be in 0..{NUM_VARIANTS - 1}, got {variant}")
    v = int(variant)
    return {c: (v // s) % n for c, s, n in zip(COMPONENTS, STRIDES, COUNTS)}


def encode_variant(sub: dict[str, int]) -> int:
    """{"back", "leg", "stretcher", "arm"} sub-indices -> variant index."""
    for c, n in zip(COMPONENTS, COUNTS):
        if not 0 <= sub[c] < n:
            raise ValueError(f"{c} index must be in 0..{n - 1}, got {sub[c]}")
    return sum(sub[c] * s for c, s in zip(COMPONENTS, STRIDES))


def first_identical_variant(kind: str, variant: int) -> int:
    """The smallest variant index whose ``kind`` shape equals this variant's."""
    used = GEOMETRY_COMPONENTS[check_kind(kind)]
    sub = decode_variant(variant)
    return encode_variant({c: sub[c] if c in used else 0 for c in COMPONENTS})


def num_distinct_variants(kind: str) -> int:
    return len({first_identical_variant(kind, v) for v in range(NUM_VARIANTS)})
