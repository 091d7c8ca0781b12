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
    """A one-line description of this machine."""
    cpu = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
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
