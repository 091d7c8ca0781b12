"""The paper's Tables 1-3 on the synthetic test split for the bundled weights, appended to RESULTS.md.

    python benchmarks/evaluate_synthetic.py --data /work/data/synth --tasks transfer generate recon \\
        --limit transfer=200 generate=3 recon=20 [--out benchmarks/eval] [-- extra evaluate options]

Each task runs ``structedit evaluate --task T --json OUT/T.json --data DIR --limit N ...`` (the
command recorded in RESULTS.md) and its markdown tables are appended there.
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from results import append_result  # noqa: E402

TITLES = {"recon": "Synthetic edit reconstruction (Table 1)", "generate": "Synthetic edit generation (Table 2)",
          "transfer": "Synthetic edit transfer (Table 3)"}


def main(argv: list[str]) -> int:
    extra = argv[argv.index("--") + 1:] if "--" in argv else []
    argv = argv[: argv.index("--")] if "--" in argv else argv
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--data", required=True)
    p.add_argument("--tasks", nargs="+", default=["transfer", "generate", "recon"], choices=list(TITLES))
    p.add_argument("--limit", nargs="*", default=[], metavar="TASK=N")
    p.add_argument("--out", default=str(Path(__file__).with_name("eval")))
    args = p.parse_args(argv)
    limits = dict(item.split("=", 1) for item in args.limit)

    from structedit.atomic import atomic_write_text
    from structedit.evaluate import build_parser, run

    Path(args.out).mkdir(parents=True, exist_ok=True)
    for task in args.tasks:
        cmd = ["--task", task, "--data", args.data, "--json", str(Path(args.out) / f"{task}.json")]
        if task in limits:
            cmd += ["--limit", limits[task]]
        cmd += extra
        results, markdown = run(build_parser().parse_args(cmd))
        atomic_write_text(Path(args.out) / f"{task}.json", json.dumps(results, indent=2) + "\n")
        append_result(TITLES[task], "structedit evaluate " + " ".join(cmd), markdown)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
