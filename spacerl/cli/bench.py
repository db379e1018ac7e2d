"""``spacerl bench``: seconds per policy update, split into sampling and update."""

from __future__ import annotations

from spacerl.algorithms import ALGORITHM_NAMES as ALGORITHMS
from spacerl.algorithms import NEEDS_BASELINE
from spacerl.cli_args import check_output, positive_int


def add_parser(sub) -> None:
    p = sub.add_parser("bench", help="seconds per policy update, split into sampling and update")
    p.add_argument("--task", default="PointCircle", help="the task (default PointCircle)")
    p.add_argument("--algo", default="space", choices=ALGORITHMS, metavar="ALGO",
                   help="the algorithm (default space)")
    p.add_argument("--batch-size", type=positive_int, default=50_000, help="samples per update (default 50,000)")
    p.add_argument("--updates", type=positive_int, default=5,
                   help="updates to run; the first is left out of the means (default 5)")
    p.add_argument("--baseline",
                   help="baseline of the algorithms that need one (default: the task's figure baseline, "
                        "builtin:cost, or builtin:demo on CarRacing)")
    p.add_argument("--out", help="append the result as a markdown table row to this file (a new file gets the "
                                 "table's header)")


def run(args) -> int:
    from spacerl.bench import run_benchmark

    if args.out:
        check_output(args.out, "benchmark table", is_dir=False)
    baseline = args.baseline
    if baseline is None and args.algo in NEEDS_BASELINE:
        from spacerl.tasks import get_task

        baseline = get_task(args.task).figure_baseline  # builtin:cost, builtin:demo on CarRacing
    run_benchmark(args.task, args.algo, args.batch_size, args.updates, baseline, args.out)
    return 0
