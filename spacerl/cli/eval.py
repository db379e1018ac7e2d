"""``spacerl eval``: the return and cost of a saved policy (a run directory or a policy file)."""

from __future__ import annotations

from pathlib import Path

from spacerl.cli.common import counted
from spacerl.cli_args import check_output, env_arg, positive_int, seed
from spacerl.errors import SpaceRLError


def add_parser(sub) -> None:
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


def run(args) -> int:
    from spacerl.evaluate import check_video_path, evaluate_policy, load_run_policy, resolve_task

    if args.video:
        check_output(args.video, "video", is_dir=False)
        check_video_path(args.video)
    policy, _, task = load_run_policy(args.run)
    task = args.task or task
    env_kwargs = dict(args.env_arg or [])
    if Path(args.run).is_dir() and not args.task:  # the run's own environment settings, unless told otherwise
        from spacerl.rundir import read_config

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
    gamma = eval_gamma(args.run, task)
    res = evaluate_policy(policy, env_source, args.episodes, seed=args.seed, gamma=gamma,
                          deterministic=args.deterministic, env_kwargs=env_kwargs).summary()
    print(f"{args.run} on {task}, {counted(res['episodes'], 'episode')}{' (mean action)' if args.deterministic else ''}: "
          f"return {res['return'][0]:.4g} ± {res['return'][1]:.3g} | discounted (γ {gamma:g}) "
          f"{res['return_discounted'][0]:.4g} | "
          f"cost {res['cost'][0]:.4g} ± {res['cost'][1]:.3g} | length {res['length'][0]:.4g}")
    if args.video:
        n = record_video_of(policy, env_source, args, env_kwargs)
        print(f"wrote {args.video} ({n} frames)")
    return 0


def eval_gamma(run: str, task: str) -> float:
    """The discount of eval's J_R: the run's own (its config.json), else the task's Table 1 γ,
    else the generic preset's (a policy file of a custom environment)."""
    from spacerl.config import GENERIC_PRESET
    from spacerl.tasks import registered_preset, task_name

    if Path(run).is_dir():
        from spacerl.rundir import read_config

        gamma = read_config(run).gamma
        if gamma is not None:
            return float(gamma)
    preset = registered_preset(task_name(task)) if isinstance(task, str) else None
    return (preset or GENERIC_PRESET).gamma


def record_video_of(policy, env_source, args, env_kwargs=None) -> int:
    from spacerl.evaluate import record_video

    return record_video(policy, env_source, args.video, seed=args.seed, deterministic=args.deterministic,
                        env_kwargs=env_kwargs)
