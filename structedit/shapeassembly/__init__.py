"""ShapeAssembly programs (Jones et al. 2020): parse, execute, label as PartNet shapes, import.

- ``program``: the text format -> ``Program`` (blocks of declarations and commands), strict errors.
- ``executor``: ``Program`` -> ``ExecutedProgram`` (placed cuboids in the hierarchy of sub-programs),
  matching the original executor.
- ``labels``: ``ExecutedProgram`` -> PartNet-format ``Shape`` of the category's PartNet taxonomy.
- ``importer`` / ``cli``: ``structedit import-shapeassembly``, programs -> a StructureNet folder.
"""
from .executor import ExecNode, ExecutedProgram, PlacedCuboid, execute_file, execute_program
from .importer import import_programs
from .labels import label_program, leaf_labels
from .program import Program, ProgramError, parse_program, read_program

__all__ = ["ExecNode", "ExecutedProgram", "PlacedCuboid", "Program", "ProgramError", "execute_file",
           "execute_program", "import_programs", "label_program", "leaf_labels", "parse_program", "read_program"]
