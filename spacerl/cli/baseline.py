"""``spacerl baseline train|info|list|divergence|from-demos``: make, inspect and list baseline policies."""

from __future__ import annotations

from spacerl.cli.common import command_as_typed, counted, rounded
from spacerl.cli_args import (
    OneLineErrorParser,
    check_output,
    non_negative,
    non_negative_int,
    positive_int,
    positive_numbers,
    seed,
    setting,
)
from spacerl.errors import SpaceRLError


def add_parser(sub) -> None:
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
    b.add_argument("--set", type=setting, action="append", default=[], metavar="KEY=VALUE",
                   help="a further setting of its training (spacerl train --list-settings), e.g. --set delta=0.01; "
                        "recorded in the file (not the kind's own: algo, h_c)")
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
    b.add_argument("--std", type=positive_numbers, default=0.05,
                   help="standard deviation of the Gaussian π_B around the actor: one for every action dimension, "
                        "or steer,gas,brake (default 0.05; the brake snaps on above 0.1, so around a brake of 0 "
                        "σ 0.05 brakes on 2.3 %% of steps and 0.01 on none)")
    b.add_argument("--bc-weight", type=non_negative, default=0.0,
                   help="ddpg: add this weight times the behaviour-cloning loss to the actor's (default 0, plain DDPG)")
    b.add_argument("--eval-episodes", type=non_negative_int, default=0,
                   help="fresh episodes that measure its J_R and J_C, recorded in the file (default 0: none)")
    b.add_argument("--no-progress", action="store_true", help="no progress bar")
    b.add_argument("--skip-damaged-chunks", action="store_true",
                   help="leave out chunks that are damaged or missing (one warning each) instead of stopping")


def run(args) -> int:
    if args.baseline_command == "list":
        return _list()
    if args.baseline_command == "info":
        return _info(args)
    if args.baseline_command == "from-demos":
        return _from_demos(args)
    if args.baseline_command == "divergence":
        return _divergence(args)
    return _train(args)


def _train(args) -> int:
    from spacerl.baseline_training import train_baseline

    check_output(args.out, "baseline file", is_dir=False)
    if args.run_dir:
        check_output(args.run_dir, "run directory", is_dir=True)

    info = train_baseline(args.task, args.kind, args.updates, args.batch_size, args.out, seed=args.seed,
                          eval_episodes=args.eval_episodes, progress=not args.no_progress,
                          run_dir=args.run_dir, settings=dict(args.set))
    print(f"wrote {args.out}: {info['kind']} baseline for {info['task']}, J_R {info['J_R']:.4g} ± {info['J_R_std']:.3g}, "
          f"J_C {info['J_C']:.4g} ± {info['J_C_std']:.3g} over {counted(info['eval_episodes'], 'episode')} "
          f"(h_C = {info['h_c']})")
    return 0


def _info(args) -> int:
    from spacerl.baselines import baseline_path
    from spacerl.checkpoint import load_policy
    from spacerl.tasks import task_name

    path = baseline_path(args.path, task_name(args.task) if args.task else None)
    policy, info = load_policy(path)
    shown = args.path if str(path) == args.path else f"{args.path} ({path})"
    print(f"{shown}: {policy.spec}")
    for k, v in sorted(info.items()):
        print(f"  {k}: {rounded(v)}")
    if "J_D" not in info:
        print("  J_D: not recorded (measure it with 'spacerl baseline divergence BASELINE --task TASK')")
    return 0


def _divergence(args) -> int:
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


def _from_demos(args) -> int:
    from spacerl.demos.offline import train_from_demos

    check_output(args.out, "baseline file", is_dir=False)
    info = train_from_demos(args.demos, args.algo, args.updates, args.out, seed=args.seed, batch_size=args.batch_size,
                            std=args.std, eval_episodes=args.eval_episodes, progress=not args.no_progress,
                            bc_weight=args.bc_weight, command=command_as_typed(args.argv),
                            skip_damaged=args.skip_damaged_chunks)
    line = (f"wrote {args.out}: {args.algo} baseline for {info['task']} from {info['demo_steps']} "
            f"{info['demo_source']} steps ({info['updates']} updates, {info['train_seconds']:.0f} s)")
    if "J_R" in info:
        line += (f", J_R {info['J_R']:.4g} ± {info['J_R_std']:.3g}, J_C {info['J_C']:.4g} ± {info['J_C_std']:.3g} "
                 f"over {info['eval_episodes']} episodes (h_C = {info['h_c']})")
    print(line)
    return 0


def _list() -> int:
    from spacerl.baselines import BUILTIN_KINDS, builtin_path, shipped_tasks
    from spacerl.checkpoint import load_policy

    print("shipped baselines (use as --baseline NAME with --task TASK; J_R discounted, J_C undiscounted, "
          "measured on fresh episodes):")
    width = max(len(k) for k in BUILTIN_KINDS)
    for task in shipped_tasks():
        for kind in BUILTIN_KINDS:
            path = builtin_path(task, kind)
            if not path.is_file():
                continue
            _, info = load_policy(path)
            num = {k: f"{v:.4g}" if isinstance(v, (int, float)) else "?"
                   for k, v in ((k, info.get(k)) for k in ("J_R", "J_R_std", "J_C", "J_C_std", "h_c", "J_D"))}
            print(f"  {task:<12} builtin:{kind:<{width}} J_R {num['J_R']} ± {num['J_R_std']} | "
                  f"J_C {num['J_C']} ± {num['J_C_std']} | h_C {num['h_c']} | J_D {num['J_D']}")
    return 0
