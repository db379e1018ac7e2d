"""The ``spacerl`` command line: train, resume, baselines, plot, eval, bench, experiment.

User mistakes (unknown names, bad numbers, missing or corrupt files, mismatched shapes) are
reported as one ``error: ...`` line with exit status 2, never a traceback.
"""

from __future__ import annotations

import argparse
import dataclasses
import shlex
import sys
from pathlib import Path

from spacerl.cli_args import (
    OneLineErrorParser,
    check_output,
    env_arg,
    non_negative,
    non_negative_int,
    number,
    positive_int,
    seed,
    setting,
)
from spacerl.config import ALGORITHMS, NEEDS_BASELINE
from spacerl.errors import SpaceRLError

NO_BASELINE = tuple(a for a in ALGORITHMS if a not in NEEDS_BASELINE)


def _add_training_options(p: argparse.ArgumentParser) -> None:
    from spacerl.tasks import TASKS

    p.add_argument("--task", help=f"{', '.join(TASKS)} (default PointCircle), or a Gymnasium id reporting "
                                  "info['cost']")
    p.add_argument("--algo", choices=ALGORITHMS, metavar="ALGO",
                   help=f"the algorithm, one of {', '.join(ALGORITHMS)} (default: space); "
                        f"{', '.join(NEEDS_BASELINE)} need --baseline, {', '.join(NO_BASELINE)} do not")
    p.add_argument("--baseline", action="append", metavar="B",
                   help=f"required by {', '.join(NEEDS_BASELINE)} (the default algorithm space included): "
                        "builtin:cost|reward|near (the point, ant and traffic tasks), builtin:demo (CarRacing; "
                        "builtin:demo-v1 its first version): "
                        "see 'spacerl baseline list'; "
                        "a policy file, a run directory, or none; repeat (or separate by commas) for several "
                        "baselines: the nearest is used")
    p.add_argument("--updates", type=positive_int, help="policy updates in all (default: Table 1)")
    p.add_argument("--batch-size", type=positive_int,
                   help="samples per update (default: Table 1), rounded up to whole episodes; "
                        "the run prints the samples it takes")
    p.add_argument("--seed", type=seed, help="random seed (default 0); the same seed on the same machine gives the same run")
    p.add_argument("--projection", choices=("kl", "l2"), help="KL or 2-norm projections (default: Table 1)")
    p.add_argument("--order", choices=("paper", "sequential", "alternating"),
                   help="SPACE's projection order: Eq. 10 (paper, the default), exact chain, or Theorem 5.1's")
    p.add_argument("--fixed-hd", action="store_true", default=None, help="keep h_D at h_D^0 (ablation)")
    p.add_argument("--hd0", type=non_negative, help="initial divergence threshold h_D^0 (default: Table 1)")
    p.add_argument("--h-c", type=number, help="constraint threshold h_C (default: Table 1); must not be negative "
                                              "unless --allow-negative-h-c")
    p.add_argument("--allow-negative-h-c", action="store_true", default=None,
                   help="accept a negative --h-c (for environments whose costs can be negative)")
    p.add_argument("--num-envs", type=positive_int,
                   help="environment copies stepped together (default: as many as the batch needs, "
                        "at most the task's preferred number: 1000 for the MuJoCo tasks, fewer for the others, 16 "
                        "for a Gymnasium environment)")
    p.add_argument("--env-workers", type=positive_int, metavar="N",
                   help="step a Gymnasium environment's copies in N worker processes (default: in this process; "
                        "the SUMO tasks: one process per copy; native batched tasks take none)")
    p.add_argument("--device", help="torch device of the networks: cpu (the default), cuda or cuda:N")
    p.add_argument("--env-arg", type=env_arg, action="append", metavar="KEY=VALUE",
                   help="a keyword argument of the task's environment, recorded with the run (repeat for several; "
                        "VALUE is read as JSON when it parses), e.g. sumo=traci (SUMO over TraCI, to debug)")
    p.add_argument("--checkpoint-every", type=positive_int, metavar="N",
                   help="write the checkpoint every N updates (default 1; the last update always); "
                        "a resumed run repeats the updates after the last checkpoint")
    p.add_argument("--set", type=setting, action="append", metavar="KEY=VALUE",
                   help="any other setting of spacerl.config.TrainConfig, e.g. --set delta=2e-4 "
                        "(see --list-settings)")


def build_parser() -> argparse.ArgumentParser:
    parser = OneLineErrorParser(prog="spacerl", description="SPACE and the safe-RL algorithms it is compared with.")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=OneLineErrorParser)

    p = sub.add_parser("train", help="train a policy (or resume a run)",
                       description="Train a policy, or continue a run. The default algorithm, space, learns from "
                                   "a baseline policy: e.g. 'spacerl train --task PointCircle --baseline builtin:cost "
                                   "--out runs/x'.")
    _add_training_options(p)
    p.add_argument("--config", metavar="FILE",
                   help="replay a run: take task, algorithm, baselines and every setting from its config.json "
                        "(or its run directory); options given as well override them")
    p.add_argument("--out", help="run directory to create")
    p.add_argument("--resume", metavar="DIR", help="continue the run in DIR up to --updates updates in all")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--no-tensorboard", action="store_true", default=None,
                   help="write no TensorBoard events (DIR/tb); progress.csv is always written")
    p.add_argument("--list-settings", action="store_true",
                   help="list every --set key with its type, default (for --task) and meaning, and exit")

    p = sub.add_parser("baseline", help="make, inspect and list baseline policies")
    bsub = p.add_subparsers(dest="baseline_command", required=True, parser_class=OneLineErrorParser)
    b = bsub.add_parser("train", help="train a cost, reward or near baseline (docs/specification.md §4)")
    b.add_argument("--task", required=True, help="the task, e.g. PointCircle or PointGather")
    b.add_argument("--kind", required=True, choices=("cost", "reward", "near"),
                   help="cost: PCPO with h_C = 0 (J_C ≈ 0); reward: TRPO (J_C > h_C); near: PCPO (J_C ≈ h_C)")
    b.add_argument("--updates", type=positive_int, required=True, help="policy updates of its training run")
    b.add_argument("--batch-size", type=positive_int, required=True, help="samples per update")
    b.add_argument("--seed", type=seed, default=0, help="random seed (default 0)")
    b.add_argument("--out", required=True, help="policy file to write (.safetensors)")
    b.add_argument("--eval-episodes", type=positive_int, default=1000,
                   help="fresh episodes that measure its J_R and J_C (default 1000)")
    b.add_argument("--run-dir", help="keep the training run here (default: a temporary directory)")
    b.add_argument("--no-progress", action="store_true", help="no progress bar")
    b = bsub.add_parser("info", help="show what a baseline says about itself (any name --baseline accepts)")
    b.add_argument("path", metavar="BASELINE",
                   help="builtin:cost|reward|near|demo (with --task), a policy file or a run directory")
    b.add_argument("--task", help="the task of a builtin baseline, e.g. PointCircle")
    bsub.add_parser("list", help="the shipped baselines of each task, with their J_R, J_C and J_D")
    b = bsub.add_parser("divergence", help="measure a baseline's J_D against the task's initial policy (update 0 of "
                                           "a run with Table 1's settings)")
    b.add_argument("path", metavar="BASELINE",
                   help="builtin:KIND (with --task), a policy file or a run directory")
    b.add_argument("--task", help="the task (default: the one the file records)")
    b.add_argument("--episodes", type=positive_int, default=10, help="episodes of the initial policy (default 10)")
    b.add_argument("--seed", type=seed, default=0, help="the run seed of the initial policy and its batch (default 0)")
    b.add_argument("--write", action="store_true", help="record J_D in the policy file, beside its J_R and J_C")
    b = bsub.add_parser("from-demos", help="learn a baseline from demonstrations: DDPG (the paper's) or behaviour "
                                           "cloning (docs/specification.md §5.9; see docs/demos.md)")
    b.add_argument("demos", nargs="+", metavar="DIR", help="demonstration directories ('spacerl demo record|script')")
    b.add_argument("--algo", required=True, choices=("ddpg", "bc"),
                   help="ddpg: the paper's (actor lr 1e-4, Q lr 1e-3); bc: regression onto the recorded actions")
    b.add_argument("--updates", type=positive_int, required=True, help="gradient steps")
    b.add_argument("--out", required=True, help="policy file to write (.safetensors)")
    b.add_argument("--seed", type=seed, default=0, help="random seed (default 0)")
    b.add_argument("--batch-size", type=positive_int, default=64, help="transitions per gradient step (default 64)")
    b.add_argument("--std", type=number, default=0.05,
                   help="standard deviation of the Gaussian π_B around the actor, every action dimension (default "
                        "0.05: the brake snaps on above 0.1)")
    b.add_argument("--bc-weight", type=non_negative, default=0.0,
                   help="ddpg: add this weight times the behaviour-cloning loss to the actor's (default 0, plain DDPG)")
    b.add_argument("--eval-episodes", type=non_negative_int, default=0,
                   help="fresh episodes that measure its J_R and J_C, recorded in the file (default 0: none)")
    b.add_argument("--no-progress", action="store_true", help="no progress bar")
    b.add_argument("--skip-damaged-chunks", action="store_true",
                   help="leave out chunks that are damaged or missing (one warning each) instead of stopping")

    p = sub.add_parser("demo", help="record demonstrations (car-racing): a person at the keys, or a scripted driver")
    dsub = p.add_subparsers(dest="demo_command", required=True, parser_class=OneLineErrorParser)
    d = dsub.add_parser("record", help="drive with the arrow keys in a window (↑ gas, ↓ brake, ←/→ steer; "
                                       "Enter restarts, Esc ends); every step is saved as you go")
    d.add_argument("--task", default="CarRacing", help="the task (default CarRacing)")
    d.add_argument("--out", required=True, help="new demonstration directory")
    d.add_argument("--seed", type=seed, help="seed of the first track (default: drawn, and recorded)")
    d.add_argument("--fps", type=non_negative_int, default=50, help="frames (steps) per second (default 50)")
    d.add_argument("--scale", type=number, default=1.0, help="window size, times 600×400 (default 1)")
    d = dsub.add_parser("script", help="a scripted driver (true car state, centre line, brakes before sharp turns)")
    d.add_argument("--task", default="CarRacing", help="the task (default CarRacing)")
    d.add_argument("--episodes", type=positive_int, required=True, help="episodes to drive")
    d.add_argument("--out", required=True, help="new demonstration directory")
    d.add_argument("--seed", type=seed, default=0, help="seed of the first episode; the next count up (default 0)")
    d.add_argument("--no-progress", action="store_true", help="no progress bar")

    p = sub.add_parser("plot", help="learning curves of runs (mean ± std over seeds)",
                       description="Runs with the same configuration but for the seed are one curve (the mean "
                                   "± std over the seeds present at each update, n in the legend); which runs "
                                   "were grouped is printed on stderr.")
    p.add_argument("runs", nargs="+", metavar="DIR")
    p.add_argument("--out", required=True, help="figure file (.png, .pdf, .svg)")
    p.add_argument("--title", help="figure title")
    p.add_argument("--vs-cumulative-cost", action="store_true",
                   help="Fig. 10 style: discounted reward against cumulative constraint cost")

    p = sub.add_parser("eval", help="return and cost of a saved policy")
    p.add_argument("run", metavar="DIR_OR_FILE", help="a run directory (its final policy, else its last "
                                                      "checkpoint) or a policy file")
    p.add_argument("--episodes", type=positive_int, default=100, help="episodes to run (default 100)")
    p.add_argument("--task", help="the task, when the run or file does not name it: a task name, a Gymnasium id, "
                                  "or MODULE:FUNCTION, a function returning the environment (for runs trained "
                                  "on a Python factory)")
    p.add_argument("--seed", type=seed, default=0, help="seed of the episodes' resets and actions (default 0)")
    p.add_argument("--deterministic", action="store_true",
                   help="take the mean action; a policy trained with sampled actions can score far lower so")
    p.add_argument("--video", metavar="FILE", help="also render one episode (.gif, or .mp4 with imageio[ffmpeg])")
    p.add_argument("--env-arg", type=env_arg, action="append", metavar="KEY=VALUE",
                   help="a keyword argument of the environment (repeat for several); a run directory's own "
                        "are used unless --task is given")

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

    from spacerl.experiments.cli import add_experiment_parser

    add_experiment_parser(sub)
    return parser


# --- commands ----------------------------------------------------------------------------------


def _rounded(v):
    """A value for the eye: floats to 4 significant digits (lists of them too), the rest as is."""
    if isinstance(v, float):
        return f"{v:.4g}"
    if isinstance(v, (list, tuple)) and v and all(isinstance(x, float) for x in v):
        return "[" + ", ".join(f"{x:.4g}" for x in v) + "]"
    return v


def _n(count, word: str) -> str:
    """``1 episode``, ``2 episodes``."""
    return f"{count} {word}{'' if count == 1 else 's'}"


def _baselines(values) -> list[str] | None:
    if values is None:
        return None
    out = [v.strip() for item in values for v in item.split(",") if v.strip()]
    if out == ["none"]:
        return []
    return out


#: train() arguments that --set must not shadow, with the option to use instead.
RESERVED_SETTINGS = {"task": "--task", "algo": "--algo", "baseline": "--baseline", "updates": "--updates",
                     "env": "--task", "run_dir": "--out", "resume": "--resume", "progress": "--no-progress",
                     "on_update": None, "verbose": None, "tensorboard": "--no-tensorboard",
                     "allow_negative_h_c": "--allow-negative-h-c"}

#: train options → TrainConfig fields.
OPTION_SETTINGS = (("batch_size", "batch_size"), ("seed", "seed"), ("projection", "projection"),
                   ("order", "space_order"), ("hd0", "hd0"), ("h_c", "h_c"), ("num_envs", "num_envs"),
                   ("checkpoint_every", "checkpoint_every"), ("env_workers", "env_workers"), ("device", "device"))


def _type_name(annotation) -> str:
    text = annotation if isinstance(annotation, str) else getattr(annotation, "__name__", str(annotation))
    return text.replace(" | None", "").replace("None | ", "")


def list_settings(task: str | None, algo: str | None) -> str:
    """The table printed by ``spacerl train --list-settings``: every --set key, its type, default, meaning."""
    from spacerl.config import TABLE1, TrainConfig
    from spacerl.tasks import task_name

    name = task_name(task or "PointCircle")
    algo = algo or "space"
    resolved = TrainConfig(task=name, algo=algo, baseline=["builtin:cost"]).resolved()
    flags = {key: "--" + opt.replace("_", "-") for opt, key in OPTION_SETTINGS}
    flags["dynamic_hd"] = "--fixed-hd"
    preset = f"Table 1, {name}" if name in TABLE1 else "generic preset"
    rows = []
    for f in dataclasses.fields(TrainConfig):
        if f.name in RESERVED_SETTINGS:
            continue
        value = getattr(resolved, f.name)
        default = "null" if value is None else str(value).replace("'", '"').replace("True", "true").replace(
            "False", "false")
        if f.default is None and value is not None:
            default += " (from --algo)" if f.name == "line_search" else f" ({preset})"
        meaning = f.metadata.get("help", "") if f.metadata else ""
        if f.name in flags:
            meaning = (meaning + "; " if meaning else "") + f"also {flags[f.name]}"
        rows.append((f.name, _type_name(f.type), default, meaning))
    widths = [max(len(r[i]) for r in rows + [("KEY", "TYPE", "DEFAULT", "")]) for i in range(3)]
    lines = [f"--set KEY=VALUE (VALUE read as JSON, else as a string); defaults for --task {name} --algo {algo}:",
             "  " + "  ".join(h.ljust(w) for h, w in zip(("KEY", "TYPE", "DEFAULT"), widths)) + "  MEANING"]
    for r in rows:
        lines.append("  " + "  ".join(v.ljust(w) for v, w in zip(r[:3], widths)) + "  " + r[3])
    return "\n".join(line.rstrip() for line in lines)


def _replayed(path: str) -> dict:
    """task, algo, baseline, updates and the settings of a run's config.json (``--config``)."""
    from spacerl.api import CONFIG, read_config

    p = Path(path)
    if p.is_file():
        if p.name != CONFIG:
            raise SpaceRLError(f"--config takes a run's {CONFIG} or its run directory, not {p}")
        p = p.parent
    if not p.is_dir():
        raise SpaceRLError(f"--config {path}: no such file or run directory")
    cfg = read_config(p).to_dict()
    if cfg["task"] == "custom":
        raise SpaceRLError(f"{path} is a run on a custom environment (a Python factory): replay it from Python")
    return cfg


def _command(argv) -> str:
    """The command line as typed, less a '--baseline none' (for error messages that suggest a fix)."""
    out, skip = [], False
    for i, a in enumerate(argv):
        if skip:
            skip = False
            continue
        if a == "--baseline" and i + 1 < len(argv) and argv[i + 1] == "none":
            skip = True
            continue
        if a == "--baseline=none":
            continue
        out.append(a)
    return "spacerl " + shlex.join(out)


def cmd_train(args) -> int:
    from spacerl.api import needs_baseline_message, train

    if args.list_settings:
        print(list_settings(args.task, args.algo))
        return 0
    settings = dict(args.set or [])
    for key in settings:
        if key in RESERVED_SETTINGS:
            use = RESERVED_SETTINGS[key]
            raise SpaceRLError(f"--set {key}=... is not a setting" + (f"; use {use}" if use else ""))
    tensorboard = False if args.no_tensorboard else None
    if args.resume:
        given = [name for name in ("task", "algo", "baseline", "batch_size", "seed", "projection", "order",
                                   "fixed_hd", "hd0", "h_c", "allow_negative_h_c", "num_envs", "checkpoint_every",
                                   "env_workers", "device", "env_arg", "config", "out")
                 if getattr(args, name) is not None]
        if given or settings:
            raise SpaceRLError(f"--resume continues a run with its own configuration; only --updates, --no-progress "
                               f"and --no-tensorboard may be given "
                               f"(got --{given[0].replace('_', '-') if given else 'set'})")
        args.interrupt = (Path(args.resume), args.updates)
        train(run_dir=args.resume, resume=True, updates=args.updates, progress=not args.no_progress, verbose=True,
              tensorboard=tensorboard)
        return 0
    if not args.out:
        raise SpaceRLError("train needs --out DIR (or --resume DIR)")
    check_output(args.out, "run directory", is_dir=True)
    task, algo, baseline, updates = args.task, args.algo, _baselines(args.baseline), args.updates
    if args.config:
        replay = _replayed(args.config)
        task = task or replay.pop("task")
        algo = algo or replay.pop("algo")
        recorded = replay.pop("baseline")
        updates = updates or replay.pop("updates")
        if baseline is None:
            for b in recorded:
                if not b.startswith("builtin:") and not Path(b).exists():
                    raise SpaceRLError(f"the replayed run's baseline {b!r} is not a file here (a Python object "
                                       "or a moved file): pass --baseline")
            baseline = recorded
        for key in ("task", "algo", "updates"):
            replay.pop(key, None)
        settings = {**replay, **settings}
    task, algo = task or "PointCircle", algo or "space"
    for name, key in OPTION_SETTINGS:
        if getattr(args, name) is not None:
            settings[key] = getattr(args, name)
    if args.fixed_hd:
        settings["dynamic_hd"] = False
    if args.env_arg:
        settings["env_kwargs"] = {**(settings.get("env_kwargs") or {}), **dict(args.env_arg)}
    if algo in NEEDS_BASELINE and not baseline:
        from spacerl.tasks import env_id

        env_id(task)  # an unknown task is the first thing to say
        raise SpaceRLError(needs_baseline_message(algo, task, _command(args.argv)))
    args.interrupt = (Path(args.out), updates)
    train(task, algo=algo, baseline=baseline, run_dir=args.out, updates=updates, progress=not args.no_progress,
          verbose=True, tensorboard=tensorboard, allow_negative_h_c=bool(args.allow_negative_h_c), **settings)
    return 0


def _interrupt_message(args) -> str:
    """What Ctrl-C leaves behind, and the command that continues the run."""
    generic = "interrupted: the last checkpoint is kept; continue with: spacerl train --resume DIR --updates N"
    info = getattr(args, "interrupt", None)
    if info is None:
        return "interrupted"
    run_dir, updates = info
    from spacerl.api import read_config
    from spacerl.checkpoint import checkpoint_update
    from spacerl.trainer import CHECKPOINT

    at = checkpoint_update(run_dir / CHECKPOINT)
    if at is None:
        return f"interrupted before the first checkpoint of {run_dir}: nothing to resume; run the same command again"
    if updates is None:
        try:
            updates = read_config(run_dir).updates
        except SpaceRLError:
            return generic
    return (f"interrupted: the checkpoint at update {at} is kept; continue with: "
            f"spacerl train --resume {shlex.quote(str(run_dir))} --updates {updates}")


def cmd_baseline(args) -> int:
    if args.baseline_command == "list":
        return _baseline_list()
    if args.baseline_command == "info":
        from spacerl.baselines import baseline_path
        from spacerl.checkpoint import load_policy
        from spacerl.tasks import task_name

        path = baseline_path(args.path, task_name(args.task) if args.task else None)
        policy, info = load_policy(path)
        shown = args.path if str(path) == args.path else f"{args.path} ({path})"
        print(f"{shown}: {policy.spec}")
        for k, v in sorted(info.items()):
            print(f"  {k}: {_rounded(v)}")
        if "J_D" not in info:
            print("  J_D: not recorded (measure it with 'spacerl baseline divergence BASELINE --task TASK')")
        return 0
    if args.baseline_command == "from-demos":
        return _baseline_from_demos(args)
    if args.baseline_command == "divergence":
        return _baseline_divergence(args)
    from spacerl.baseline_training import train_baseline

    check_output(args.out, "baseline file", is_dir=False)
    if args.run_dir:
        check_output(args.run_dir, "run directory", is_dir=True)

    info = train_baseline(args.task, args.kind, args.updates, args.batch_size, args.out, seed=args.seed,
                          eval_episodes=args.eval_episodes, progress=not args.no_progress,
                          run_dir=args.run_dir)
    print(f"wrote {args.out}: {info['kind']} baseline for {info['task']}, J_R {info['J_R']:.4g} ± {info['J_R_std']:.3g}, "
          f"J_C {info['J_C']:.4g} ± {info['J_C_std']:.3g} over {_n(info['eval_episodes'], 'episode')} (h_C = {info['h_c']})")
    return 0


def _baseline_divergence(args) -> int:
    from spacerl.baseline_training import measure_divergence, record_divergence
    from spacerl.baselines import baseline_path
    from spacerl.checkpoint import load_policy
    from spacerl.tasks import task_name

    path = baseline_path(args.path, task_name(args.task) if args.task else None)
    _, info = load_policy(path)
    task = args.task or info.get("task")
    if not task:
        raise SpaceRLError(f"{args.path} records no task: pass --task")
    if args.write:
        m = record_divergence(path, task, episodes=args.episodes, seed=args.seed)
    else:
        m = measure_divergence(str(path), task, episodes=args.episodes, seed=args.seed)
    print(f"{args.path} on {task_name(task)}: J_D {m['J_D']:.4g} ± {m['J_D_std']:.3g} ({m['J_D_per_step']:.4g} per step) "
          f"over {m['J_D_episodes']} episodes of the initial policy (seed {m['J_D_seed']})"
          + (f"; recorded in {path}" if args.write else ""))
    return 0


def _baseline_from_demos(args) -> int:
    from spacerl.demos.offline import train_from_demos

    check_output(args.out, "baseline file", is_dir=False)
    info = train_from_demos(args.demos, args.algo, args.updates, args.out, seed=args.seed, batch_size=args.batch_size,
                            std=args.std, eval_episodes=args.eval_episodes, progress=not args.no_progress,
                            bc_weight=args.bc_weight, command=_command(args.argv),
                            skip_damaged=args.skip_damaged_chunks)
    line = (f"wrote {args.out}: {args.algo} baseline for {info['task']} from {info['demo_steps']} "
            f"{info['demo_source']} steps ({info['updates']} updates, {info['train_seconds']:.0f} s)")
    if "J_R" in info:
        line += (f", J_R {info['J_R']:.4g} ± {info['J_R_std']:.3g}, J_C {info['J_C']:.4g} ± {info['J_C_std']:.3g} "
                 f"over {info['eval_episodes']} episodes (h_C = {info['h_c']})")
    print(line)
    return 0


def cmd_demo(args) -> int:
    from spacerl.tasks import task_name

    if task_name(args.task) != "CarRacing":
        from spacerl.tasks import env_id

        env_id(args.task)  # an unknown task is the first thing to say
        raise SpaceRLError(f"demonstrations are recorded for CarRacing only, not {args.task}")
    check_output(args.out, "demonstration directory", is_dir=True)
    if args.demo_command == "record":
        from spacerl.demos.recorder import record_human

        if not args.scale > 0:
            raise SpaceRLError(f"--scale must be positive, got {args.scale}")
        res = record_human(args.out, task=args.task, seed=args.seed, fps=args.fps, scale=args.scale)
        print(f"wrote {args.out}: {_n(res['steps'], 'step')} in {_n(res['episodes'], 'episode')} (human)")
        return 0
    import numpy as np

    from spacerl.demos.scripted import record_scripted

    res = record_scripted(args.out, args.episodes, seed=args.seed, task=args.task, progress=not args.no_progress)
    eps = res["episodes"]
    ret, cost = np.array([e["return"] for e in eps]), np.array([e["cost"] for e in eps])
    disc = np.array([e["return_discounted"] for e in eps])
    tiles = np.mean([e["tiles"] / e["of"] for e in eps])
    print(f"wrote {args.out}: {_n(res['steps'], 'step')} in {_n(len(eps), 'episode')} (scripted): J_R "
          f"{disc.mean():.4g} ± {disc.std():.3g} (discounted), return {ret.mean():.4g} ± "
          f"{ret.std():.3g}, cost {cost.mean():.4g} ± {cost.std():.3g}, {100 * tiles:.0f} % of the tiles visited")
    return 0


def _baseline_list() -> int:
    from spacerl.baselines import BUILTIN_KINDS, builtin_path, shipped_tasks
    from spacerl.checkpoint import load_policy

    print("shipped baselines (use as --baseline NAME with --task TASK; J_R discounted, J_C undiscounted, "
          "measured on fresh episodes):")
    for task in shipped_tasks():
        for kind in BUILTIN_KINDS:
            path = builtin_path(task, kind)
            if not path.is_file():
                continue
            _, info = load_policy(path)
            num = {k: f"{v:.4g}" if isinstance(v, (int, float)) else "?"
                   for k, v in ((k, info.get(k)) for k in ("J_R", "J_R_std", "J_C", "J_C_std", "h_c", "J_D"))}
            print(f"  {task:<12} builtin:{kind:<7} J_R {num['J_R']} ± {num['J_R_std']} | "
                  f"J_C {num['J_C']} ± {num['J_C_std']} | h_C {num['h_c']} | J_D {num['J_D']}")
    return 0


def cmd_plot(args) -> int:
    from spacerl.plotting import plot_learning_curves, plot_reward_vs_cumulative_cost

    check_output(args.out, "figure", is_dir=False)
    fn = plot_reward_vs_cumulative_cost if args.vs_cumulative_cost else plot_learning_curves
    out = fn(args.runs, args.out, title=args.title, report=lambda line: print(line, file=sys.stderr))
    print(f"wrote {out}")
    return 0


def cmd_eval(args) -> int:
    from spacerl.evaluate import (
        check_video_path,
        evaluate,
        load_run_policy,
        resolve_task,
    )

    if args.video:
        check_output(args.video, "video", is_dir=False)
        check_video_path(args.video)
    policy, _, task = load_run_policy(args.run)
    task = args.task or task
    env_kwargs = dict(args.env_arg or [])
    if Path(args.run).is_dir() and not args.task:  # the run's own environment settings, unless told otherwise
        from spacerl.api import read_config

        env_kwargs = {**(read_config(args.run).env_kwargs or {}), **env_kwargs}
    if not task or task == "custom":
        why = ("was trained on a custom environment (a Python factory)" if task == "custom" else
               "does not say which task it was trained on")
        raise SpaceRLError(f"{args.run} {why}: pass --task, a task name, a Gymnasium id or MODULE:FUNCTION "
                           "(a function returning the environment, e.g. --task pendulum_cost:make_env)")
    from spacerl.baselines import check_policy_fits
    from spacerl.tasks import make_vec_env

    env_source = resolve_task(task)
    probe = make_vec_env(env_source, 1, **env_kwargs)
    try:
        check_policy_fits(policy, probe.observation_space, probe.action_space, f"policy {args.run}")
    finally:
        probe.close()
    gamma = _eval_gamma(args.run, task)
    res = evaluate(policy, env_source, args.episodes, seed=args.seed, gamma=gamma,
                   deterministic=args.deterministic, env_kwargs=env_kwargs).summary()
    print(f"{args.run} on {task}, {_n(res['episodes'], 'episode')}{' (mean action)' if args.deterministic else ''}: "
          f"return {res['return'][0]:.4g} ± {res['return'][1]:.3g} | discounted (γ {gamma:g}) "
          f"{res['return_discounted'][0]:.4g} | "
          f"cost {res['cost'][0]:.4g} ± {res['cost'][1]:.3g} | length {res['length'][0]:.4g}")
    if args.video:
        n = record_video_of(policy, env_source, args, env_kwargs)
        print(f"wrote {args.video} ({n} frames)")
    return 0


def _eval_gamma(run: str, task: str) -> float:
    """The discount of eval's J_R: the run's own (its config.json), else the task's Table 1 γ,
    else the generic preset's (a policy file of a custom environment)."""
    from spacerl.config import GENERIC_PRESET, TABLE1
    from spacerl.tasks import task_name

    if Path(run).is_dir():
        from spacerl.api import read_config

        gamma = read_config(run).gamma
        if gamma is not None:
            return float(gamma)
    preset = TABLE1.get(task_name(task)) if isinstance(task, str) else None
    return (preset or GENERIC_PRESET).gamma


def record_video_of(policy, env_source, args, env_kwargs=None) -> int:
    from spacerl.evaluate import record_video

    return record_video(policy, env_source, args.video, seed=args.seed, deterministic=args.deterministic,
                        env_kwargs=env_kwargs)


def cmd_bench(args) -> int:
    from spacerl.bench import run_benchmark

    if args.out:
        check_output(args.out, "benchmark table", is_dir=False)
    baseline = args.baseline
    if baseline is None and args.algo in NEEDS_BASELINE:
        from spacerl.tasks import get_task

        baseline = get_task(args.task).figure_baseline  # builtin:cost, builtin:demo on CarRacing
    run_benchmark(args.task, args.algo, args.batch_size, args.updates, baseline, args.out)
    return 0


COMMANDS = {"train": cmd_train, "baseline": cmd_baseline, "plot": cmd_plot, "eval": cmd_eval, "bench": cmd_bench,
            "demo": cmd_demo}


def main(argv=None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    parser = build_parser()
    args = parser.parse_args(argv)
    args.argv = argv
    try:
        if args.command == "experiment":
            from spacerl.experiments.cli import cmd_experiment

            return cmd_experiment(args)
        return COMMANDS[args.command](args)
    except SpaceRLError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(_interrupt_message(args), file=sys.stderr)
        return 130
    except OSError as exc:  # unwritable paths, full disks, files in the way
        print(f"error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
