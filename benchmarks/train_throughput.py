"""Training throughput of StructEdit: the batched path against the per-pair node-by-node path.

Both paths run the same model (default config: 256-d, VAE) on the same synthetic pairs (a source
and another variant of the same source, as in training), forward + backward + Adam step, on 2
threads; warm-up steps are not timed. Prints a markdown table, appends it to benchmarks/RESULTS.md
and ends with ``speedup: <x>``.

    python benchmarks/train_throughput.py [--batch 32] [--steps 10] [--reference-steps 2] [--no-save]
"""
from __future__ import annotations

import argparse
import os
import sys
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


def samples_per_second(model: StructEdit, optimizer: torch.optim.Optimizer, batches: list, loss_fn,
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


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--batch", type=int, default=32)
    parser.add_argument("--steps", type=int, default=10, help="timed steps of the batched path")
    parser.add_argument("--reference-steps", type=int, default=2, help="timed steps of the node-by-node path")
    parser.add_argument("--warmup", type=int, default=2)
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--seed", type=int, default=0)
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
    fast, fast_cpu = samples_per_second(model, optimizer, batched, model.loss, args.warmup)
    reference = [(len(b), b) for b in pair_batches[:args.warmup + args.reference_steps]]
    slow, slow_cpu = samples_per_second(model, optimizer, reference, model.loss_reference, args.warmup)
    load_after = os.getloadavg()[0]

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
    ])
    if args.no_save:
        print(table)
    else:
        append_result("StructEdit training throughput", None, table)
    print(f"speedup: {fast / slow:.1f}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
