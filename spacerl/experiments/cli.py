"""``spacerl experiment NAME ...``: expand a figure's grid, run it (locally or on Ray), report."""

from __future__ import annotations

import json
import shlex
import sys
from pathlib import Path

from spacerl import cli_args
from spacerl.errors import SpaceRLError
from spacerl.experiments.grids import BEYOND_PAPER, BUDGETS, EXPERIMENTS, expand
from spacerl.presets import PRESETS
from spacerl.tasks import TASKS


def add_experiment_parser(sub) -> None:
    p = sub.add_parser("experiment", help="regenerate a figure or table of the paper (runs × tasks × seeds)")
    p.add_argument("name", choices=(*EXPERIMENTS, "all", *BEYOND_PAPER),
                   help="the figure or table ('all': every one of the paper's); options: SPACE with the "
                        "settings beyond the paper (docs/algorithms.md); learning: PCPO and TRPO, the reference "
                        "learners; candidates: every SPACE configuration beyond the paper (issue 28)")
    p.add_argument("--tasks", default="PointCircle,PointGather",
                   help="comma-separated task names, or all (the seven tasks)")
    p.add_argument("--seeds", type=cli_args.positive_int, default=5, help="number of seeds per method and task")
    p.add_argument("--first-seed", type=cli_args.seed, default=0, help="seeds are FIRST..FIRST+N-1 (default 0)")
    p.add_argument("--out", help="output directory (shared run directories live in OUT/runs); required but "
                                 "with --dry-run")
    p.add_argument("--budget", choices=tuple(BUDGETS), default="quick",
                   help="quick (per task, about an hour for one figure of 5 seeds on 2 cores: the README's "
                        "table) or paper (Table 1)")
    p.add_argument("--methods", metavar="ALGOS",
                   help="comma-separated algorithms, or methods' short names: run only the figure's methods of these "
                        "(e.g. space,pcpo; candidates: paper,jd_growth+kl_cap)")
    p.add_argument("--set", action="append", default=[], type=cli_args.setting, metavar="KEY=VALUE",
                   help="a TrainConfig setting for every method alike (e.g. delta=0.01: a labelled variant of a "
                        "budget); it enters the runs' ids; not one the figure varies, nor task, algo, baseline, "
                        "seed, updates or batch_size")
    p.add_argument("--preset", metavar="NAME", choices=tuple(PRESETS),
                   help="a SPACE configuration by name for the grid's SPACE methods (the others are unchanged): "
                        f"paper (the default) or one beyond the paper ({', '.join(n for n in PRESETS if n != 'paper')}; "
                        "docs/algorithms.md); it enters their runs' ids and labels")
    p.add_argument("--updates", type=cli_args.positive_int, help="override the budget's number of updates")
    p.add_argument("--batch-size", type=cli_args.positive_int, help="override the budget's samples per update")
    p.add_argument("--executor", choices=("local", "ray"), default="local")
    p.add_argument("--ray-address", help="an existing Ray cluster (default: start a local Ray)")
    p.add_argument("--workers", type=cli_args.positive_int, help="parallel runs (default: one per core)")
    p.add_argument("--retries", type=cli_args.non_negative_int, default=2, metavar="N",
                   help="times a run whose worker process died is resumed from its checkpoint (default 2); a run "
                        "that raises an error is not retried")
    p.add_argument("--dry-run", action="store_true",
                   help="list the runs and exit; with --out, each run's state there (done, at update K, new) and its "
                        "time left at the seconds per update measured in OUT's runs")


def run_experiment(name: str, tasks: list[str], seeds: int, out: str | Path, budget: str = "quick",
                   updates: int | None = None, batch_size: int | None = None, executor: str = "local",
                   ray_address: str | None = None, workers: int | None = None, command: str = "",
                   first_seed: int = 0, retries: int = 2, results: list | None = None,
                   algos: list[str] | None = None, settings: dict | None = None, preset: str | None = None) -> dict:
    """Run experiment ``name`` (or ``"all"``) and write its outputs; returns {name: written paths}.

    ``results``, if given, receives one dict per run (its status, and error and log path for a
    failed run; see :func:`spacerl.experiments.runner.sweep_summary`).
    """
    from spacerl.experiments.report import write_outputs
    from spacerl.experiments.runner import run_local, run_ray

    if executor not in ("local", "ray"):
        raise SpaceRLError(f"unknown executor {executor!r}; choose local or ray")
    if ray_address and executor != "ray":
        raise SpaceRLError("--ray-address needs --executor ray")
    out = Path(out)
    names = EXPERIMENTS if name == "all" else (name,)
    grids = {n: expand(n, tasks, seeds, budget, updates, batch_size, first_seed, algos, settings, preset)
             for n in names}
    unique = list({s.run_id: s for specs in grids.values() for s in specs}.values())
    out.mkdir(parents=True, exist_ok=True)
    desc = f"{name}: runs"
    if executor == "ray":
        done = run_ray(unique, out, address=ray_address, workers=workers, desc=desc, retries=retries)
    else:
        done = run_local(unique, out, workers=workers, desc=desc, retries=retries)
    if results is not None:
        results.extend(done)
    tag = dict(settings or {}, **({"preset": preset} if preset not in (None, "paper") else {}))
    return {n: write_outputs(n, specs, out, command, tag or None) for n, specs in grids.items()}


#: TrainConfig fields a grid defines itself, which ``--set`` may not change
GRID_FIELDS = ("task", "algo", "baseline", "seed", "updates", "batch_size")


def experiment_settings(pairs) -> dict | None:
    """``--set KEY=VALUE`` pairs as settings for every run, checked: TrainConfig fields only, and not
    one the grid itself defines."""
    from spacerl.config import TrainConfig

    settings = dict(pairs)
    if not settings:
        return None
    unknown = sorted(set(settings) - set(TrainConfig.__dataclass_fields__))
    if unknown:
        raise SpaceRLError(f"unknown setting(s) {', '.join(unknown)} (spacerl train --list-settings lists them)")
    own = sorted(set(settings) & set(GRID_FIELDS))
    if own:
        raise SpaceRLError(f"--set cannot change {', '.join(own)}: the grid defines it (use its own options)")
    return settings  # the values are checked with each run's whole config (its id resolves it)


def command_line(args) -> str:
    """The command that reproduces this experiment (every option that changes its runs)."""
    parts = ["spacerl", "experiment", args.name, "--tasks", args.tasks, "--seeds", str(args.seeds)]
    if args.first_seed:
        parts += ["--first-seed", str(args.first_seed)]
    if args.methods:
        parts += ["--methods", args.methods]
    for key, value in args.set:
        parts += ["--set", f"{key}={json.dumps(value)}"]
    if args.preset:
        parts += ["--preset", args.preset]
    parts += ["--budget", args.budget]
    for flag, value in (("--updates", args.updates), ("--batch-size", args.batch_size)):
        if value is not None:
            parts += [flag, str(value)]
    parts += ["--out", str(args.out)]
    if args.executor != "local":
        parts += ["--executor", args.executor]
    if args.workers:
        parts += ["--workers", str(args.workers)]
    return " ".join(shlex.quote(p) for p in parts)


def _tasks_and_methods(args) -> tuple[list[str], list[str] | None]:
    tasks = [t.strip() for t in args.tasks.split(",") if t.strip()]
    if tasks == ["all"]:
        tasks = list(TASKS)
    if not tasks:
        raise SpaceRLError("--tasks is empty")
    return tasks, ([a.strip() for a in args.methods.split(",") if a.strip()] if args.methods else None)


def planned_specs(args) -> dict:
    """{run id: RunSpec} of the runs an ``experiment`` command line (parsed) would run, in its order."""
    tasks, algos = _tasks_and_methods(args)
    names = EXPERIMENTS if args.name == "all" else (args.name,)
    return {s.run_id: s for n in names for s in expand(n, tasks, args.seeds, args.budget, args.updates,
                                                       args.batch_size, args.first_seed, algos,
                                                       experiment_settings(args.set), args.preset)}


def cmd_experiment(args) -> int:
    tasks, algos = _tasks_and_methods(args)
    if args.out is None and not args.dry_run:
        raise SpaceRLError("experiment needs --out DIR (only --dry-run, which writes nothing, goes without)")
    if args.out is not None:
        cli_args.check_output(args.out, "output directory", is_dir=True)
    settings = experiment_settings(args.set)
    if args.dry_run:
        specs = planned_specs(args)
        left = None
        if args.out is not None and (Path(args.out) / "runs").is_dir():
            from spacerl.experiments.left import describe, runs_left, summary

            left = {r.run_id: r for r in runs_left(args.out, specs.values())}
        for s in specs.values():
            state = "" if left is None else describe(left[s.run_id])
            print(f"{s.run_id}: {s.label}, {s.updates} updates of {s.settings['batch_size']:,} samples{state}")
        print(f"{len(specs)} runs" if left is None else summary(list(left.values()), args.out))
        return 0
    from spacerl.experiments.runner import sweep_summary

    command = command_line(args)
    results: list[dict] = []
    written = run_experiment(args.name, tasks, args.seeds, args.out, args.budget, args.updates, args.batch_size,
                             args.executor, args.ray_address, args.workers, command=command,
                             first_seed=args.first_seed, retries=args.retries, results=results, algos=algos,
                             settings=settings, preset=args.preset)
    for paths in written.values():
        for p in paths:
            print(f"wrote {p}")
    text, ok = sweep_summary(results)
    print(text, file=sys.stdout if ok else sys.stderr)
    if not ok:
        print("error: some runs failed (see their logs); re-running the same command resumes the sweep",
              file=sys.stderr)
    return 0 if ok else 1
