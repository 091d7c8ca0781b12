"""The ``structedit`` command: a thin dispatcher to each subcommand's own module.

Subcommands served by other packages (``segment``, ``image2shape``) are imported by name only
when used, so the ``structedit`` library itself imports none of them.
"""
from __future__ import annotations

import importlib
import sys
from typing import Sequence

from .cli_util import run_cli, version

SUBCOMMANDS = {
    "synth": ("structedit.synthetic.cli", "write a synthetic dataset (synshapes: chairs/sofas/stools; furniture)"),
    "train": ("structedit.train", "train StructEdit or StructureNet"),
    "evaluate": ("structedit.evaluate", "evaluate a model (recon|generate|transfer|segment|image)"),
    "segment": ("segmentation.cli", "point cloud -> part hierarchy"),
    "image2shape": ("imaging.cli", "image -> part hierarchy"),
    "show": ("structedit.show", "draw a shape's boxes to a PNG"),
    "info": ("structedit.info", "a checkpoint's model, config and provenance"),
    "import-shapeassembly": ("structedit.shapeassembly.cli", "ShapeAssembly programs -> StructureNet folder"),
}


def usage() -> str:
    width = max(map(len, SUBCOMMANDS))
    rows = "\n".join(f"  {name:<{width}} {text}" for name, (_, text) in SUBCOMMANDS.items())
    return (f"usage: structedit [--version] <command> [options]\n\ncommands:\n{rows}\n\n"
            "'structedit <command> -h' for help; every command takes --debug (full tracebacks).")


def main(argv: Sequence[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    if not argv or argv[0] in ("-h", "--help"):
        print(usage())
        return 0 if argv else 2
    if argv[0] == "--version":
        print(f"structedit {version()}")
        return 0
    name, rest = argv[0], argv[1:]
    if name not in SUBCOMMANDS:
        print(f"structedit: error: unknown command {name!r}\n\n{usage()}", file=sys.stderr)
        return 2
    module = importlib.import_module(SUBCOMMANDS[name][0])
    return run_cli(f"structedit {name}", module.main, rest)


if __name__ == "__main__":
    sys.exit(main())
