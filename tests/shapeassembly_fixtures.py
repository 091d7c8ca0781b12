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
