"""Shared behaviour of the console scripts: one-line errors and a non-zero exit for bad input."""
from __future__ import annotations

import sys
from typing import Callable, Sequence


def run_cli(prog: str, main: Callable[[Sequence[str]], int | None], argv: Sequence[str] | None = None) -> int:
    """Run ``main(argv)``; input errors (ValueError, OSError) print ``prog: error: ...`` and give 2."""
    argv = sys.argv[1:] if argv is None else list(argv)
    try:
        return int(main(argv) or 0)
    except KeyboardInterrupt:
        print(f"{prog}: interrupted", file=sys.stderr)
        return 130
    except (ValueError, OSError, KeyError) as e:
        message = str(e).strip().splitlines()[0] if str(e).strip() else type(e).__name__
        print(f"{prog}: error: {message}", file=sys.stderr)
        return 2
