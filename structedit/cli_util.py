"""Shared behaviour of the console scripts: one-line errors for bad input, tracebacks for bugs,
``--version``, ``--debug``, ``--device`` and help that shows every default.

``run_cli`` prints the project's own input errors (``structedit.errors.InputError``) and OS errors
(a missing or unreadable file, a full disk) as ``prog: error: <first line>`` and returns 2; any
other exception is a bug: its traceback is printed and 1 returned. ``--debug`` anywhere on the
command line shows the traceback of input errors too. SIGTERM (``timeout``, a batch scheduler) stops
a command as Ctrl-C does, so that its staged outputs are cleaned up (exit 143).
"""
from __future__ import annotations

import argparse
import math
import numbers
import os
import signal
import sys
import threading
import traceback
import warnings
from contextlib import contextmanager
from pathlib import Path
from typing import Callable, Sequence

from .errors import InputError

EXIT_INPUT_ERROR = 2
EXIT_BUG = 1
EXIT_TERMINATED = 128 + signal.SIGTERM
MAX_SEED = 2 ** 32 - 1  # seeds of numpy's and torch's generators, as every ``--seed`` takes them
IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff", ".webp")  # what OpenCV writes


class Terminated(BaseException):
    """SIGTERM, raised in the main thread while ``run_cli`` runs a command."""


def _terminate_handler(owner: int):
    """The SIGTERM handler of the process ``owner``: raise ``Terminated`` there; a process forked from
    it dies as the signal asks (``_default_sigterm_after_fork``; this covers a signal that arrives
    during the fork)."""
    def terminate(signum, frame):
        if os.getpid() != owner:
            signal.signal(signum, signal.SIG_DFL)
            os.kill(os.getpid(), signum)
            return
        raise Terminated()
    terminate.raises_terminated = True
    return terminate


def _default_sigterm_after_fork():
    """A forked child (a pool or DataLoader worker) takes SIGTERM's default action again, so that it
    dies at once: Python runs a handler only between bytecodes, and a worker that the signal finds
    entering a lock wait never would (``multiprocessing.Pool.terminate`` then waits on it forever)."""
    if getattr(signal.getsignal(signal.SIGTERM), "raises_terminated", False):
        signal.signal(signal.SIGTERM, signal.SIG_DFL)


os.register_at_fork(after_in_child=_default_sigterm_after_fork)


@contextmanager
def warnings_as_messages(prog: str):
    """Show warnings as ``prog: warning: ...`` lines on stderr (not Python's file, line and source)."""
    with warnings.catch_warnings():
        warnings.showwarning = lambda message, *_, **__: print(f"{prog}: warning: {message}", file=sys.stderr)
        yield


def run_cli(prog: str, main: Callable[[Sequence[str]], int | None], argv: Sequence[str] | None = None) -> int:
    """Run ``main(argv)`` and turn its exceptions into exit codes (see the module docstring)."""
    argv = sys.argv[1:] if argv is None else list(argv)
    debug = "--debug" in argv
    in_main = threading.current_thread() is threading.main_thread()  # only the main thread may take signals
    previous = signal.signal(signal.SIGTERM, _terminate_handler(os.getpid())) if in_main else None
    try:
        with warnings_as_messages(prog):
            return int(main(argv) or 0)
    except BrokenPipeError:  # the reader of the output went away (``| head``): nothing more to say
        try:  # and nothing for Python to flush into the closed pipe at exit
            os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        except (AttributeError, OSError, ValueError):  # stdout is no file (captured)
            pass
        return 0
    except KeyboardInterrupt:
        print(f"{prog}: interrupted", file=sys.stderr)
        return 130
    except Terminated:
        print(f"{prog}: terminated", file=sys.stderr)
        return EXIT_TERMINATED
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
    finally:
        if in_main:
            signal.signal(signal.SIGTERM, previous)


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


class ArgumentParser(argparse.ArgumentParser):
    """argparse's parser, but a value that begins with a dash is the option's own when it is one of
    its choices: ``--up -y`` as ``--up=-y`` (argparse alone takes ``-y`` for an option); and a usage
    error is one line, as every other input error (``--help`` shows the usage); an empty value
    (``--out ""``, an unset shell variable) is a usage error, never the current folder."""

    def error(self, message: str):
        self.exit(EXIT_INPUT_ERROR, f"{self.prog}: error: {message} (--help lists the options)\n")

    def parse_known_args(self, args=None, namespace=None):
        args = list(sys.argv[1:] if args is None else args)
        for i, arg in enumerate(map(str, args)):
            option, _, value = arg.partition("=") if arg.startswith("--") and "=" in arg else (None, "", arg)
            if not value.strip():
                name = option or (args[i - 1] if i and str(args[i - 1]).startswith("-") else "an argument")
                self.error(f"{name} is given an empty value (an unset shell variable?)")
        dashed = {option: action.choices for action in self._actions if action.choices
                  and any(str(c).startswith("-") for c in action.choices) for option in action.option_strings}
        joined = []
        for arg in args:
            if joined and joined[-1] in dashed and arg in dashed[joined[-1]]:
                joined[-1] = f"{joined[-1]}={arg}"
            else:
                joined.append(arg)
        return super().parse_known_args(joined, namespace)


def make_parser(prog: str, description: str | None = None, **kwargs) -> argparse.ArgumentParser:
    """An ``ArgumentParser`` with the project's help formatter, ``--version`` and ``--debug``."""
    parser = ArgumentParser(prog=prog, description=description, formatter_class=HelpFormatter, **kwargs)
    add_standard_options(parser)
    return parser


def _number(kind, text: str, ok, words: str):
    try:
        value = kind(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not (math.isfinite(value) and ok(value)):
        raise argparse.ArgumentTypeError(f"must be {words}, not {text}")
    return value


def finite_float(text: str) -> float:
    """argparse type: a finite number (an angle)."""
    return _number(float, text, lambda v: True, "a finite number")


def positive_float(text: str) -> float:
    """argparse type: a finite number above 0 (a learning rate, a factor)."""
    return _number(float, text, lambda v: v > 0, "above 0")


def nonnegative_float(text: str) -> float:
    """argparse type: a finite number of at least 0 (a weight decay, a clip norm; 0: off)."""
    return _number(float, text, lambda v: v >= 0, "0 or more")


def seed_value(text: str) -> int:
    """The argparse type of every ``--seed``: an integer from 0 to ``MAX_SEED``."""
    return _number(int, text, lambda v: 0 <= v <= MAX_SEED, f"between 0 and {MAX_SEED}")


def check_seed(seed) -> int:
    """A seed given from Python as the generators take it: an integer from 0 to ``MAX_SEED``, or an
    InputError (numpy and torch would fail with their own words)."""
    if isinstance(seed, bool) or not isinstance(seed, numbers.Integral) or not 0 <= seed <= MAX_SEED:
        raise InputError(f"a seed is an integer from 0 to {MAX_SEED}, got {seed!r}")
    return int(seed)


def positive_int(text: str) -> int:
    """argparse type: an integer of at least 1 (a size, a count, an interval)."""
    return _number(int, text, lambda v: v >= 1, "at least 1")


def int_in(low: int, high: int):
    """argparse type: an integer from ``low`` to ``high`` (an image size, a batch that batch norm needs two of)."""
    def parse(text: str) -> int:
        return _number(int, text, lambda v: low <= v <= high, f"from {low} to {high}")

    return parse


def check_outside(folder: str | os.PathLike | None, **outputs: str | os.PathLike | None) -> None:
    """InputError when an output (keyword: its option) lies in ``folder``, a dataset the command reads:
    a command never writes into its data (a file there may be read as one of its shapes next time)."""
    if folder is None:
        return
    root = Path(folder).resolve()
    for option, output in outputs.items():
        if output is not None and (Path(output).resolve() == root or root in Path(output).resolve().parents):
            raise InputError(f"--{option.replace('_', '-')} {output} lies in the data folder {folder}; "
                             "write it elsewhere")


def check_spares_inputs(inputs: Sequence[str | os.PathLike], **outputs: str | os.PathLike | None) -> None:
    """InputError when an output file (keyword: its option, ``labels`` for ``--labels``) is one of the
    ``inputs``, by any path to it: a command never writes over what it reads."""
    def same(a: Path, b: Path) -> bool:
        return a.resolve() == b.resolve() or (a.exists() and b.exists() and os.path.samefile(a, b))

    for option, output in outputs.items():
        for source in inputs:
            if output is not None and same(Path(output), Path(source)):
                raise InputError(f"--{option.replace('_', '-')} {output} would overwrite the input {source}; "
                                 "name another file")


def check_weights_output(**outputs: str | os.PathLike | None) -> None:
    """InputError when a weights file to write (keyword: its option) names a file that exists and is
    not a torch file (a zip archive, ``torch.save``'s format): a command replaces old weights, never a
    file of another kind named by mistake."""
    import zipfile

    for option, output in outputs.items():
        if output is not None and Path(output).is_file() and not zipfile.is_zipfile(output):
            raise InputError(f"--{option.replace('_', '-')} {output} exists and is not a weights file; "
                             "name another file or remove it")

def check_distinct_outputs(**outputs: str | os.PathLike | None) -> None:
    """InputError when two output files (keyword: its option) are one file: one would be lost."""
    seen: dict[Path, str] = {}
    for option, output in outputs.items():
        if output is None:
            continue
        key = Path(output).resolve()
        if key in seen:
            raise InputError(f"--{seen[key]} and --{option} name the same file {output}; name two files")
        seen[key] = option


def make_output_folders(**outputs: str | os.PathLike | None) -> None:
    """Make the folder of each output file (keyword: its option) before any work, as ``mkdir -p``
    would; InputError when one cannot be made (a file in the way, no permission)."""
    for option, output in outputs.items():
        if output is not None:
            try:
                Path(output).parent.mkdir(parents=True, exist_ok=True)
            except OSError as e:
                raise InputError(f"--{option} {output}: cannot make its folder ({e.strerror})") from None


def check_image_output(option: str, path: str | os.PathLike | None, suffixes: Sequence[str] = IMAGE_SUFFIXES) -> None:
    """InputError unless the image file ``path`` (None: none asked for) ends in one of ``suffixes``,
    the kinds the writer can write."""
    if path is not None and Path(path).suffix.lower() not in suffixes:
        raise InputError(f"{option} {path}: an image file's name ends in {' '.join(suffixes)}")


def add_standard_options(parser: argparse.ArgumentParser) -> None:
    """``--version`` and ``--debug`` (read by ``run_cli`` from the raw arguments)."""
    parser.add_argument("--version", action="version", version=f"%(prog)s {version()}")
    parser.add_argument("--debug", action="store_true", help="show the full traceback of an error")


def add_device_option(parser: argparse.ArgumentParser) -> None:
    """``--device`` (default cpu), checked by ``resolve_device``."""
    parser.add_argument("--device", default="cpu", help="torch device to run the models on: cpu, cuda, cuda:1, mps")


def resolve_device(name, what: str = "--device"):
    """A ``torch.device`` for ``name`` (a string or a device); ``InputError`` if torch does not know it
    or it is not available here. ``what`` names it in the message (the option, or ``device`` in Python)."""
    import torch

    try:
        device = torch.device(name)
    except (RuntimeError, ValueError, TypeError):
        raise InputError(f"{what} {name!r} is not a torch device (use cpu, cuda, cuda:N or mps)") from None
    available = {"cpu": lambda: True, "cuda": torch.cuda.is_available,
                 "mps": lambda: getattr(torch.backends, "mps", None) is not None and torch.backends.mps.is_available()}
    if not available.get(device.type, lambda: False)():
        raise InputError(f"{what} {str(name)!r}: no {device.type} device is available on this machine")
    if device.type == "cuda" and device.index is not None and device.index >= torch.cuda.device_count():
        raise InputError(f"{what} {str(name)!r}: this machine has {torch.cuda.device_count()} CUDA device(s)")
    return device


def set_cpu_threads(count: int) -> None:
    """Use ``count`` CPU threads in torch and in numpy's BLAS (OpenBLAS / MKL, through threadpoolctl).

    The contact step's small least-squares solves run several times slower with a multi-threaded
    BLAS on a busy machine, so the commands limit it with torch's ``--threads``."""
    import torch
    from threadpoolctl import threadpool_limits

    torch.set_num_threads(count)
    threadpool_limits(limits=count, user_api="blas")


def given_options(parser: argparse.ArgumentParser, argv: Sequence[str]) -> set[str]:
    """The ``dest`` of every option that ``argv`` names (any spelling, alias or abbreviation): ``argv``
    parsed again with every default suppressed."""
    defaults = [(action, action.default) for action in parser._actions]
    try:
        for action, _ in defaults:
            action.default = argparse.SUPPRESS
        return set(vars(parser.parse_args(list(argv))))
    finally:
        for action, default in defaults:
            action.default = default


def adopt_resumed_settings(args: argparse.Namespace, recorded: dict, given: set[str],
                           free: Sequence[str] = ()) -> None:
    """On ``--resume``: each setting of ``recorded`` ({dest: the resumed run's value}) that the command
    line did not give becomes the run's; one it gave with another value is an InputError (a resumed
    run keeps its settings), but for those named in ``free``: the budget (``--steps``: a run may be
    given more) and a file named another way that the caller checks by its content."""
    def plain(value):
        return list(value) if isinstance(value, (list, tuple)) else value

    for name, before in recorded.items():
        if name in given and name in free:
            continue
        if name in given and plain(getattr(args, name)) != plain(before):
            raise InputError(f"--{name.replace('_', '-')} {getattr(args, name)} differs from the resumed run's "
                             f"{before} (a resumed run keeps its settings)")
        setattr(args, name, before)


def add_alias(parser: argparse.ArgumentParser, old: str, new: str) -> None:
    """Accept the old spelling ``old`` of the option ``new`` too, hidden from the help."""
    action = next(a for a in parser._actions if new in a.option_strings)
    if action.nargs == 0:  # a flag
        parser.add_argument(old, dest=action.dest, action="store_const", const=action.const,
                            default=argparse.SUPPRESS, help=argparse.SUPPRESS)
        return
    parser.add_argument(old, dest=action.dest, type=action.type, nargs=action.nargs, choices=action.choices,
                        default=argparse.SUPPRESS, help=argparse.SUPPRESS)
