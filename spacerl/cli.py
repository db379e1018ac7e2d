"""The ``spacerl`` command line: train, resume, baselines, plot, eval, bench, experiment.

User mistakes (unknown names, bad numbers, missing or corrupt files, mismatched shapes) are
reported as one ``error: ...`` line with exit status 2, never a traceback.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
from pathlib import Path

from spacerl.config import ALGORITHMS
from spacerl.errors import SpaceRLError


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # one line, exit 2
        self.exit(2, f"error: {message} (see '{self.prog} --help')\n")


def _positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {text!r}")
    return value


def _int(text: str) -> int:
    try:
        return int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer, got {text!r}") from None


def _seed(text: str) -> int:
    value = _int(text)
    if not 0 <= value < 2**63:
        raise argparse.ArgumentTypeError(f"expected a seed from 0 to 2**63 - 1, got {text!r}")
    return value


def _number(text: str, non_negative=False) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not math.isfinite(value) or (non_negative and value < 0):
        raise argparse.ArgumentTypeError(f"expected a {'non-negative ' if non_negative else ''}finite number, got {text!r}")
    return value


def _non_negative(text: str) -> float:
    return _number(text, non_negative=True)


def _setting(text: str):
    """``key=value`` for ``--set``; the value is read as JSON when it parses, else as a string."""
    import json

    if "=" not in text:
        raise argparse.ArgumentTypeError(f"expected key=value, got {text!r}")
    key, raw = text.split("=", 1)
    try:
        value = json.loads(raw)
    except json.JSONDecodeError:
        value = raw
    return key.strip().replace("-", "_"), value


def _add_training_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("--task", help="PointCircle, PointGather, or a Gymnasium id reporting info['cost']")
    p.add_argument("--algo", choices=ALGORITHMS, help="the algorithm (default: space)")
    p.add_argument("--baseline", action="append", metavar="B",
                   help="builtin:cost|reward|near, a policy file, a run directory, or none; "
                        "repeat (or separate by commas) for several baselines: the nearest is used")
    p.add_argument("--updates", type=_positive_int, help="policy updates in all (default: Table 1)")
    p.add_argument("--batch-size", type=_positive_int, help="samples per update (default: Table 1)")
    p.add_argument("--seed", type=_seed, help="random seed (default 0); the same seed on the same machine gives the same run")
    p.add_argument("--projection", choices=("kl", "l2"), help="KL or 2-norm projections (default: Table 1)")
    p.add_argument("--order", choices=("paper", "sequential", "alternating"),
                   help="SPACE's projection order: Eq. 10 (paper), exact chain, or Theorem 5.1's")
    p.add_argument("--fixed-hd", action="store_true", default=None, help="keep h_D at h_D^0 (ablation)")
    p.add_argument("--hd0", type=_non_negative, help="initial divergence threshold h_D^0 (default: Table 1)")
    p.add_argument("--h-c", type=_number, help="constraint threshold h_C (default: Table 1)")
    p.add_argument("--num-envs", type=_positive_int, help="environment copies stepped together")
    p.add_argument("--set", type=_setting, action="append", metavar="KEY=VALUE",
                   help="any other setting of spacerl.config.TrainConfig, e.g. --set delta=2e-4")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="spacerl", description="SPACE and the safe-RL algorithms it is compared with.")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)

    p = sub.add_parser("train", help="train a policy (or resume a run)")
    _add_training_options(p)
    p.add_argument("--out", help="run directory to create")
    p.add_argument("--resume", metavar="DIR", help="continue the run in DIR up to --updates updates in all")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")

    p = sub.add_parser("baseline", help="make baseline policies")
    bsub = p.add_subparsers(dest="baseline_command", required=True, parser_class=_Parser)
    b = bsub.add_parser("train", help="train a cost, reward or near baseline (SPEC §4)")
    b.add_argument("--task", required=True)
    b.add_argument("--kind", required=True, choices=("cost", "reward", "near"))
    b.add_argument("--updates", type=_positive_int, required=True)
    b.add_argument("--batch-size", type=_positive_int, required=True)
    b.add_argument("--seed", type=_seed, default=0)
    b.add_argument("--out", required=True, help="policy file to write (.safetensors)")
    b.add_argument("--eval-episodes", type=_positive_int, default=1000)
    b.add_argument("--run-dir", help="keep the training run here (default: a temporary directory)")
    b.add_argument("--no-progress", action="store_true")
    b = bsub.add_parser("info", help="show what a policy file says about itself")
    b.add_argument("path")

    p = sub.add_parser("plot", help="learning curves of runs (mean ± std over seeds)")
    p.add_argument("runs", nargs="+", metavar="DIR")
    p.add_argument("--out", required=True, help="figure file (.png, .pdf, .svg)")
    p.add_argument("--title")
    p.add_argument("--vs-cumulative-cost", action="store_true",
                   help="Fig. 10 style: discounted reward against cumulative constraint cost")

    p = sub.add_parser("eval", help="return and cost of a saved policy")
    p.add_argument("run", metavar="DIR_OR_FILE")
    p.add_argument("--episodes", type=_positive_int, default=100)
    p.add_argument("--task", help="needed when evaluating a bare policy file that does not name its task")
    p.add_argument("--seed", type=_seed, default=0)
    p.add_argument("--deterministic", action="store_true", help="take the mean action")
    p.add_argument("--video", metavar="FILE", help="also render one episode (.gif, or .mp4 with imageio)")

    p = sub.add_parser("bench", help="seconds per policy update, split into sampling and update")
    p.add_argument("--task", default="PointCircle")
    p.add_argument("--algo", default="space", choices=ALGORITHMS)
    p.add_argument("--batch-size", type=_positive_int, default=50_000)
    p.add_argument("--updates", type=_positive_int, default=5)
    p.add_argument("--baseline", default="builtin:cost")
    p.add_argument("--out", help="append the result as a markdown table row to this file")

    from spacerl.experiments.cli import add_experiment_parser

    add_experiment_parser(sub)
    return parser


# --- commands ----------------------------------------------------------------------------------


def _baselines(values) -> list[str] | None:
    if values is None:
        return None
    out = [v.strip() for item in values for v in item.split(",") if v.strip()]
    if out == ["none"]:
        return []
    return out


def _print_summary(rows, run_dir) -> None:
    if not rows:
        print(f"nothing to do: {run_dir} already has that many updates")
        return
    last = rows[-1]
    secs = sum(r["update_seconds"] for r in rows) / len(rows)
    print(f"run {run_dir}: update {last['update']}, {last['env_steps']:,} samples | "
          f"J_R {last['return_discounted']:.4g} (return {last['return']:.4g}) | J_C {last['cost']:.4g} | "
          f"J_D {last['divergence']:.4g} | h_D {last['h_d']:.4g} | cumulative cost {last['cumulative_cost']:.4g} | "
          f"{secs:.2f} s/update")


#: train() arguments that --set must not shadow, with the option to use instead.
RESERVED_SETTINGS = {"task": "--task", "algo": "--algo", "baseline": "--baseline", "updates": "--updates",
                     "env": "--task", "run_dir": "--out", "resume": "--resume", "progress": "--no-progress",
                     "on_update": None}


def _check_output(path, what: str, is_dir: bool) -> None:
    """Fail before any work when an output path cannot be written."""
    p = Path(path)
    if is_dir and p.exists() and not p.is_dir():
        raise SpaceRLError(f"{what} {p} exists and is not a directory")
    if not is_dir and p.is_dir():
        raise SpaceRLError(f"{what} {p} is a directory")
    parent = p if is_dir else p.parent
    while not parent.exists():
        parent = parent.parent
    if not parent.is_dir() or not os.access(parent, os.W_OK):
        raise SpaceRLError(f"cannot write {what} {p}: {parent} is not a writable directory")


def cmd_train(args) -> int:
    from spacerl.api import train

    settings = dict(args.set or [])
    for key in settings:
        if key in RESERVED_SETTINGS:
            use = RESERVED_SETTINGS[key]
            raise SpaceRLError(f"--set {key}=... is not a setting" + (f"; use {use}" if use else ""))
    if args.resume:
        given = [name for name in ("task", "algo", "baseline", "batch_size", "seed", "projection", "order",
                                   "fixed_hd", "hd0", "h_c", "num_envs", "out") if getattr(args, name) is not None]
        if given or settings:
            raise SpaceRLError(f"--resume continues a run with its own configuration; only --updates may be given "
                               f"(got --{given[0].replace('_', '-') if given else 'set'})")
        result = train(run_dir=args.resume, resume=True, updates=args.updates, progress=not args.no_progress)
        _print_summary(result.rows, result.run_dir)
        return 0
    if not args.out:
        raise SpaceRLError("train needs --out DIR (or --resume DIR)")
    _check_output(args.out, "run directory", is_dir=True)
    for name, key in (("batch_size", "batch_size"), ("seed", "seed"), ("projection", "projection"),
                      ("order", "space_order"), ("hd0", "hd0"), ("h_c", "h_c"), ("num_envs", "num_envs")):
        if getattr(args, name) is not None:
            settings[key] = getattr(args, name)
    if args.fixed_hd:
        settings["dynamic_hd"] = False
    baseline = _baselines(args.baseline)
    result = train(args.task or "PointCircle", algo=args.algo or "space", baseline=baseline, run_dir=args.out,
                   updates=args.updates, progress=not args.no_progress, **settings)
    _print_summary(result.rows, result.run_dir)
    return 0


def cmd_baseline(args) -> int:
    if args.baseline_command == "info":
        from spacerl.checkpoint import load_policy

        policy, info = load_policy(args.path)
        print(f"{args.path}: {policy.spec}")
        for k, v in sorted(info.items()):
            print(f"  {k}: {v}")
        return 0
    from spacerl.baseline_training import train_baseline

    _check_output(args.out, "baseline file", is_dir=False)
    if args.run_dir:
        _check_output(args.run_dir, "run directory", is_dir=True)

    info = train_baseline(args.task, args.kind, args.updates, args.batch_size, args.out, seed=args.seed,
                          eval_episodes=args.eval_episodes, progress=not args.no_progress,
                          run_dir=args.run_dir)
    print(f"wrote {args.out}: {info['kind']} baseline for {info['task']}, J_R {info['J_R']:.4g} ± {info['J_R_std']:.3g}, "
          f"J_C {info['J_C']:.4g} ± {info['J_C_std']:.3g} over {info['eval_episodes']} episodes (h_C = {info['h_c']})")
    return 0


def cmd_plot(args) -> int:
    from spacerl.plotting import plot_learning_curves, plot_reward_vs_cumulative_cost

    _check_output(args.out, "figure", is_dir=False)
    fn = plot_reward_vs_cumulative_cost if args.vs_cumulative_cost else plot_learning_curves
    out = fn(args.runs, args.out, title=args.title)
    print(f"wrote {out}")
    return 0


def cmd_eval(args) -> int:
    from spacerl.config import TABLE1
    from spacerl.evaluate import evaluate, load_run_policy, record_video

    if args.video:
        _check_output(args.video, "video", is_dir=False)
    policy, info, task = load_run_policy(args.run)
    task = args.task or task
    if not task or task == "custom":
        raise SpaceRLError(f"{args.run} does not say which task it was trained on: pass --task")
    from spacerl.baselines import PolicyBaseline
    from spacerl.tasks import make_vec_env, task_name

    probe = make_vec_env(task, 1)
    PolicyBaseline(policy, str(args.run)).check_spaces(probe.observation_space, probe.action_space)
    probe.close()
    preset = TABLE1.get(task_name(task))
    res = evaluate(policy, task, args.episodes, seed=args.seed, gamma=preset.gamma if preset else 1.0,
                   deterministic=args.deterministic).summary()
    print(f"{args.run} on {task}, {res['episodes']} episodes{' (mean action)' if args.deterministic else ''}: "
          f"return {res['return'][0]:.4g} ± {res['return'][1]:.3g} | discounted {res['return_discounted'][0]:.4g} | "
          f"cost {res['cost'][0]:.4g} ± {res['cost'][1]:.3g} | length {res['length'][0]:.4g}")
    if args.video:
        n = record_video(policy, task, args.video, seed=args.seed, deterministic=args.deterministic)
        print(f"wrote {args.video} ({n} frames)")
    return 0


def cmd_bench(args) -> int:
    from spacerl.bench import run_benchmark

    run_benchmark(args.task, args.algo, args.batch_size, args.updates, args.baseline, args.out)
    return 0


COMMANDS = {"train": cmd_train, "baseline": cmd_baseline, "plot": cmd_plot, "eval": cmd_eval, "bench": cmd_bench}


def main(argv=None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        if args.command == "experiment":
            from spacerl.experiments.cli import cmd_experiment

            return cmd_experiment(args)
        return COMMANDS[args.command](args)
    except SpaceRLError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("interrupted: the last checkpoint is kept; continue with 'spacerl train --resume DIR'", file=sys.stderr)
        return 130
    except OSError as exc:  # unwritable paths, full disks, files in the way
        print(f"error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
