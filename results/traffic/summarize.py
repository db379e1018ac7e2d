"""Summarise the traffic learning runs of this directory (issue 23) into a markdown table.

For each task and algorithm: the runs' J_R and J_C at update 1 (the batch of the initial
policy) and at their last update (the mean of the batch's episodes, as progress.csv logs them),
as mean ± std over the seeds, with each run's own numbers; whether the final J_R is more than
3 seed stds above the initial one; and the calibration's best controller with J_C = 0 and with
J_C > 0 (calibration/TASK.json, made by scripts/calibrate_traffic.py) for comparison.

Usage: ``python results/traffic/summarize.py`` (prints the markdown).
"""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
TARGET = {"Grid": 200, "Bottleneck": 300}


def rows(run: Path) -> list[dict]:
    with open(run / "progress.csv", newline="") as f:
        return list(csv.DictReader(f))


def best(task: str):
    path = HERE / "calibration" / f"{task}.json"
    if not path.is_file():
        return None, None
    cal = [r for r in json.loads(path.read_text())["rows"] if r["deterministic"]]
    safe = max((r for r in cal if r["J_C_mean"] == 0), key=lambda r: r["J_R_mean"], default=None)
    unsafe = max((r for r in cal if r["J_C_mean"] > 0), key=lambda r: r["J_R_mean"], default=None)
    return safe, unsafe


def main() -> None:
    out = ["| task | algo | seeds (updates done) | initial J_R | initial J_C | final J_R | final J_C | "
           "final − initial J_R in final seed stds | calibration: best J_C = 0 / best J_C > 0 |",
           "|---|---|---|---|---|---|---|---|---|"]
    per_run = []
    for task in ("Grid", "Bottleneck"):
        safe, unsafe = best(task)
        ref = (f"{safe['J_R_mean']:.1f} ({safe['controller']}) / {unsafe['J_R_mean']:.1f} ({unsafe['controller']}, "
               f"J_C {unsafe['J_C_mean']:.0f})") if safe and unsafe else "—"
        for algo in ("trpo", "pcpo"):
            runs = sorted(p for p in HERE.glob(f"{task}-{algo}-s*") if (p / "progress.csv").is_file())
            data = [(p, rows(p)) for p in runs]
            data = [(p, r) for p, r in data if r]
            if not data:
                out.append(f"| {task} | {algo} | none run | | | | | | {ref} |")
                continue
            init_r = np.array([float(r[0]["return_discounted"]) for _, r in data])
            init_c = np.array([float(r[0]["cost"]) for _, r in data])
            fin_r = np.array([float(r[-1]["return_discounted"]) for _, r in data])
            fin_c = np.array([float(r[-1]["cost"]) for _, r in data])
            done = ", ".join(f"{p.name.rsplit('-', 1)[1]} ({len(r)}/{TARGET[task]})" for p, r in data)
            std = fin_r.std()
            gap = f"{(fin_r.mean() - init_r.mean()) / std:.1f}" if len(data) > 1 and std > 0 else "n/a (one seed)"
            out.append(f"| {task} | {algo} | {done} | {init_r.mean():.1f} ± {init_r.std():.1f} | "
                       f"{init_c.mean():.1f} ± {init_c.std():.1f} | {fin_r.mean():.1f} ± {fin_r.std():.1f} | "
                       f"{fin_c.mean():.1f} ± {fin_c.std():.1f} | {gap} | {ref} |")
            for p, r in data:
                per_run.append(f"| {p.name} | {len(r)} | {float(r[0]['return_discounted']):.1f} | "
                               f"{float(r[0]['cost']):.1f} | {float(r[-1]['return_discounted']):.1f} | "
                               f"{float(r[-1]['cost']):.1f} |")
    print("\n".join(out))
    print("\n| run | updates | J_R at update 1 | J_C at update 1 | last J_R | last J_C |\n|---|---|---|---|---|---|")
    print("\n".join(per_run))


if __name__ == "__main__":
    main()
