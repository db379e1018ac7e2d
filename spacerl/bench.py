"""The benchmark: seconds per policy update, split into sampling and the update itself.

Runs a few updates of a real training run (in a temporary directory) and reports the mean
over the updates after the first (which pays one-time costs). ``spacerl bench --out FILE``
appends a markdown row with the command and the machine, for docs/benchmarks.md.
"""

from __future__ import annotations

import os
import platform
import statistics
import tempfile
import time

import torch


def machine() -> str:
    cpu = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    cpu = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    return f"{cpu}, {os.cpu_count()} cores, torch {torch.__version__}"


#: The header of the markdown table that ``--out`` appends rows to (written to a new or empty file).
TABLE_HEADER = ("| task | algo | samples per update | sampling s | update s | total s | machine |\n"
                "|---|---|---:|---:|---:|---:|---|\n")


def run_benchmark(task: str, algo: str, batch_size: int, updates: int, baseline: str | None, out: str | None) -> dict:
    from spacerl.algorithms import get_algorithm
    from spacerl.api import train

    if not get_algorithm(algo).needs_baseline and baseline == "builtin:cost":
        baseline = None
    with tempfile.TemporaryDirectory() as tmp:
        start = time.perf_counter()
        result = train(task, algo=algo, baseline=baseline, run_dir=os.path.join(tmp, "run"), updates=updates,
                       batch_size=batch_size, progress=False)
        wall = time.perf_counter() - start
    rows = result.rows[1:] if len(result.rows) > 1 else result.rows
    res = {
        "task": task, "algo": algo, "batch_size": batch_size, "updates_timed": len(rows),
        "sample_seconds": statistics.mean(r["sample_seconds"] for r in rows),
        "train_seconds": statistics.mean(r["train_seconds"] for r in rows),
        "update_seconds": statistics.mean(r["update_seconds"] for r in rows),
        "samples": result.rows[-1]["env_steps"] // len(result.rows), "wall_seconds": wall, "machine": machine(),
    }
    line = (f"| {task} | {algo} | {res['samples']:,} | {res['sample_seconds']:.2f} | {res['train_seconds']:.2f} | "
            f"{res['update_seconds']:.2f} | {res['machine']} |")
    print(f"{task} {algo}: {res['update_seconds']:.2f} s per update (sampling {res['sample_seconds']:.2f} s, "
          f"update {res['train_seconds']:.2f} s) at {res['samples']:,} samples, mean of {len(rows)} updates")
    print(line)
    if out:
        new = not os.path.exists(out) or os.path.getsize(out) == 0
        with open(out, "a", encoding="utf-8") as f:
            f.write((TABLE_HEADER if new else "") + line + "\n")
    return res
