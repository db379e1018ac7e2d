"""Small-batch sampling against the raw physics of the same copies (issue 24).

    python benchmarks/bench_sampling.py --task AntCircle --batch-size 10000 [--rounds 7]
    python benchmarks/bench_sampling.py --task PointCircle --batch-size 10000

The task's copies and steps per copy are the trainer's (:func:`~spacerl.sampling.plan_sampling`:
AntCircle at 10,000 samples is 20 copies × 500 steps). One batch is sampled first with a fresh
policy (the trainer's initialisation), and its actions are recorded. Then, interleaved over
``--rounds`` rounds, two things are timed over the same number of steps:

- ``raw``: the physics alone for the same number of copies, open loop on the recorded
  (clipped) actions — for the ant ``mujoco.batch.Batch(model, N, nthread).step()`` with the
  sampler's physics threads (the gather model with its walls), for the point robot
  :meth:`~spacerl.envs.point.PointRobots.step` (its numpy kinematics and MuJoCo's COM);
  no resets, no observations, no policy;
- ``sampler``: :meth:`~spacerl.sampling.Sampler.collect` of a whole batch (policy calls,
  noise, environment steps with rewards, costs, observations and automatic resets, the
  batch's arrays), as the trainer calls it.

Printed: the median wall-clock steps/s of each, their ratio, and the same per CPU-second of
this process (``time.process_time``, all threads), which a shared machine disturbs less.
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np
import torch

from spacerl.policies import policy_for_spaces
from spacerl.sampling import Sampler, batch_generator, batch_seeds, plan_sampling
from spacerl.tasks import get_task


def _raw_ant(env, actions: np.ndarray):
    import mujoco
    from mujoco import batch

    from spacerl.envs.ant import INIT_QPOS

    robots = env.task.robots
    b = batch.Batch(robots.model, env.num_envs, robots.nthread, persistent=False)
    ctrl = b.bind("ctrl")
    qpos = b.bind("qpos")
    clipped = np.clip(actions, robots.action_low, robots.action_high)

    def run() -> None:
        b.reset(stage=int(mujoco.mjtStage.mjSTAGE_NONE))
        qpos[:] = INIT_QPOS
        for a in clipped:
            ctrl[:] = a
            b.step()

    return run, f"mujoco.batch.Batch({env.num_envs} copies, {robots.nthread} thread(s)).step()"


def _raw_point(env, actions: np.ndarray):
    from spacerl.envs.point import PointRobots

    robots = PointRobots(env.num_envs)
    clipped = np.clip(actions, robots.action_low, robots.action_high)
    idx = np.arange(env.num_envs)
    zeros = np.zeros((env.num_envs, robots.reset_draws))

    def run() -> None:
        robots.reset(idx, zeros)
        for a in clipped:
            robots.step(a)

    return run, f"PointRobots({env.num_envs}).step()"


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--task", default="AntCircle")
    p.add_argument("--batch-size", type=int, default=10_000)
    p.add_argument("--rounds", type=int, default=7)
    args = p.parse_args()
    torch.set_num_threads(1)
    spec = get_task(args.task)
    n, t = plan_sampling(args.batch_size, spec.resolve_horizon(), spec.max_envs)
    env = spec.make_vec(n)
    torch.manual_seed(0)
    policy = policy_for_spaces(env.observation_space, env.action_space)
    sampler = Sampler(env, t)
    seeds, gen = batch_seeds(0, 0, n), batch_generator(0, 0, 1)
    first = sampler.collect(policy, seeds, gen)
    make_raw = _raw_ant if args.task.startswith("Ant") else _raw_point
    raw, raw_name = make_raw(env, first.actions.astype(np.float64))
    raw()  # warm-up
    steps = n * t
    rates: dict[str, list[float]] = {"raw": [], "sampler": []}
    cpu: dict[str, list[float]] = {"raw": [], "sampler": []}
    for k in range(args.rounds):
        for name in ("raw", "sampler"):
            w, c = time.perf_counter(), time.process_time()
            if name == "raw":
                raw()
            else:
                sampler.collect(policy, batch_seeds(0, k + 1, n), batch_generator(0, k + 1, 1))
            rates[name].append(steps / (time.perf_counter() - w))
            cpu[name].append(steps / (time.process_time() - c))
    env.close()
    print(f"{args.task}: {n} copies x {t} steps = {steps:,} samples per batch, {args.rounds} interleaved rounds")
    print(f"raw: {raw_name}")
    for name in rates:
        r = rates[name]
        print(f"{name:8s} {statistics.median(r):9.0f} steps/s wall (min {min(r):.0f}, max {max(r):.0f}), "
              f"{statistics.median(cpu[name]):9.0f} steps per CPU-s; "
              f"{steps / statistics.median(r):.3f} s per batch")
    print(f"sampler / raw: {100 * statistics.median(rates['sampler']) / statistics.median(rates['raw']):.1f} % wall, "
          f"{100 * statistics.median(cpu['sampler']) / statistics.median(cpu['raw']):.1f} % CPU")


if __name__ == "__main__":
    main()
