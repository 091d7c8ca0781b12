"""The furniture world: chairs, tables and storage furniture in PartNet's vocabulary, with meshes.

Each category's builder (``chair``, ``table``, ``storage``) draws one piece from a random stream as
a tree of labelled part solids (``assembly.Node``; geometry in ``meshes`` and ``parts``);
``assembly`` normalises it into a ``Shape`` whose leaf boxes are fitted to the meshes, and samples
points on every node's surface; ``writer`` writes a StructureNet folder (``structedit synth
--family furniture``). ``build_furniture(category, seed, index)`` gives one shape and its points.
"""
from .writer import CATEGORIES, build_furniture, write_furniture

__all__ = ["CATEGORIES", "build_furniture", "write_furniture"]
