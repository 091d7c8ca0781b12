"""Shared behaviour of the console scripts: one-line errors for bad input, tracebacks for bugs,
``--version``, ``--debug``, ``--device`` and help that shows every default.

``run_cli`` prints the project's own input errors (``structedit.errors.InputError``) and OS errors
(a missing or unreadable file, a full disk) as ``prog: error: <first line>`` and returns 2; any
other exception is a bug: its traceback is printed and 1 returned. ``--debug`` anywhere on the
command line shows the traceback of input errors too.
"""
from __future__ import annotations

import argparse
import sys
import traceback
from typing import Callable, Sequence

from .errors import InputError

EXIT_INPUT_ERROR = 2
EXIT_BUG = 1


def run_cli(prog: str, main: Callable[[Sequence[str]], int | None], argv: Sequence[str] | None = None) -> int:
    """Run ``main(argv)`` and turn its exceptions into exit codes (see the module docstring)."""
    argv = sys.argv[1:] if argv is None else list(argv)
    debug = "--debug" in argv
    try:
        return int(main(argv) or 0)
    except KeyboardInterrupt:
        print(f"{prog}: interrupted", file=sys.stderr)
        return 130
    except (InputError, OSError) as e:
        if debug:
            traceback.print_exc()
        message = str(e).strip().splitlines()[0] if str(e).strip() else type(e).__name__
        print(f"{prog}: error: {message}", file=sys.stderr)
        return EXIT_INPUT_ERROR
    except Exception:  # a bug: never a quiet one-line exit
        traceback.print_exc()
        print(f"{prog}: internal error (a bug, not a problem with the input); the traceback is above",
              file=sys.stderr)
        return EXIT_BUG


def version() -> str:
    """The installed distribution's version ("unknown" when run from a source tree not installed)."""
    from importlib.metadata import PackageNotFoundError, version as dist_version

    try:
        return dist_version("structedit-toolkit")
    except PackageNotFoundError:
        return "unknown"


class HelpFormatter(argparse.ArgumentDefaultsHelpFormatter):
    """Appends ``(default: X)`` to every option whose help does not already state its default."""

    def _get_help_string(self, action: argparse.Action) -> str:
        text = action.help or ""
        if (not action.option_strings or action.default is argparse.SUPPRESS or action.required
                or action.nargs == 0 or "default" in text.lower()):
            return text
        return f"{text} (default: %(default)s)".strip()

    def _format_action(self, action: argparse.Action) -> str:
        if action.help is None and action.option_strings and action.nargs != 0 and not action.required:
            action.help = ""
            action.help = self._get_help_string(action)  # so that an option without help still shows its default
        return super()._format_action(action)


def make_parser(prog: str, description: str | None = None, **kwargs) -> argparse.ArgumentParser:
    """An ``ArgumentParser`` with the project's help formatter, ``--version`` and ``--debug``."""
    parser = argparse.ArgumentParser(prog=prog, description=description, formatter_class=HelpFormatter, **kwargs)
    add_standard_options(parser)
    return parser


def add_standard_options(parser: argparse.ArgumentParser) -> None:
    """``--version`` and ``--debug`` (read by ``run_cli`` from the raw arguments)."""
    parser.add_argument("--version", action="version", version=f"%(prog)s {version()}")
    parser.add_argument("--debug", action="store_true", help="show the full traceback of an error")


def add_device_option(parser: argparse.ArgumentParser) -> None:
    """``--device`` (default cpu), checked by ``resolve_device``."""
    parser.add_argument("--device", default="cpu", help="torch device to run the models on: cpu, cuda, cuda:1, mps")


def resolve_device(name: str):
    """A ``torch.device`` for ``name``; ``InputError`` if torch does not know it or it is not available here."""
    import torch

    try:
        device = torch.device(name)
    except (RuntimeError, ValueError):
        raise InputError(f"--device {name!r} is not a torch device (use cpu, cuda, cuda:N or mps)") from None
    available = {"cpu": lambda: True, "cuda": torch.cuda.is_available,
                 "mps": lambda: getattr(torch.backends, "mps", None) is not None and torch.backends.mps.is_available()}
    if not available.get(device.type, lambda: False)():
        raise InputError(f"--device {name!r}: no {device.type} device is available on this machine")
    if device.type == "cuda" and device.index is not None and device.index >= torch.cuda.device_count():
        raise InputError(f"--device {name!r}: this machine has {torch.cuda.device_count()} CUDA device(s)")
    return device


def set_cpu_threads(count: int) -> None:
    """Use ``count`` CPU threads in torch and in numpy's BLAS (OpenBLAS / MKL, through threadpoolctl).

    The contact step's small least-squares solves run several times slower with a multi-threaded
    BLAS on a busy machine, so the commands limit it with torch's ``--threads``."""
    import torch
    from threadpoolctl import threadpool_limits

    torch.set_num_threads(count)
    threadpool_limits(limits=count, user_api="blas")


def add_alias(parser: argparse.ArgumentParser, old: str, new: str) -> None:
    """Accept the old spelling ``old`` of the option ``new`` too, hidden from the help."""
    action = next(a for a in parser._actions if new in a.option_strings)
    if action.nargs == 0:  # a flag
        parser.add_argument(old, dest=action.dest, action="store_const", const=action.const,
                            default=argparse.SUPPRESS, help=argparse.SUPPRESS)
        return
    parser.add_argument(old, dest=action.dest, type=action.type, nargs=action.nargs, choices=action.choices,
                        default=argparse.SUPPRESS, help=argparse.SUPPRESS)
