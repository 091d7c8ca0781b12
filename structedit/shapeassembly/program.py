"""ShapeAssembly program files: the text format parsed into blocks of statements.

A file is a list of blocks, the first one the root::

    Assembly Program_0 {
        bbox = Cuboid(L, H, W, True)
        leg = Cuboid(l, h, w, aligned)          # a declaration; Program_<k> = ... expands to block Program_<k>
        attach(A, B, x1, y1, z1, x2, y2, z2)
        squeeze(A, B, C, face, u, v)            # face: right | left | top | bot | front | back
        reflect(A, axis)                        # axis: X | Y | Z
        translate(A, axis, n, frac)
    }

The parser is stricter than the original (which drops the first and last character of every line,
crashes on blank lines and ignores unknown ones): lines are stripped, blank lines and ``#`` comments
are skipped, and anything else that is not one of the forms above is an error. Every error is a
``ProgramError`` whose one-line message names the file and the line.
"""
from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from pathlib import Path

from ..errors import InputError

FACES = ("right", "left", "top", "bot", "front", "back")
AXES = ("X", "Y", "Z")
BBOX = "bbox"

_HEADER = re.compile(r"Assembly\s+(\w+)\s*\{")
_DECLARATION = re.compile(r"(\w+)\s*=\s*Cuboid\s*\((.*)\)")
_COMMAND = re.compile(r"(attach|squeeze|reflect|translate)\s*\((.*)\)")


class ProgramError(InputError):
    """A program that cannot be parsed or executed; the message is ``<file>:<line>: <reason>``."""


@dataclass(frozen=True)
class Declaration:
    """``name = Cuboid(l, h, w, aligned)``: dims along local x, y, z."""

    name: str
    dims: tuple[float, float, float]
    aligned: bool
    line: int


@dataclass(frozen=True)
class Attach:
    """Move ``mover`` so its local point ``a`` meets the local point ``b`` of ``target``."""

    mover: str
    target: str
    a: tuple[float, float, float]
    b: tuple[float, float, float]
    line: int


@dataclass(frozen=True)
class Squeeze:
    """Put ``mover``'s ``face`` against ``first`` and its opposite face against ``second`` at (u, v)."""

    mover: str
    first: str
    second: str
    face: str
    uv: tuple[float, float]
    line: int


@dataclass(frozen=True)
class Reflect:
    """A mirrored copy of ``source`` about the block's plane normal to ``axis``."""

    source: str
    axis: str
    line: int


@dataclass(frozen=True)
class Translate:
    """``count`` copies of ``source`` spaced evenly along ``axis`` up to ``fraction`` of the block."""

    source: str
    axis: str
    count: int
    fraction: float
    line: int


Command = Attach | Squeeze | Reflect | Translate
Statement = Declaration | Command


@dataclass
class Block:
    """One ``Assembly <name> { ... }`` block; ``bbox`` is the first declaration."""

    name: str
    bbox: Declaration
    statements: list[Statement] = field(default_factory=list)
    line: int = 0

    @property
    def declarations(self) -> list[Declaration]:
        return [s for s in self.statements if isinstance(s, Declaration)]


@dataclass
class Program:
    """The blocks of a file by name, in file order; the first is the root."""

    blocks: dict[str, Block]
    source: str = "<program>"

    @property
    def root(self) -> Block:
        return next(iter(self.blocks.values()))

    def fail(self, line: int, reason: str) -> ProgramError:
        """The error to raise for ``line`` of this program."""
        return ProgramError(f"{self.source}:{line}: {reason}")


def parse_program(text: str, source: str = "<program>") -> Program:
    """Parse program text; ``source`` names it in errors. Raises ``ProgramError``."""
    blocks: dict[str, Block] = {}
    block: Block | None = None
    header_line = 0
    for n, raw in enumerate(text.splitlines(), 1):
        line = raw.strip()
        if not line or line.startswith("#"):
            continue
        where = f"{source}:{n}"
        if block is None and header_line == 0:
            match = _HEADER.fullmatch(line)
            if not match:
                raise ProgramError(f"{where}: expected 'Assembly <name> {{', got {_short(line)}")
            name = match.group(1)
            if name in blocks:
                raise ProgramError(f"{where}: block {name} is defined twice")
            header_line, block_name = n, name
            continue
        if line == "}":
            if block is None:
                raise ProgramError(f"{where}: block {block_name} is empty (its first line must be "
                                   f"'bbox = Cuboid(L, H, W, True)')")
            blocks[block.name] = block
            block, header_line = None, 0
            continue
        statement = _parse_statement(line, n, where)
        if block is None:
            if not (isinstance(statement, Declaration) and statement.name == BBOX):
                raise ProgramError(f"{where}: the first line of block {block_name} must be "
                                   f"'bbox = Cuboid(L, H, W, True)'")
            block = Block(block_name, statement, [], header_line)
            continue
        if isinstance(statement, Declaration) and statement.name == BBOX:
            raise ProgramError(f"{where}: bbox is declared twice in block {block.name}")
        block.statements.append(statement)
    if header_line:
        raise ProgramError(f"{source}:{header_line}: block {block_name} has no closing '}}'")
    if not blocks:
        raise ProgramError(f"{source}:1: no 'Assembly <name> {{' block")
    program = Program(blocks, source)
    _check_names(program)
    return program


def read_program(path: str | Path) -> Program:
    """Parse a program file; errors name the file. Raises ``ProgramError`` (also for I/O)."""
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as e:
        raise ProgramError(f"{path}:0: cannot read ({e.strerror})") from None
    except UnicodeDecodeError:
        raise ProgramError(f"{path}:0: not a text file") from None
    return parse_program(text, str(path))


def _parse_statement(line: str, n: int, where: str) -> Statement:
    match = _DECLARATION.fullmatch(line)
    if match:
        name, args = match.group(1), _split(match.group(2))
        if len(args) not in (3, 4):
            raise ProgramError(f"{where}: Cuboid takes (l, h, w[, aligned]), got {len(args)} arguments")
        dims = tuple(_number(a, where) for a in args[:3])
        if min(dims) <= 0:
            raise ProgramError(f"{where}: cuboid {name} has a dim {min(dims):g} <= 0")
        aligned = _flag(args[3], where) if len(args) == 4 else False
        return Declaration(name, dims, aligned, n)
    match = _COMMAND.fullmatch(line)
    if not match:
        raise ProgramError(f"{where}: not a declaration or a command: {_short(line)}")
    op, args = match.group(1), _split(match.group(2))
    arity = {"attach": 8, "squeeze": 6, "reflect": 2, "translate": 4}[op]
    if len(args) != arity:
        raise ProgramError(f"{where}: {op} takes {arity} arguments, got {len(args)}")
    for name in args[:{"attach": 2, "squeeze": 3}.get(op, 1)]:
        if not re.fullmatch(r"\w+", name):
            raise ProgramError(f"{where}: {op}: {_short(name)} is not a cuboid name")
    if op == "attach":
        values = [_number(a, where) for a in args[2:]]
        return Attach(args[0], args[1], tuple(values[:3]), tuple(values[3:]), n)
    if op == "squeeze":
        if args[3] not in FACES:
            raise ProgramError(f"{where}: squeeze face must be one of {', '.join(FACES)}, got {_short(args[3])}")
        return Squeeze(args[0], args[1], args[2], args[3], (_number(args[4], where), _number(args[5], where)), n)
    if args[1] not in AXES:
        raise ProgramError(f"{where}: {op} axis must be X, Y or Z, got {_short(args[1])}")
    if op == "reflect":
        return Reflect(args[0], args[1], n)
    try:
        count = int(args[2])
    except ValueError:
        raise ProgramError(f"{where}: translate count must be an integer, got {_short(args[2])}") from None
    if count < 1:
        raise ProgramError(f"{where}: translate count must be at least 1, got {count}")
    return Translate(args[0], args[1], count, _number(args[3], where), n)


def _check_names(program: Program) -> None:
    """Each ``Program_<k>`` cuboid names an existing block, used once, without cycles."""
    used: dict[str, int] = {}
    for block in program.blocks.values():
        for d in block.declarations:
            if not d.name.startswith("Program_"):
                continue
            if d.name not in program.blocks:
                raise program.fail(d.line, f"cuboid {d.name} has no block {d.name}")
            if d.name in used or d.name == program.root.name:
                raise program.fail(d.line, f"block {d.name} is expanded twice (or is the root)")
            used[d.name] = d.line
    for name, line in used.items():  # a cycle would reach the block again from below it
        seen, stack = set(), [name]
        while stack:
            child = stack.pop()
            for d in program.blocks[child].declarations:
                if d.name == name:
                    raise program.fail(line, f"block {name} contains itself")
                if d.name in program.blocks and d.name not in seen:
                    seen.add(d.name)
                    stack.append(d.name)


def _split(args: str) -> list[str]:
    return [a.strip() for a in args.split(",")] if args.strip() else []


def _number(text: str, where: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise ProgramError(f"{where}: {_short(text)} is not a number") from None
    if not math.isfinite(value):
        raise ProgramError(f"{where}: {_short(text)} is not a finite number")
    return value


def _flag(text: str, where: str) -> bool:
    if text not in ("True", "False"):
        raise ProgramError(f"{where}: aligned must be True or False, got {_short(text)}")
    return text == "True"


def _short(text: str, limit: int = 60) -> str:
    return repr(text if len(text) <= limit else text[:limit] + "...")
