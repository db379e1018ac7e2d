"""``spacerl plot``: learning curves of runs (mean ± std over seeds)."""

from __future__ import annotations

import sys

from spacerl.cli_args import check_output


def add_parser(sub) -> None:
    p = sub.add_parser("plot", help="learning curves of runs (mean ± std over seeds)",
                       description="Runs with the same configuration but for the seed are one curve (the mean "
                                   "± std over the seeds present at each update, n in the legend); which runs "
                                   "were grouped is printed on stderr.")
    p.add_argument("runs", nargs="+", metavar="DIR")
    p.add_argument("--out", required=True, help="figure file (.png, .pdf, .svg)")
    p.add_argument("--title", help="figure title")
    p.add_argument("--vs-cumulative-cost", action="store_true",
                   help="Fig. 10 style: discounted reward against cumulative constraint cost")


def run(args) -> int:
    from spacerl.plotting import plot_learning_curves, plot_reward_vs_cumulative_cost

    check_output(args.out, "figure", is_dir=False)
    fn = plot_reward_vs_cumulative_cost if args.vs_cumulative_cost else plot_learning_curves
    out = fn(args.runs, args.out, title=args.title, report=lambda line: print(line, file=sys.stderr))
    print(f"wrote {out}")
    return 0
