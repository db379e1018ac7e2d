"""``spacerl demo record|script``: record demonstrations (car-racing), by a person or a scripted driver."""

from __future__ import annotations

from spacerl.cli.common import counted
from spacerl.cli_args import OneLineErrorParser, check_output, non_negative_int, number, positive_int, seed
from spacerl.errors import SpaceRLError


def add_parser(sub) -> None:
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


def run(args) -> int:
    from spacerl.tasks import get_task

    if not get_task(args.task).learns_from_demonstrations:
        from spacerl.tasks import env_id

        env_id(args.task)  # an unknown task is the first thing to say
        raise SpaceRLError(f"demonstrations are recorded for CarRacing only, not {args.task}")
    check_output(args.out, "demonstration directory", is_dir=True)
    if args.demo_command == "record":
        from spacerl.demos.recorder import record_human

        if not args.scale > 0:
            raise SpaceRLError(f"--scale must be positive, got {args.scale}")
        res = record_human(args.out, task=args.task, seed=args.seed, fps=args.fps, scale=args.scale)
        print(f"wrote {args.out}: {counted(res['steps'], 'step')} in {counted(res['episodes'], 'episode')} (human)")
        return 0
    import numpy as np

    from spacerl.demos.scripted import record_scripted

    res = record_scripted(args.out, args.episodes, seed=args.seed, task=args.task, progress=not args.no_progress)
    eps = res["episodes"]
    ret, cost = np.array([e["return"] for e in eps]), np.array([e["cost"] for e in eps])
    disc = np.array([e["return_discounted"] for e in eps])
    tiles = np.mean([e["tiles"] / e["of"] for e in eps])
    print(f"wrote {args.out}: {counted(res['steps'], 'step')} in {counted(len(eps), 'episode')} (scripted): J_R "
          f"{disc.mean():.4g} ± {disc.std():.3g} (discounted), return {ret.mean():.4g} ± "
          f"{ret.std():.3g}, cost {cost.mean():.4g} ± {cost.std():.3g}, {100 * tiles:.0f} % of the tiles visited")
    return 0
