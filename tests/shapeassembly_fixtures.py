"""Small ShapeAssembly programs written by the tests (the corpus is never copied into the repository)."""
from __future__ import annotations

from pathlib import Path

CHAIR = """Assembly Program_0 {
\tbbox = Cuboid(1.0, 2.0, 1.0, True)
\tProgram_1 = Cuboid(1.0, 0.9, 1.0, True)
\tseat = Cuboid(1.0, 0.1, 1.0, True)
\tback = Cuboid(1.0, 1.0, 0.1, True)
\tarm = Cuboid(0.08, 0.3, 0.8, True)
\tattach(Program_1, bbox, 0.5, 0.0, 0.5, 0.5, 0.0, 0.5)
\tattach(seat, Program_1, 0.5, 0.0, 0.5, 0.5, 1.0, 0.5)
\tattach(back, seat, 0.5, 0.0, 0.5, 0.5, 1.0, 0.05)
\tattach(arm, seat, 0.5, 0.0, 0.5, 0.04, 1.0, 0.55)
\treflect(arm, X)
}
Assembly Program_1 {
\tbbox = Cuboid(1.0, 0.9, 1.0, True)
\tleg0 = Cuboid(0.1, 0.9, 0.1, True)
\tleg1 = Cuboid(0.1, 0.9, 0.1, True)
\tattach(leg0, bbox, 0.5, 0.0, 0.5, 0.05, 0.0, 0.05)
\tattach(leg1, bbox, 0.5, 0.0, 0.5, 0.05, 0.0, 0.95)
\treflect(leg0, X)
\treflect(leg1, X)
}
"""

TABLE = """Assembly Program_0 {
\tbbox = Cuboid(1.6, 0.8, 1.0, True)
\ttop = Cuboid(1.6, 0.05, 1.0, True)
\tleg = Cuboid(0.06, 0.75, 0.06, True)
\tattach(top, bbox, 0.5, 1.0, 0.5, 0.5, 1.0, 0.5)
\tsqueeze(leg, bbox, top, bot, 0.05, 0.05)
\treflect(leg, X)
\treflect(leg, Z)
\treflect(cube2, Z)
}
"""

STORAGE = """Assembly Program_0 {
\tbbox = Cuboid(1.0, 1.5, 0.5, True)
\tside = Cuboid(0.03, 1.5, 0.5, True)
\ttop = Cuboid(0.94, 0.03, 0.5, True)
\tbottom = Cuboid(0.94, 0.03, 0.5, True)
\tback = Cuboid(0.94, 1.44, 0.02, True)
\tshelf = Cuboid(0.94, 0.03, 0.45, True)
\tdoor = Cuboid(0.47, 1.44, 0.02, True)
\tattach(side, bbox, 0.0, 0.5, 0.5, 0.0, 0.5, 0.5)
\treflect(side, X)
\tattach(top, bbox, 0.5, 1.0, 0.5, 0.5, 1.0, 0.5)
\tattach(bottom, bbox, 0.5, 0.0, 0.5, 0.5, 0.0, 0.5)
\tattach(back, bbox, 0.5, 0.5, 0.0, 0.5, 0.5, 0.0)
\tattach(shelf, bbox, 0.5, 0.5, 0.5, 0.5, 0.5, 0.45)
\tattach(door, bbox, 0.0, 0.5, 1.0, 0.03, 0.5, 1.0)
\treflect(door, X)
}
"""


def write_program(folder: Path, name: str, text: str) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / f"{name}.txt"
    path.write_text(text)
    return path


def table_text(width: float = 1.6, height: float = 0.8, depth: float = 1.0, leg: float = 0.06,
               top: float = 0.05, stretchers: bool = False) -> str:
    """A four-legged table (legs squeezed between the floor and the top; optional side stretchers)."""
    lines = [f"bbox = Cuboid({width:.3f}, {height:.3f}, {depth:.3f}, True)",
             f"top = Cuboid({width:.3f}, {top:.3f}, {depth:.3f}, True)",
             f"leg = Cuboid({leg:.3f}, {height - top:.3f}, {leg:.3f}, True)",
             "attach(top, bbox, 0.5, 1.0, 0.5, 0.5, 1.0, 0.5)",
             "squeeze(leg, bbox, top, bot, 0.05, 0.05)",
             "reflect(leg, X)", "reflect(leg, Z)", "reflect(cube2, Z)"]
    if stretchers:  # declared after the legs, so that the reflected legs are cube2..cube4
        lines += [f"bar = Cuboid({leg * 0.6:.3f}, {leg * 0.6:.3f}, {depth * 0.85:.3f}, True)",
                  "attach(bar, bbox, 0.5, 0.5, 0.5, 0.05, 0.25, 0.5)", "reflect(bar, X)"]
    return "Assembly Program_0 {\n" + "".join(f"\t{line}\n" for line in lines) + "}\n"


def cabinet_text(width: float = 1.0, height: float = 1.5, depth: float = 0.5, shelves: int = 1,
                 doors: bool = True, drawers: int = 0) -> str:
    """A cabinet frame (sides, top, bottom, back) with shelves, and two doors or a column of drawers."""
    inner, panel = width - 0.06, height - 0.06
    lines = [f"bbox = Cuboid({width:.3f}, {height:.3f}, {depth:.3f}, True)",
             f"side = Cuboid(0.03, {height:.3f}, {depth:.3f}, True)",
             f"top = Cuboid({inner:.3f}, 0.03, {depth:.3f}, True)",
             f"bottom = Cuboid({inner:.3f}, 0.03, {depth:.3f}, True)",
             f"back = Cuboid({inner:.3f}, {panel:.3f}, 0.02, True)"]
    lines += [f"shelf{i} = Cuboid({inner:.3f}, 0.03, {depth - 0.05:.3f}, True)" for i in range(shelves)]
    if doors:
        lines.append(f"door = Cuboid({inner / 2:.3f}, {panel:.3f}, 0.02, True)")
    lines += [f"drawer{i} = Cuboid({inner:.3f}, {panel / max(drawers, 1) - 0.01:.3f}, 0.02, True)" for i in range(drawers)]
    lines += ["attach(side, bbox, 0.0, 0.5, 0.5, 0.0, 0.5, 0.5)", "reflect(side, X)",
              "attach(top, bbox, 0.5, 1.0, 0.5, 0.5, 1.0, 0.5)",
              "attach(bottom, bbox, 0.5, 0.0, 0.5, 0.5, 0.0, 0.5)",
              "attach(back, bbox, 0.5, 0.5, 0.0, 0.5, 0.5, 0.0)"]
    lines += [f"attach(shelf{i}, bbox, 0.5, 0.5, 0.5, 0.5, {(i + 1) / (shelves + 1):.3f}, 0.45)" for i in range(shelves)]
    if doors:
        lines += ["attach(door, bbox, 0.0, 0.5, 1.0, 0.03, 0.5, 1.0)", "reflect(door, X)"]
    lines += [f"attach(drawer{i}, bbox, 0.5, 0.5, 1.0, 0.5, {(i + 0.5) / drawers:.3f}, 1.0)" for i in range(drawers)]
    return "Assembly Program_0 {\n" + "".join(f"\t{line}\n" for line in lines) + "}\n"
