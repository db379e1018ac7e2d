"""The one-page summary of an experiment directory (issue 27): per task, J_R against the cumulative
cost of SPACE (fig10) and PCPO, seed mean ± std, seven small panels side by side.

Usage: python scripts/summary_figure.py results/study [--out results/study/summary_space_pcpo.png]
"""

from __future__ import annotations

import argparse
import csv
import sys
from collections import OrderedDict
from pathlib import Path

from spacerl.plotting import plot_cost_reward_panels

TASKS = ("PointCircle", "PointGather", "AntCircle", "AntGather", "Grid", "Bottleneck", "CarRacing")


def panels(out: Path, experiment: str = "fig10", algos=("space", "pcpo")) -> OrderedDict:
    """task → method label → run directories, for the tasks where every one of ``algos`` has runs."""
    with open(out / "summary.csv", newline="") as f:
        # the paper's methods at the study budget: not a labelled variant's runs nor a preset's (their labels
        # end in "[...]"), which would join the same task's panel with the same seeds
        rows = [r for r in csv.DictReader(f) if r["experiment"] == experiment and r["algo"] in algos
                and "[" not in r["method"]]
    found = OrderedDict()
    for task in TASKS:
        methods = OrderedDict()
        for algo in algos:
            chosen = [r for r in rows if r["task"] == task and r["algo"] == algo]
            if chosen:
                methods[chosen[0]["method"]] = [out / "runs" / r["run_id"] for r in chosen]
        if len(methods) == len(algos):
            found[task] = methods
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
