"""`structedit train`: checkpoints, exact resume, reproducibility, export, data-parallel runs."""
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest
import torch

from structedit.cli_util import run_cli
from structedit.model_structedit import StructEdit
from structedit.model_structurenet import StructureNet
from structedit.errors import InputError
from structedit.train import CHECKPOINT, loader_workers, main, process_device
from train_fixtures import synth_dir, train_args  # noqa: F401

REPO = Path(__file__).resolve().parents[1]


def load(run_dir: Path) -> dict:
    return torch.load(run_dir / CHECKPOINT, map_location="cpu", weights_only=True)


def assert_same_state(a: dict, b: dict) -> None:
    assert a["step"] == b["step"]
    assert a["model"].keys() == b["model"].keys()
    for k in a["model"]:
        assert torch.equal(a["model"][k], b["model"][k]), k
    for sa, sb in zip(a["optimizer"]["state"].values(), b["optimizer"]["state"].values()):
        assert torch.equal(sa["exp_avg"], sb["exp_avg"]) and torch.equal(sa["exp_avg_sq"], sb["exp_avg_sq"])
    assert a["scheduler"] == b["scheduler"]
    assert all(torch.equal(x["cpu"], y["cpu"]) for x, y in zip(a["rng"], b["rng"]))


def test_resume_gives_the_state_of_an_uninterrupted_run(synth_dir, tmp_path):
    full, part = tmp_path / "full", tmp_path / "part"
    assert main(train_args(synth_dir, full, "--steps", "4")) == 0
    assert main(train_args(synth_dir, part, "--steps", "2")) == 0
    assert load(part)["step"] == 2
    assert main(["--out", str(part), "--resume", "--steps", "4", "--threads", "1"]) == 0
    assert_same_state(load(full), load(part))
    log = (part / "log.txt").read_text()
    assert "resume at step 2/4" in log and "kl" in log and "diff_box" in log


def test_stop_after_then_resume_gives_the_uninterrupted_cosine_run(synth_dir, tmp_path):
    full, part = tmp_path / "full", tmp_path / "part"
    assert main(train_args(synth_dir, full, "--steps", "4", "--schedule", "cosine")) == 0
    assert main(train_args(synth_dir, part, "--steps", "4", "--schedule", "cosine", "--stop-after", "3")) == 0
    stopped = load(part)
    assert stopped["step"] == 3 and stopped["total_steps"] == 4 and stopped["optimizer"]["param_groups"][0]["lr"] > 0
    assert "stopped at step 3" in (part / "log.txt").read_text()
    assert main(["--out", str(part), "--resume", "--threads", "1"]) == 0
    assert_same_state(load(full), load(part))


def test_a_finished_cosine_run_resumed_longer_follows_the_new_curve(synth_dir, tmp_path):
    run = tmp_path / "run"
    assert main(train_args(synth_dir, run, "--steps", "2", "--schedule", "cosine")) == 0
    before = load(run)
    assert before["optimizer"]["param_groups"][0]["lr"] == 0  # the end of the 2-step curve
    assert main(["--out", str(run), "--resume", "--steps", "4", "--threads", "1", "--log-every", "1"]) == 0
    after = load(run)
    assert any(not torch.equal(before["model"][k], after["model"][k]) for k in before["model"])
    lines = [ln for ln in (run / "log.txt").read_text().splitlines() if " step 3 lr " in ln]
    assert len(lines) == 1 and float(lines[0].split(" lr ")[1].split()[0]) > 0


def test_a_run_killed_after_a_checkpoint_resumes_exactly(synth_dir, tmp_path, monkeypatch):
    full, killed = tmp_path / "full", tmp_path / "killed"
    assert main(train_args(synth_dir, full, "--steps", "4")) == 0
    calls = {"n": 0}
    loss = StructEdit.loss

    def dying_loss(self, batch):
        calls["n"] += 1
        if calls["n"] == 4:
            raise KeyboardInterrupt  # dies in step 4, after the checkpoint of step 2
        return loss(self, batch)

    monkeypatch.setattr(StructEdit, "loss", dying_loss)
    with pytest.raises(KeyboardInterrupt):
        main(train_args(synth_dir, killed, "--steps", "4", "--checkpoint-every", "2"))
    monkeypatch.setattr(StructEdit, "loss", loss)
    assert load(killed)["step"] == 2
    assert sorted(p.name for p in killed.iterdir()) == [CHECKPOINT, "log.txt"]  # no half-written files
    assert main(["--out", str(killed), "--resume", "--threads", "1"]) == 0
    assert_same_state(load(full), load(killed))


@pytest.mark.slow
def test_a_sigkilled_process_resumes_exactly(synth_dir, tmp_path):
    args = ["--model", "structurenet", "--steps", "40", "--checkpoint-every", "1"]
    full, killed = tmp_path / "full", tmp_path / "killed"
    assert main(train_args(synth_dir, full, *args)) == 0
    proc = subprocess.Popen([sys.executable, "-m", "structedit.train", *train_args(synth_dir, killed, *args)],
                            cwd=REPO, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.time() + 120
    while time.time() < deadline and proc.poll() is None:
        if (killed / CHECKPOINT).exists() and load(killed)["step"] >= 3:
            break
        time.sleep(0.05)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    assert main(["--out", str(killed), "--resume", "--threads", "1"]) == 0
    assert_same_state(load(full), load(killed))


def test_accumulated_micro_batches_step_like_one_batch_of_their_size(synth_dir, tmp_path):
    common = ["--variant", "ae", "--steps", "2", "--seed", "3"]  # the AE: no noise drawn per micro-batch
    runs = {"whole": ["--batch-size", "8"], "accumulated": ["--batch-size", "4", "--accumulate", "2"],
            "half": ["--batch-size", "4"]}
    for name, extra in runs.items():
        assert main(train_args(synth_dir, tmp_path / name, *common, *extra)) == 0
    whole, accumulated, half = (load(tmp_path / name) for name in runs)
    assert accumulated["settings"]["accumulate"] == 2 and whole["settings"]["accumulate"] == 1
    assert accumulated["provenance"]["accumulate"] == 2
    for k in whole["model"]:
        assert torch.allclose(whole["model"][k], accumulated["model"][k], atol=1e-6, rtol=1e-5), k
    moments = [(a["exp_avg"], b["exp_avg"], c["exp_avg"]) for a, b, c in zip(
        *(run["optimizer"]["state"].values() for run in (whole, accumulated, half)))]
    for a, b, _ in moments:  # the gradients themselves (Adam's first steps hide their size)
        assert torch.allclose(a, b, atol=1e-6, rtol=1e-4)
    assert not all(torch.allclose(a, c, atol=1e-6, rtol=1e-4) for a, _, c in moments)
    run = tmp_path / "accumulated"
    assert run_cli("structedit train", main, ["--out", str(run), "--resume", "--accumulate", "3"]) == 2
    assert main(["--out", str(run), "--resume", "--steps", "3", "--threads", "1"]) == 0
    assert load(run)["settings"]["accumulate"] == 2 and load(run)["step"] == 3


def test_cuda_is_the_gpu_of_the_local_rank(monkeypatch):
    """The CUDA branch of ``--device`` on a machine without one: torch.cuda stubbed."""
    chosen = []
    monkeypatch.setattr(torch.cuda, "is_available", lambda: True)
    monkeypatch.setattr(torch.cuda, "device_count", lambda: 4)
    monkeypatch.setattr(torch.cuda, "set_device", chosen.append)
    monkeypatch.setenv("LOCAL_RANK", "2")
    assert process_device("cuda") == torch.device("cuda", 2)
    assert process_device("cuda:1") == torch.device("cuda", 1)
    assert process_device("cpu") == torch.device("cpu")
    assert chosen == [torch.device("cuda", 2), torch.device("cuda", 1)]
    monkeypatch.setenv("LOCAL_RANK", "4")  # more processes than GPUs on the node
    with pytest.raises(InputError, match="4 CUDA device"):
        process_device("cuda")


def test_quiet_draws_no_progress_bar(synth_dir, tmp_path, capfd):
    assert main(train_args(synth_dir, tmp_path / "q", "--steps", "2", "--quiet")) == 0
    assert "train structedit" not in capfd.readouterr().err
    assert main(["--out", str(tmp_path / "q"), "--resume", "--steps", "3", "--threads", "1"]) == 0  # not a setting
    assert "train structedit" in capfd.readouterr().err and load(tmp_path / "q")["step"] == 3


def test_a_seed_makes_the_run_reproducible(synth_dir, tmp_path):
    for name, seed in (("a", "1"), ("b", "1"), ("c", "2")):
        assert main(train_args(synth_dir, tmp_path / name, "--steps", "2", "--seed", seed)) == 0
    a, b, c = (load(tmp_path / n)["model"] for n in "abc")
    assert all(torch.equal(a[k], b[k]) for k in a)
    assert not all(torch.equal(a[k], c[k]) for k in a)


def test_dataloader_workers_change_no_batch(synth_dir, tmp_path, monkeypatch):
    monkeypatch.setattr(os, "cpu_count", lambda: 2)
    assert loader_workers(None, 1) == 1 and loader_workers(None, 2) == 0 and loader_workers(3, 2) == 3
    monkeypatch.setattr(os, "cpu_count", lambda: 1)
    assert loader_workers(None, 1) == 0
    for name, workers in (("none", "0"), ("one", "1")):
        assert main(train_args(synth_dir, tmp_path / name, "--steps", "3", "--workers", workers)) == 0
    assert_same_state(load(tmp_path / "none"), load(tmp_path / "one"))


def test_refuses_a_non_empty_run_dir_and_changed_settings(synth_dir, tmp_path, capsys):
    run = tmp_path / "run"
    run.mkdir()
    (run / "notes.txt").write_text("mine")
    assert run_cli("structedit train", main, train_args(synth_dir, run, "--steps", "1")) == 2
    err = capsys.readouterr().err.strip()
    assert "not empty" in err and len(err.splitlines()) == 1
    assert main(train_args(synth_dir, run, "--steps", "1", "--overwrite")) == 0
    assert (run / "notes.txt").read_text() == "mine"
    assert run_cli("structedit train", main, ["--out", str(run), "--resume", "--lr", "0.5"]) == 2
    assert "differs" in capsys.readouterr().err
    assert run_cli("structedit train", main, ["--out", str(tmp_path / "none"), "--export", "x.pt"]) == 2


def test_loss_weights_override_the_model_config_and_are_kept_on_resume(synth_dir, tmp_path, capsys):
    run = tmp_path / "weighted"
    assert main(train_args(synth_dir, run, "--steps", "1", "--loss-weights", "diff_box=50", "kl=0")) == 0
    config = load(run)["config"]
    assert config["diff_box_weight"] == 50 and config["kl_weight"] == 0 and config["box_weight"] == 20
    assert StructEdit.from_pretrained(run / CHECKPOINT).config.diff_box_weight == 50
    assert main(["--out", str(run), "--resume", "--steps", "2"]) == 0
    assert load(run)["step"] == 2 and load(run)["config"]["diff_box_weight"] == 50
    assert run_cli("structedit train", main, ["--out", str(run), "--resume", "--steps", "3",
                                              "--loss-weights", "diff_box=5"]) == 2
    assert "differs" in capsys.readouterr().err
    assert run_cli("structedit train", main, train_args(synth_dir, tmp_path / "bad", "--steps", "1",
                                                        "--loss-weights", "nosuch=1")) == 2
    err = capsys.readouterr().err
    assert "no loss term 'nosuch'" in err and "diff_box" in err
    with pytest.raises(SystemExit):
        main(train_args(synth_dir, tmp_path / "bad2", "--steps", "1", "--loss-weights", "diff_box"))


def test_checkpoint_and_export_load_without_code(synth_dir, tmp_path):
    run, bundle = tmp_path / "run", tmp_path / "weights" / "tiny.pt"
    assert main(train_args(synth_dir, run, "--steps", "2", "--variant", "ae")) == 0
    ckpt = load(run)
    assert ckpt["config"]["variational"] is False and ckpt["config"]["hidden_size"] == 16
    assert ckpt["settings"]["weight_decay"] == 1e-5 and ckpt["world_size"] == 1
    assert main(["--out", str(run), "--export", str(bundle)]) == 0
    data = torch.load(bundle, weights_only=True)
    assert "optimizer" not in data and "rng" not in data
    assert all(v.dtype == torch.float16 for v in data["model"].values() if v.is_floating_point())
    full, half = StructEdit.from_pretrained(run / CHECKPOINT), StructEdit.from_pretrained(bundle)
    for k, v in full.state_dict().items():
        assert torch.allclose(v, half.state_dict()[k], atol=1e-2, rtol=1e-2)


def test_structurenet_trains_with_the_adam_weight_decay_applied(synth_dir, tmp_path):
    run = tmp_path / "sn"
    assert main(train_args(synth_dir, run, "--model", "structurenet", "--steps", "2", "--weight-decay", "0.5",
                           "--kinds", "stool")) == 0
    ckpt = load(run)
    assert ckpt["model_class"] == "StructureNet" and ckpt["settings"]["kinds"] == ["stool"]
    assert ckpt["optimizer"]["param_groups"][0]["weight_decay"] == 0.5
    assert StructureNet.from_pretrained(run / CHECKPOINT).config.feature_size == 16


def test_knn_neighbourhood_pairs_are_cached_in_the_run(synth_dir, tmp_path):
    run = tmp_path / "geo"
    assert main(train_args(synth_dir, run, "--neighborhood", "geo", "--k", "3", "--kinds", "stool",
                           "--steps", "1")) == 0
    cache = list(run.glob("neighbors_geo_k3_*.npy"))
    assert len(cache) == 1
    assert main(["--out", str(run), "--resume", "--steps", "2", "--threads", "1"]) == 0
    assert load(run)["step"] == 2


def torchrun(launch: list[str], args: list[str]) -> subprocess.Popen:
    """``torchrun LAUNCH -m structedit.train ARGS`` in the background (one torch thread per process)."""
    cmd = [sys.executable, "-m", "torch.distributed.run", *launch, "-m", "structedit.train", *args]
    return subprocess.Popen(cmd, cwd=REPO, env=dict(os.environ, OMP_NUM_THREADS="1"), stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True)


def finish(*procs: subprocess.Popen) -> None:
    for proc in procs:
        out = proc.communicate(timeout=240)[0]
        assert proc.returncode == 0, out[-3000:]


STANDALONE = ["--standalone", "--nproc_per_node", "2"]
DDP_RUN = ["--steps", "4", "--seed", "5", "--batch-size", "2", "--accumulate", "2"]  # 8 items a step


@pytest.fixture(scope="module")
def ddp_run(tmp_path_factory) -> tuple[Path, Path]:
    """(data, run) of an uninterrupted 4-step run of the VAE by two processes on one machine."""
    from train_fixtures import _synth

    data = _synth(str(tmp_path_factory.getbasetemp()))
    run = tmp_path_factory.mktemp("ddp") / "run"
    finish(torchrun(STANDALONE, train_args(data, run, *DDP_RUN)))
    return data, run


@pytest.mark.slow
def test_ddp_with_two_processes_matches_one_process_with_twice_the_batch(synth_dir, tmp_path):
    common = ["--variant", "ae", "--steps", "3", "--seed", "5"]  # the AE: no per-process noise
    one, two = tmp_path / "one", tmp_path / "two"
    assert main(train_args(synth_dir, one, *common, "--batch-size", "8")) == 0
    finish(torchrun(STANDALONE, train_args(synth_dir, two, *common, "--batch-size", "2", "--accumulate", "2")))
    a, b = load(one), load(two)
    assert b["world_size"] == 2 and b["step"] == 3 and len(b["rng"]) == 2
    for k in a["model"]:
        assert torch.allclose(a["model"][k], b["model"][k], atol=1e-5, rtol=1e-4), k


@pytest.mark.slow
def test_a_stopped_two_process_run_resumes_exactly(ddp_run, tmp_path):
    """Bitwise: the same processes do the same float operations in the same order (a 2-way gloo
    all-reduce is one commutative addition), and each process resumes its own RNG state."""
    data, full = ddp_run
    part = tmp_path / "part"
    finish(torchrun(STANDALONE, train_args(data, part, *DDP_RUN, "--stop-after", "2")))
    assert load(part)["step"] == 2 and len(load(part)["rng"]) == 2
    finish(torchrun(STANDALONE, ["--out", str(part), "--resume", "--threads", "1"]))
    assert_same_state(load(full), load(part))
    assert load(part)["settings"]["accumulate"] == 2


@pytest.mark.slow
def test_two_nodes_with_a_c10d_rendezvous_match_two_processes_on_one_node(ddp_run, tmp_path):
    """The multi-node form of docs/training.md (with --resume, which starts afresh without a
    checkpoint), both nodes on localhost, one process each."""
    data, one_node = ddp_run
    two_nodes = tmp_path / "two_nodes"
    with socket.socket() as s:
        s.bind(("localhost", 0))
        port = s.getsockname()[1]
    launch = ["--nnodes", "2", "--nproc_per_node", "1", "--rdzv_backend", "c10d",
              "--rdzv_endpoint", f"localhost:{port}", "--rdzv_id", "test-job"]
    nodes = [torchrun(launch, train_args(data, two_nodes, *DDP_RUN, "--resume")) for _ in range(2)]  # restartable
    finish(*nodes)
    assert load(two_nodes)["world_size"] == 2
    assert_same_state(load(one_node), load(two_nodes))
