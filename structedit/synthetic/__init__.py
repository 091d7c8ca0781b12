"""The procedural synthetic dataset of the StructEdit supplementary: chairs, sofas and stools.

Each source shape has 8 global parameters (``SourceParams``) and 96 structural variants
(``variants``); ``build_shape(kind, params, variant)`` makes one normalised ``Shape``, and
``structedit synth`` (``cli``, ``writer``) writes a whole dataset with its index, splits and
edit-transfer tuples (``transfer``).
"""
from .grammar import build_shape
from .params import SourceParams, sample_params, source_params
from .variants import KINDS, NUM_VARIANTS, decode_variant, encode_variant, first_identical_variant

__all__ = ["SourceParams", "sample_params", "source_params", "build_shape", "KINDS", "NUM_VARIANTS",
           "decode_variant", "encode_variant", "first_identical_variant"]
