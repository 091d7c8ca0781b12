"""Every command: --version, --debug, defaults in --help, --device, old option spellings, seeds,
values that begin with a dash, outputs that would overwrite an input, and run_cli's split between
input errors (one line, exit 2) and bugs (traceback, exit 1), and SIGTERM."""
import importlib

import pytest

from structedit.cli_util import HelpFormatter, resolve_device, run_cli
from structedit.errors import InputError

PARSERS = [
    ("pipeline.cli", "edit_parser"), ("pipeline.cli", "analogy_parser"), ("segmentation.cli", "build_parser"),
    ("structedit.evaluate", "build_parser"), ("segmentation.evaluate", "build_parser"),
    ("imaging.evaluate", "build_parser"), ("structedit.train", "build_parser"), ("segmentation.train", "build_parser"),
    ("imaging.train", "build_parser"), ("segmentation.calibrate", "build_parser"),
    ("segmentation.recogniser", "build_parser"), ("segmentation.front", "build_parser"), ("imaging.cli", "build_parser"),
    ("structedit.synthetic.cli", "build_parser"), ("structedit.show", "build_parser"),
    ("structedit.shapeassembly.cli", "build_parser"), ("structedit.info", "build_parser"),
    ("segmentation.upright", "build_parser"),
]
DEVICE_COMMANDS = {"pipeline.cli:edit_parser", "pipeline.cli:analogy_parser", "segmentation.cli:build_parser",
                   "structedit.evaluate:build_parser", "segmentation.evaluate:build_parser",
                   "imaging.evaluate:build_parser", "structedit.train:build_parser",
                   "segmentation.train:build_parser", "imaging.train:build_parser", "imaging.cli:build_parser",
                   "segmentation.recogniser:build_parser", "segmentation.calibrate:build_parser",
                   "segmentation.front:build_parser", "segmentation.upright:build_parser"}


def parser_of(module, name):
    return getattr(importlib.import_module(module), name)()


@pytest.mark.parametrize("module,name", PARSERS)
def test_every_option_shows_its_default_and_there_is_version_and_debug(module, name, capsys):
    parser = parser_of(module, name)
    formatter = HelpFormatter(parser.prog)
    for action in parser._actions:
        if not action.option_strings or action.nargs == 0 or action.required or action.help == "==SUPPRESS==":
            continue
        assert "default" in formatter._get_help_string(action).lower(), (parser.prog, action.option_strings)
    options = {o for a in parser._actions for o in a.option_strings}
    assert {"--version", "--debug"} <= options
    assert ("--device" in options) == (f"{module}:{name}" in DEVICE_COMMANDS)
    with pytest.raises(SystemExit) as done:
        parser.parse_args(["--version"])
    assert done.value.code == 0 and capsys.readouterr().out.strip().startswith(parser.prog)
    assert "--debug" in parser.format_help()


def test_one_name_for_one_thing_old_spellings_still_parse():
    seg_train = parser_of("segmentation.train", "build_parser")
    args = seg_train.parse_args(["--data", "d", "--batch", "3", "--minutes", "2"])
    assert (args.batch_size, args.max_minutes) == (3, 2.0)
    assert "--batch " not in seg_train.format_help() and "--minutes" not in seg_train.format_help()
    segment = parser_of("segmentation.cli", "build_parser")
    assert segment.parse_args(["c.ply", "--out", "o.json", "--model", "w.pt"]).segmenter == "w.pt"
    assert segment.parse_args(["c.ply", "--out", "o.json"]).segmenter == "auto"
    assert parser_of("imaging.cli", "build_parser").parse_args(["i.png", "--out", "o", "--weights", "e.pt"]).image_encoder == "e.pt"
    assert parser_of("imaging.train", "build_parser").parse_args(["--data", "d", "--out", "o", "--no-progress"]).quiet
    for module, name in PARSERS:  # the segmenter weights are --segmenter wherever they are an option
        options = {o for a in parser_of(module, name)._actions for o in a.option_strings if a.help != "==SUPPRESS=="}
        assert not {"--batch", "--minutes", "--weights", "--no-progress"} & options


def test_devices():
    assert str(resolve_device("cpu")) == "cpu"
    with pytest.raises(InputError, match="not a torch device"):
        resolve_device("gpu0")
    import torch

    if not torch.cuda.is_available():
        with pytest.raises(InputError, match="no cuda device"):
            resolve_device("cuda")


# every command with --device: (module, main, arguments that reach the device check, nothing read yet)
DEVICE_MAINS = [
    ("structedit.cli", "main", ["train", "--data", "d", "--out", "o"]),
    ("segmentation.train", "main", ["--data", "d"]),
    ("imaging.train", "main", ["--data", "d", "--out", "o"]),
    ("segmentation.recogniser", "main", ["--data", "d", "--out", "r.pt"]),
    ("pipeline.cli", "edit_main", ["c.ply", "--out", "o"]),
    ("pipeline.cli", "analogy_main", ["a.png", "b.png", "c.ply", "--out", "o"]),
    ("structedit.cli", "main", ["segment", "c.ply", "--out", "o.json"]),
    ("structedit.cli", "main", ["image2shape", "i.png", "--out", "o.json"]),
    ("structedit.cli", "main", ["evaluate", "--task", "segment", "--data", "d", "--json", "o"]),
    ("segmentation.evaluate", "main", ["--data", "d", "--json", "o"]),
    ("imaging.evaluate", "main", ["--data", "d", "--json", "o"]),
]


def unavailable_device() -> tuple[str, str]:
    """(--device, the error's words) of a well-formed device this machine lacks."""
    import torch

    if not torch.cuda.is_available():
        return "cuda", "no cuda device is available"
    return f"cuda:{torch.cuda.device_count()}", "CUDA device(s)"


@pytest.mark.parametrize("module,name,argv", DEVICE_MAINS, ids=lambda v: v if isinstance(v, str) else v[0])
@pytest.mark.parametrize("kind", ["malformed", "unavailable"])
def test_a_bad_or_missing_device_is_one_line_and_exit_2(tmp_path, monkeypatch, capsys, module, name, argv, kind):
    import cv2
    import numpy as np

    monkeypatch.chdir(tmp_path)
    for image in ("a.png", "b.png"):  # the analogy reads its images first
        picture = np.full((8, 8, 3), 255, np.uint8)
        picture[2:6, 3:5] = 40  # an object on a plain background
        cv2.imwrite(image, picture)
    device, words = ("tpu0", "is not a torch device") if kind == "malformed" else unavailable_device()
    code = run_cli(module, getattr(importlib.import_module(module), name), [*argv, "--device", device])
    err = capsys.readouterr().err
    assert code == 2 and f"--device {device!r}" in err and words in err and err.count("\n") == 1, err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.png", "b.png"]  # nothing written


def test_run_cli_input_errors_bugs_and_debug(capsys):
    def bad_input(argv):
        raise InputError("the file is no good\nsecond line")

    def bug(argv):
        return {}["missing"]

    assert run_cli("prog", bad_input, []) == 2
    assert capsys.readouterr().err == "prog: error: the file is no good\n"
    assert run_cli("prog", lambda argv: (_ for _ in ()).throw(FileNotFoundError("x.ply: no such file")), []) == 2
    assert capsys.readouterr().err == "prog: error: x.ply: no such file\n"
    assert run_cli("prog", bug, []) == 1
    err = capsys.readouterr().err
    assert "Traceback" in err and "KeyError" in err and "internal error" in err
    assert run_cli("prog", bad_input, ["--debug"]) == 2
    err = capsys.readouterr().err
    assert "Traceback" in err and err.endswith("prog: error: the file is no good\n")


def test_structedit_version(capsys):
    from structedit.cli import main

    assert main(["--version"]) == 0
    assert capsys.readouterr().out.startswith("structedit ")


def test_the_thread_count_limits_torch_and_numpys_blas():
    import torch
    from threadpoolctl import threadpool_info, threadpool_limits

    from structedit.cli_util import set_cpu_threads

    before = torch.get_num_threads()
    with threadpool_limits(limits=None):  # the BLAS limits are put back on leaving
        set_cpu_threads(1)
        blas = [pool["num_threads"] for pool in threadpool_info() if pool["user_api"] == "blas"]
        assert torch.get_num_threads() == 1
        assert blas and all(n == 1 for n in blas)
    torch.set_num_threads(before)


SEEDED = [(module, name) for module, name in PARSERS
          if any("--seed" in a.option_strings for a in parser_of(module, name)._actions)]


@pytest.mark.parametrize("module,name", SEEDED)
def test_every_seed_is_checked_by_the_parser(module, name, capsys):
    from structedit.cli_util import MAX_SEED

    parser = parser_of(module, name)
    action = next(a for a in parser._actions if "--seed" in a.option_strings)
    assert action.type("7") == 7 and action.type(str(MAX_SEED)) == MAX_SEED
    for bad in ("-1", str(MAX_SEED + 1), "99999999999999999999", "1.5"):
        with pytest.raises(Exception):
            action.type(bad)
    with pytest.raises(SystemExit) as done:  # numpy and torch would raise deep inside: a usage error instead
        parser.parse_args(["--seed", "-1"])
    assert done.value.code == 2 and "--seed" in capsys.readouterr().err


def test_an_up_axis_that_begins_with_a_dash_is_the_options_value():
    edit = parser_of("pipeline.cli", "edit_parser")
    for axis in ("-x", "-y", "-z"):
        assert edit.parse_args(["c.ply", "--up", axis]).up == axis
        assert edit.parse_args(["c.ply", f"--up={axis}"]).up == axis
    assert parser_of("segmentation.cli", "build_parser").parse_args(["c.ply", "--out", "o.json", "--up", "-z"]).up == "-z"
    assert edit.parse_args(["c.ply", "--up", "z", "-n", "3"]).n == 3  # a dashed option after it stays an option


def test_an_output_that_is_an_input_by_any_path_is_refused(tmp_path, monkeypatch):
    import os

    from structedit.cli_util import check_spares_inputs

    cloud = tmp_path / "in.ply"
    cloud.write_bytes(b"data")
    os.symlink(cloud, tmp_path / "link.ply")
    monkeypatch.chdir(tmp_path)
    for same in (cloud, "in.ply", "./in.ply", tmp_path / "link.ply"):
        with pytest.raises(InputError, match="would overwrite the input"):
            check_spares_inputs([cloud], labels=same)
    check_spares_inputs([cloud], out=tmp_path / "out.json", labels=None)  # other files, or none, are fine
    assert cloud.read_bytes() == b"data"


def test_sigterm_stops_a_command_as_ctrl_c_does_and_its_staged_files_go(tmp_path, capsys):
    import os
    import signal

    from structedit.atomic import atomic_path

    def work(argv):
        with atomic_path(tmp_path / "out.json") as tmp:
            tmp.write_text("half")
            os.kill(os.getpid(), signal.SIGTERM)
        return 0

    before = signal.getsignal(signal.SIGTERM)
    assert run_cli("prog", work, []) == 128 + signal.SIGTERM
    assert capsys.readouterr().err == "prog: terminated\n"
    assert list(tmp_path.iterdir()) == []  # neither the output nor its temporary file
    assert signal.getsignal(signal.SIGTERM) is before  # put back


def test_a_file_that_cannot_be_created_is_named_not_its_temporary(tmp_path, capsys):
    from structedit.atomic import atomic_write_text

    def work(argv):
        atomic_write_text(tmp_path / "no_folder" / "out.json", "{}")

    assert run_cli("prog", work, []) == 2
    err = capsys.readouterr().err
    assert "cannot write" in err and "no_folder/out.json" in err and ".tmp" not in err


def test_a_usage_error_is_one_line_warnings_are_lines_and_a_closed_pipe_is_quiet(capsys):
    import warnings

    parser = parser_of("pipeline.cli", "edit_parser")
    with pytest.raises(SystemExit) as done:
        parser.parse_args(["c.ply", "--no-such-option"])
    err = capsys.readouterr().err
    assert done.value.code == 2 and err.count("\n") == 1 and err.startswith("edit_pointcloud: error:")

    def warns(argv):
        warnings.warn("the cloud is large")
        return 0

    assert run_cli("prog", warns, []) == 0
    assert capsys.readouterr().err == "prog: warning: the cloud is large\n"

    def reader_gone(argv):
        raise BrokenPipeError(32, "Broken pipe")

    assert run_cli("prog", reader_gone, []) == 0


def test_a_process_forked_while_a_command_runs_still_dies_of_sigterm():
    import multiprocessing
    import os
    import signal
    import time

    fork = multiprocessing.get_context("fork")
    started = fork.Event()

    def wait():
        started.set()
        time.sleep(60)

    def work(argv):  # a DataLoader or a distance pool forks its workers, then stops them with SIGTERM
        child = fork.Process(target=wait)
        child.start()
        started.wait(30)
        os.kill(child.pid, signal.SIGTERM)
        child.join(60)
        return 0 if child.exitcode == -signal.SIGTERM else 3

    assert run_cli("prog", work, []) == 0


def test_a_forked_worker_takes_sigterm_by_default_while_its_parent_raises():
    """Python runs a handler only between bytecodes: a pool worker that SIGTERM finds entering a lock
    wait would never die, and ``Pool.terminate`` would wait on it forever. Forked children get SIG_DFL."""
    import multiprocessing
    import signal

    fork = multiprocessing.get_context("fork")

    def report(conn):
        conn.send(signal.getsignal(signal.SIGTERM) == signal.SIG_DFL)

    def work(argv):
        parent_raises = getattr(signal.getsignal(signal.SIGTERM), "raises_terminated", False)
        receive, send = fork.Pipe(duplex=False)
        child = fork.Process(target=report, args=(send,))
        child.start()
        child_default = receive.recv() if receive.poll(30) else None
        child.join(30)
        return 0 if parent_raises and child_default is True else 3

    assert run_cli("prog", work, []) == 0


WEIGHTS_OUTPUTS = [
    ("structedit.train", ["--data", "d", "--out", "run", "--export", "notes.txt"]),
    ("imaging.train", ["--data", "d", "--out", "run", "--export", "notes.txt"]),
    ("segmentation.calibrate", ["--data", "d", "--out", "notes.txt"]),
    ("segmentation.front", ["--data", "d", "--out", "notes.txt"]),
    ("segmentation.recogniser", ["--data", "d", "--out", "notes.txt"]),
    ("segmentation.upright", ["--data", "d", "--out", "notes.txt"]),
]


@pytest.mark.parametrize("module,argv", WEIGHTS_OUTPUTS, ids=[m for m, _ in WEIGHTS_OUTPUTS])
def test_a_weights_output_that_names_another_kind_of_file_is_refused(tmp_path, monkeypatch, capsys, module, argv):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "notes.txt").write_text("my notes\n")
    code = run_cli(module, importlib.import_module(module).main, argv)
    err = capsys.readouterr().err
    assert code == 2 and "notes.txt exists and is not a weights file" in err and err.count("\n") == 1, err
    assert (tmp_path / "notes.txt").read_text() == "my notes\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["notes.txt"]


def test_old_weights_may_be_replaced(tmp_path):
    import torch

    from structedit.cli_util import check_weights_output

    torch.save({"w": torch.zeros(2)}, tmp_path / "old.pt")
    check_weights_output(export=tmp_path / "old.pt", out=tmp_path / "new.pt", other=None)  # no error
    (tmp_path / "old.pt").write_bytes(b"PK")  # a damaged file is not a zip either
    with pytest.raises(InputError, match="--export .*old.pt exists and is not a weights file"):
        check_weights_output(export=tmp_path / "old.pt")


@pytest.mark.parametrize("module,name", PARSERS)
def test_an_empty_value_is_a_usage_error_never_the_current_folder(module, name, capsys):
    parser = parser_of(module, name)
    for argv in (["--out", ""], ["--out="], ["  "]):
        with pytest.raises(SystemExit) as stop:
            parser.parse_args(argv)
        assert stop.value.code == 2
        assert "is given an empty value" in capsys.readouterr().err


def test_edit_pointcloud_out_empty_with_overwrite_leaves_the_current_folder(tmp_path, monkeypatch, capsys):
    from pipeline.cli import edit_main

    monkeypatch.chdir(tmp_path)
    (tmp_path / "keep.txt").write_text("mine")
    with pytest.raises(SystemExit) as stop:
        run_cli("edit_pointcloud", edit_main, ["chair.ply", "--out", "", "--overwrite"])
    assert stop.value.code == 2
    assert "--out is given an empty value" in capsys.readouterr().err
    assert [p.name for p in tmp_path.iterdir()] == ["keep.txt"]
