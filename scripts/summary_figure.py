"""The one-page summary of an experiment directory (issue 27): per task, J_R against the cumulative
cost of SPACE (fig10) and PCPO, seed mean ± std, one small panel per task side by side, and one
per labelled variant of a task (``--set``, e.g. ant circle at σ⁰ = 25) after that task's.

Usage: python scripts/summary_figure.py results/study [--out results/study/summary_space_pcpo.png]
"""

from __future__ import annotations

import argparse
import csv
import re
import sys
from collections import OrderedDict
from pathlib import Path

from spacerl.plotting import plot_cost_reward_panels

TASKS = ("PointCircle", "PointGather", "AntCircle", "AntGather", "Grid", "Bottleneck", "CarRacing")


def _variant(method: str) -> str:
    """The labelled variant (``--set``) a method's label ends with, `` [delta=0.01]``, or "";
    a preset's `` [preset NAME]`` is a SPACE beyond the paper, not a budget variant (None)."""
    found = re.search(r" \[[^\]]*\]$", method)
    if found is None:
        return ""
    return None if found.group(0).startswith(" [preset ") else found.group(0)


def panels(out: Path, experiment: str = "fig10", algos=("space", "pcpo")) -> OrderedDict:
    """panel → method label → run directories, for each task (and each labelled variant of a task, a
    panel of its own after the task's, "AntCircle [init_log_std=3.2189]") where every one of ``algos``
    has runs. A variant's runs have the same seeds as Table 1's and are never drawn in the same panel;
    a preset's runs (issue 28's SPACE beyond the paper) are not drawn."""
    with open(out / "summary.csv", newline="") as f:
        rows = [r for r in csv.DictReader(f) if r["experiment"] == experiment and r["algo"] in algos
                and _variant(r["method"]) is not None]
    variants = {task: sorted({_variant(r["method"]) for r in rows if r["task"] == task} - {""}) for task in TASKS}
    found = OrderedDict()
    for task in TASKS:
        for variant in ["", *variants[task]]:
            methods = OrderedDict()
            for algo in algos:
                chosen = [r for r in rows if r["task"] == task and r["algo"] == algo and _variant(r["method"]) == variant]
                if chosen:
                    label = chosen[0]["method"]
                    methods[label[:len(label) - len(variant)]] = [out / "runs" / r["run_id"] for r in chosen]
            if len(methods) == len(algos):
                found[task + variant] = methods
    return found


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("out", type=Path, help="an experiment directory (its summary.csv and runs/)")
    p.add_argument("--out", dest="figure", type=Path, help="the figure (default OUT/summary_space_pcpo.png)")
    args = p.parse_args(argv)
    if not (args.out / "summary.csv").is_file():
        print(f"error: {args.out} has no summary.csv (run an experiment into it first)", file=sys.stderr)
        return 2
    found = panels(args.out)
    if not found:
        print(f"error: {args.out} has no task with both SPACE and PCPO runs of fig10", file=sys.stderr)
        return 2
    figure = args.figure or args.out / "summary_space_pcpo.png"
    plot_cost_reward_panels(found, figure, title=f"SPACE against PCPO: J_R against cumulative cost ({args.out})")
    print(f"wrote {figure} ({', '.join(found)})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
