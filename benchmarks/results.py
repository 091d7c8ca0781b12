"""Append a benchmark's table to benchmarks/RESULTS.md with the command, the machine and the date;
bootstrap intervals for its cells."""
from __future__ import annotations

import datetime
import os
import platform
import sys
from pathlib import Path

RESULTS = Path(__file__).with_name("RESULTS.md")


def machine() -> str:
    """A one-line description of this machine: the CPU's name with its family and model numbers and
    whether it has AVX-512 (a virtual machine's name may be only a brand, "AMD EPYC", that spans
    generations twice as fast as each other)."""
    cpu = platform.processor() or platform.machine()
    try:
        first_cpu = Path("/proc/cpuinfo").read_text().split("\n\n")[0]
    except OSError:
        first_cpu = ""
    fields = {k.strip(): v.strip() for k, v in (line.split(":", 1) for line in first_cpu.splitlines() if ":" in line)}
    cpu = fields.get("model name", cpu)
    if "cpu family" in fields:
        avx512 = "AVX-512" if "avx512f" in fields.get("flags", "").split() else "no AVX-512"
        cpu += f", family {fields['cpu family']} model {fields.get('model', '?')}, {avx512}"
    import torch

    return f"{os.cpu_count()} CPU cores ({cpu}), Python {platform.python_version()}, torch {torch.__version__}"


def append_result(title: str, command: str | None, table: str) -> None:
    """Append ``## title`` with the command, machine, date and the markdown table."""
    command = command or "python " + " ".join(sys.argv)
    date = datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
    section = f"\n## {title}\n\n- command: `{command}`\n- machine: {machine()}\n- date: {date}\n\n{table.strip()}\n"
    if not RESULTS.exists():
        RESULTS.write_text("# Benchmark and evaluation results\n\nEach section is appended by the script named in its command.\n")
    with RESULTS.open("a") as f:
        f.write(section)
    print(section)


def interval(values, seed: int = 0, digits: int = 2) -> str:
    """values: (n,) per-item numbers -> "mean [lo, hi]", a bootstrap 95% interval of the mean."""
    import numpy as np

    values = np.asarray(values, dtype=float)
    rng = np.random.default_rng(seed)
    means = values[rng.integers(len(values), size=(1000, len(values)))].mean(axis=1)
    lo, hi = np.quantile(means, [0.025, 0.975])
    return f"{values.mean():.{digits}f} [{lo:.{digits}f}, {hi:.{digits}f}]"
