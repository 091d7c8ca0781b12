"""ShapeAssembly programs (Jones et al. 2020): parse, execute, label as PartNet shapes, import.

- ``program``: the text format -> ``Program`` (blocks of declarations and commands).
- ``executor``: ``Program`` -> ``ExecutedProgram`` (placed cuboids in the hierarchy of sub-programs).
"""
from .executor import ExecNode, ExecutedProgram, PlacedCuboid, execute_file, execute_program
from .program import Program, ProgramError, parse_program, read_program

__all__ = ["ExecNode", "ExecutedProgram", "PlacedCuboid", "Program", "ProgramError", "execute_file",
           "execute_program", "parse_program", "read_program"]
