"""Training throughput of StructEdit: the batched path against the per-pair node-by-node path.

Both paths run the same model (default config: 256-d, VAE) on the same synthetic pairs (a source
and another variant of the same source, as in training), forward + backward + Adam step, on 2
threads; warm-up steps are not timed. Beside them:
- the compute ceiling of this CPU: the matrix-product FLOPs of one training sample
  (``torch.utils.flop_counter``) against a large fp32 matrix product's rate here, per thread;
  and where the batched step's time goes (the torch profiler's top operators);
- with ``--data`` (a ``structedit synth`` folder), the whole ``structedit train`` loop on it in a
  subprocess (data loading, pairing, collation, logging and checkpoints included): one process on
  ``--threads`` threads, one process with a DataLoader worker, and two processes of one thread each
  (``torchrun --standalone --nproc_per_node 2``, gloo; each its own batch of ``--batch``). Its rate is
  the median of the log's samples/s lines after the first.
Prints markdown tables, appends them to benchmarks/RESULTS.md and ends with ``speedup: <x>``.

    python benchmarks/train_throughput.py [--batch 32] [--steps 10] [--reference-steps 2] [--data DIR] [--no-save]
"""
from __future__ import annotations

import argparse
import os
import re
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

# OpenMP threads that sleep instead of spinning while they wait: on a shared, oversubscribed CPU
# spinning threads stall each other (10x slower steps); set before torch starts OpenMP.
os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")

import numpy as np  # noqa: E402
import torch  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))
from results import append_result  # noqa: E402

from structedit.delta import compute_delta  # noqa: E402
from structedit.model_structedit import StructEdit, StructEditConfig  # noqa: E402
from structedit.synthetic import KINDS, NUM_VARIANTS, build_shape, sample_params  # noqa: E402


def make_pairs(n: int, seed: int) -> list:
    """n (source, delta) pairs: two variants of one random source of a random kind."""
    rng = np.random.default_rng(seed)
    pairs = []
    for _ in range(n):
        kind, params = KINDS[rng.integers(len(KINDS))], sample_params(rng)
        a, b = (build_shape(kind, params, int(v)) for v in rng.integers(NUM_VARIANTS, size=2))
        pairs.append((a, compute_delta(a, b)))
    return pairs


def samples_per_second(optimizer: torch.optim.Optimizer, batches: list, loss_fn,
                       warmup: int) -> tuple[float, float]:
    """Train on ``batches`` (the first ``warmup`` untimed) -> samples per wall-clock second and
    per CPU second (all threads) of the rest."""
    samples, wall, cpu = 0, 0.0, 0.0
    for i, (size, batch) in enumerate(batches):
        start, start_cpu = time.perf_counter(), time.process_time()
        optimizer.zero_grad(set_to_none=True)
        loss_fn(batch)["total"].backward()
        optimizer.step()
        if i >= warmup:
            wall += time.perf_counter() - start
            cpu += time.process_time() - start_cpu
            samples += size
    return samples / wall, samples / cpu


def matmul_gflops(threads: int, size: int = 1024, repeats: int = 10) -> float:
    """fp32 GFLOP/s of a (size x size) @ (size x size) product on ``threads`` threads (best of ``repeats``)."""
    torch.set_num_threads(threads)
    a, b = torch.randn(size, size), torch.randn(size, size)
    a @ b
    best = float("inf")
    for _ in range(repeats):
        start = time.perf_counter()
        a @ b
        best = min(best, time.perf_counter() - start)
    return 2 * size ** 3 / best / 1e9


def training_gflop_per_sample(model: StructEdit, batch) -> float:
    """Matrix-product GFLOP of forward + backward per sample of one collated batch (size, PairBatch)."""
    from torch.utils.flop_counter import FlopCounterMode

    size, packed = batch
    with FlopCounterMode(display=False) as counter:
        model.loss(packed)["total"].backward()
    model.zero_grad(set_to_none=True)
    return counter.get_total_flops() / size / 1e9


def operator_profile(model: StructEdit, optimizer: torch.optim.Optimizer, batches: list, top: int = 8) -> list[str]:
    """Markdown rows: the ``top`` operators by self CPU time over training steps on ``batches``."""
    from torch.profiler import profile

    with profile() as prof:
        for _, batch in batches:
            optimizer.zero_grad(set_to_none=True)
            model.loss(batch)["total"].backward()
            optimizer.step()
    events = sorted(prof.key_averages(), key=lambda e: -e.self_cpu_time_total)
    total = sum(e.self_cpu_time_total for e in events)
    return [f"| {e.key} | {100 * e.self_cpu_time_total / total:.1f}% | {e.count} |" for e in events[:top]]


def train_command_rate(launch: list[str], data: str, batch: int, steps: int, threads: int, workers: int) -> float:
    """Median samples/s of the log lines after the first of a fresh ``structedit train`` run."""
    with tempfile.TemporaryDirectory() as run:
        log_every = max(1, steps // 6)
        subprocess.run([*launch, "--data", data, "--out", run, "--steps", str(steps), "--batch-size", str(batch),
                        "--threads", str(threads), "--workers", str(workers), "--log-every", str(log_every),
                        "--checkpoint-every", str(steps), "--seed", "0"],
                       check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        rates = [float(r) for r in re.findall(r"samples/s ([0-9.]+)", (Path(run) / "log.txt").read_text())]
    return statistics.median(rates[1:])


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--batch", type=int, default=32)
    parser.add_argument("--steps", type=int, default=10, help="timed steps of the batched path")
    parser.add_argument("--reference-steps", type=int, default=2, help="timed steps of the node-by-node path")
    parser.add_argument("--warmup", type=int, default=2)
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--data", help="a `structedit synth` folder: also time the whole `structedit train` loop on it")
    parser.add_argument("--train-steps", type=int, default=60, help="steps of each `structedit train` run")
    parser.add_argument("--no-save", action="store_true", help="print the table only, do not append it")
    args = parser.parse_args(argv)
    torch.set_num_threads(args.threads)
    torch.manual_seed(args.seed)

    config = StructEditConfig()
    model = StructEdit(config).train()
    optimizer = torch.optim.Adam(model.parameters(), lr=config.learning_rate, weight_decay=config.weight_decay,
                                 fused=True)
    num_batches = args.warmup + max(args.steps, args.reference_steps)
    pair_batches = [make_pairs(args.batch, args.seed + i) for i in range(num_batches)]
    nodes = np.mean([sum(s.num_nodes() for s, _ in b) / len(b) for b in pair_batches])
    leaves = np.mean([len(s.leaves()) for b in pair_batches for s, _ in b])

    # collation is the data loader's job (it runs in its workers), so it is not timed
    batched = [(len(b), StructEdit.collate(b)) for b in pair_batches[:args.warmup + args.steps]]
    load_before = os.getloadavg()[0]
    fast, fast_cpu = samples_per_second(optimizer, batched, model.loss, args.warmup)
    reference = [(len(b), b) for b in pair_batches[:args.warmup + args.reference_steps]]
    slow, slow_cpu = samples_per_second(optimizer, reference, model.loss_reference, args.warmup)
    load_after = os.getloadavg()[0]
    gflop = training_gflop_per_sample(model, batched[-1])
    profile_rows = operator_profile(model, optimizer, batched[args.warmup:args.warmup + 3])
    peak = {t: matmul_gflops(t) for t in (1, args.threads)}
    torch.set_num_threads(args.threads)

    params = sum(p.numel() for p in model.parameters()) / 1e6
    table = "\n".join([
        f"StructEdit default config ({params:.2f}M parameters), batch {args.batch} synthetic pairs "
        f"(mean {nodes:.1f} source nodes, {leaves:.1f} leaves), {args.threads} threads, "
        f"forward + backward + Adam step, {args.warmup} warm-up steps untimed. Machine load average "
        f"{load_before:.1f} before, {load_after:.1f} after (shared machine: wall-clock numbers drop "
        f"with the load; samples per CPU second much less).",
        "",
        "| path | timed steps | samples/s (wall clock) | samples per CPU second |",
        "|---|---|---|---|",
        f"| batched (packed trees, level by level) | {args.steps} | {fast:.1f} | {fast_cpu:.1f} |",
        f"| per pair, node by node (reference) | {args.reference_steps} | {slow:.2f} | {slow_cpu:.2f} |",
        "",
        f"speedup: {fast / slow:.1f}x wall clock, {fast_cpu / slow_cpu:.1f}x CPU time",
        "",
        f"Compute ceiling: one training sample costs {gflop:.3f} GFLOP of matrix products (forward + backward, "
        f"this batch); a 1024^3 fp32 product runs at {peak[1]:.1f} GFLOP/s on 1 thread and {peak[args.threads]:.1f} "
        f"on {args.threads} here, so matrix products alone cap the batched path at "
        f"{peak[args.threads] / gflop:.0f} samples/s ({peak[args.threads] / gflop / slow:.0f}x the per-pair path); "
        f"it reaches {fast / (peak[args.threads] / gflop):.0%} of that.",
        "",
        f"Where the batched step's time goes (torch profiler, 3 steps, {args.threads} threads, self CPU time):",
        "",
        "| operator | share | calls |",
        "|---|---|---|",
        *profile_rows,
    ])
    if args.data:
        train = [str(Path(sys.executable).with_name("structedit")), "train"]
        torchrun = [str(Path(sys.executable).with_name("torchrun")), "--standalone", "--nproc_per_node", "2",
                    "-m", "structedit.train"]
        runs = [("1 process", train, args.threads, 0, 1), ("1 process, 1 DataLoader worker", train, args.threads, 1, 1),
                ("2 processes x 1 thread (torchrun, gloo)", torchrun, 1, 0, 2)]
        rows = []
        for name, launch, threads, workers, procs in runs:
            rate = train_command_rate(launch, args.data, args.batch, args.train_steps, threads, workers)
            rows.append(f"| {name} | {threads} | {procs * args.batch} | {rate:.1f} | {rate / slow:.1f}x |")
        table += "\n".join([
            "", "",
            f"The whole `structedit train` loop on `{args.data}` ({args.train_steps} steps, default StructEdit VAE, "
            "synthetic-block pairs, rate: the median of the log's samples/s lines after the first):", "",
            "| run | threads per process | samples per step | samples/s | against the per-pair path |",
            "|---|---|---|---|---|", *rows])
    if args.no_save:
        print(table)
    else:
        append_result("StructEdit training throughput", None, table)
    print(f"speedup: {fast / slow:.1f}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
