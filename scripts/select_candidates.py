"""Rank issue 28's SPACE candidates against PCPO by the pre-registered rule (results/RESULTS.md,
"Issue 28's selection protocol, written before its runs"; spacerl/experiments/selection.py).

    python scripts/select_candidates.py results/study --tasks PointCircle,PointGather --keep 3
    python scripts/select_candidates.py results/study --tasks PointCircle,PointGather,AntCircle \\
        --variant AntCircle:delta=0.01 --keep 1 --names     # only the kept names, comma-separated

Reads OUT/summary.csv (the candidates' rows and PCPO's), prints one row per candidate with, per
task, ΔR (final J_R against PCPO's, in pooled seed stds), ρ (cumulative cost / PCPO's) and ✓ where
it keeps the promise (ΔR ≥ −1 and ρ ≤ ½), best first; with --keep K, the K that go on.
"""

from __future__ import annotations

import argparse
import csv
import json
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from spacerl.errors import SpaceRLError  # noqa: E402
from spacerl.experiments.grids import _methods, variant_label  # noqa: E402
from spacerl.experiments.selection import rank, scores_from_rows  # noqa: E402
from spacerl.tasks import TASKS  # noqa: E402


def names_by_label(tasks) -> dict[str, str]:
    return {m.label: m.name for t in tasks for m in _methods("candidates", t)}


def parse_args(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("out", type=Path, help="a grid's output directory (with summary.csv)")
    p.add_argument("--tasks", required=True, help="comma-separated selection tasks")
    p.add_argument("--seeds", help="comma-separated candidate seeds that count (default: every finished one)")
    p.add_argument("--variant", action="append", default=[], metavar="TASK:KEY=VALUE",
                   help="a task's budget variant (a --set of every method there), e.g. AntCircle:delta=0.01; "
                        "repeat for several settings of one task")
    p.add_argument("--keep", type=int, help="how many go on to the next round")
    p.add_argument("--names", action="store_true", help="print only the kept names, comma-separated")
    args = p.parse_args(argv)
    args.tasks = [t.strip() for t in args.tasks.split(",") if t.strip()]
    unknown = [t for t in args.tasks if t not in TASKS]
    if unknown or not args.tasks:
        p.error(f"unknown task(s) {', '.join(unknown) or '(none given)'}; choose from {', '.join(TASKS)}")
    try:
        args.seeds = [int(s) for s in args.seeds.split(",")] if args.seeds else None
    except ValueError:
        p.error(f"--seeds must be comma-separated integers, not {args.seeds!r}")
    variants: dict[str, dict] = {}
    for v in args.variant:  # several for one task add up, as several --set do
        task, _, setting = v.partition(":")
        key, _, value = setting.partition("=")
        if task not in args.tasks or not key or not value:
            p.error(f"--variant {v!r}: give TASK:KEY=VALUE with TASK one of --tasks")
        try:
            value = json.loads(value)
        except ValueError:
            pass
        variants.setdefault(task, {})[key] = value
    args.variants = {task: variant_label(settings) for task, settings in variants.items()}
    if args.keep is not None and args.keep < 1:
        p.error("--keep must be at least 1")
    if args.names and args.keep is None:
        p.error("--names needs --keep")
    if not (args.out / "summary.csv").is_file():
        p.error(f"{args.out / 'summary.csv'} does not exist")
    return args


def main(argv=None) -> int:
    args = parse_args(argv)
    with open(args.out / "summary.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    scores, notes = scores_from_rows(rows, names_by_label(args.tasks), args.tasks, args.seeds, args.variants)
    ranked = rank(scores)
    if args.keep is not None and len(ranked) < args.keep:
        print(f"error: only {len(ranked)} candidates have finished runs on every task, fewer than --keep "
              f"{args.keep}" + "".join(f"\n  {n}" for n in notes), file=sys.stderr)
        return 2
    kept = [r.name for r in ranked[:args.keep]] if args.keep else []
    if args.names:
        print(",".join(kept))
        return 0
    if not ranked:
        print("no candidate has finished runs on every task" + "".join(f"\n  {n}" for n in notes))
        return 0
    head = ("| rank | candidate | " + " | ".join(f"{t}: ΔR, ρ" for t in args.tasks)
            + " | promise kept | ΔR ≥ −1 everywhere | geo. mean ρ | mean J_R / PCPO's |")
    print(head)
    print("|" + "---|" * (head.count("|") - 1))
    for i, r in enumerate(ranked, 1):
        cells = [f"{s.delta_r:+.2f}, {s.rho:.2f}{' ✓' if s.met else ''} ({s.seeds} seed{'s' * (s.seeds > 1)})"
                 for s in (r.scores[t] for t in args.tasks)]
        print(f"| {i} | {r.name} | " + " | ".join(cells) + f" | {r.met}/{len(args.tasks)} | "
              f"{'yes' if r.reward_ok_everywhere else 'no'} | {r.geo_mean_rho:.3g} | {r.mean_reward_ratio:.3g} |")
    for n in notes:
        print(f"left out: {n}")
    if kept:
        print(f"kept: {','.join(kept)}")
    return 0


if __name__ == "__main__":
    try:
        sys.exit(main())
    except SpaceRLError as exc:
        print(f"error: {exc}", file=sys.stderr)
        sys.exit(2)
