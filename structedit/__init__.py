"""StructEdit: part-box shapes, shape deltas and the models that learn them."""
from .delta import ShapeDelta, apply_delta, compute_delta
from .distances import geo_distance, struct_distance
from .model_structedit import StructEdit, StructEditConfig
from .model_structurenet import StructureNet, StructureNetConfig
from .partnet_io import ShapeFileError, load_shape, save_shape
from .shape import Part, Shape, ShapeError
from .taxonomy import Taxonomy, load_taxonomy

__all__ = [
    "Part", "Shape", "ShapeError", "ShapeFileError", "ShapeDelta", "Taxonomy", "load_taxonomy",
    "load_shape", "save_shape", "compute_delta", "apply_delta", "geo_distance", "struct_distance",
    "StructEdit", "StructEditConfig", "StructureNet", "StructureNetConfig",
]
