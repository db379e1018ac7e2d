"""Physics speed of the rllab ant (docs/specification.md §5.2): raw batched ``mj_step`` against the robot layer.

Usage: ``python benchmarks/bench_ant.py [--num-envs 200] [--threads 2] [--steps 20] [--rounds 30] [--vec-env]``.

Variants, each timed over ``--steps`` steps of all copies with uniform random torques in
[−150, 150] (drawn before timing), interleaved over ``--rounds`` rounds; the median wall-clock rate is
printed, and the rate per CPU-second of this process (``time.process_time``, all threads),
which other users of a shared machine disturb less:

- ``raw``: ``mujoco.batch.Batch(model, N, threads)``, write ``ctrl``, ``step()``; no resets,
  no sensors at the new state — the floor every other variant is measured against;
- ``raw-vel``: the same with ``step(stage=mjSTAGE_VEL)``, which makes MuJoCo's sensors
  current at the new state (the alternative to :class:`~spacerl.envs.ant.SubtreeCom`);
- ``raw-persistent-vel``: the same with ``persistent=True`` (one MjData per copy);
- ``robots``: :class:`~spacerl.envs.ant.AntRobots` — clip the actions, step, compute the
  subtree COM in numpy, build the observation, reset the fallen copies (as a task's
  vectorised env does);
- ``threads``: the same robot layer on the thread fallback (``backend="threads"``);
- with ``--vec-env``, the tasks' vectorised environments (``AntCircle``, ``AntGather``) via
  :func:`spacerl.tasks.make_vec_env`, resets included, and ``raw-walls``, the raw rate of the
  gather model (the arena's walls add contacts), which ``AntGather`` is to be compared with.
"""

from __future__ import annotations

import argparse
import statistics
import time
from collections.abc import Callable

import mujoco
import numpy as np

from spacerl.envs.ant import INIT_QPOS, AntRobots, ant_xml, batch_available


def _raw(num_envs: int, threads: int, persistent: bool, stage: int,
         walls: float | None = None) -> Callable[[np.ndarray], None]:
    from mujoco import batch

    model = mujoco.MjModel.from_xml_string(ant_xml(walls))
    b = batch.Batch(model, num_envs, threads, persistent=persistent)
    b.reset()
    b.qpos[:] = INIT_QPOS
    b.forward()
    ctrl = b.ctrl

    def step(a: np.ndarray) -> None:
        ctrl[:] = a
        b.step(stage=stage)

    return step


def _robots(num_envs: int, threads: int, backend: str) -> Callable[[np.ndarray], None]:
    robots = AntRobots(num_envs, nthread=threads, backend=backend)
    rng = np.random.default_rng(0)
    robots.reset(np.arange(num_envs), rng.standard_normal((num_envs, robots.reset_draws)))

    def step(a: np.ndarray) -> None:
        robots.step(robots.clip_actions(a, "bench"))
        robots.observation()
        done = np.flatnonzero(robots.fallen())
        if done.size:
            robots.reset(done, rng.standard_normal((done.size, robots.reset_draws)))

    return step


def _vec_env(task: str, num_envs: int) -> Callable[[np.ndarray], None]:
    from spacerl.tasks import make_vec_env

    env = make_vec_env(task, num_envs)
    env.reset(list(range(num_envs)))
    return env.step


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--num-envs", type=int, default=200)
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--steps", type=int, default=20, help="steps per timed segment")
    parser.add_argument("--rounds", type=int, default=30, help="segments per variant, interleaved")
    parser.add_argument("--vec-env", action="store_true", help="also time the AntCircle/AntGather VecEnvs")
    args = parser.parse_args()
    n, k = args.num_envs, args.threads
    variants: dict[str, Callable[[np.ndarray], None]] = {}
    if batch_available():
        variants["raw"] = _raw(n, k, False, int(mujoco.mjtStage.mjSTAGE_NONE))
        variants["raw-vel"] = _raw(n, k, False, int(mujoco.mjtStage.mjSTAGE_VEL))
        variants["raw-persistent-vel"] = _raw(n, k, True, int(mujoco.mjtStage.mjSTAGE_VEL))
        variants["robots"] = _robots(n, k, "batch")
    variants["threads"] = _robots(n, k, "threads")
    if args.vec_env:
        import os

        os.environ["SPACERL_PHYSICS_THREADS"] = str(k)
        variants["AntCircle"] = _vec_env("AntCircle", n)
        if batch_available():  # the gather model has walls: its own raw rate
            variants["raw-walls"] = _raw(n, k, False, int(mujoco.mjtStage.mjSTAGE_NONE), walls=7.0)
        variants["AntGather"] = _vec_env("AntGather", n)
    rng = np.random.default_rng(1)
    actions = rng.uniform(-150.0, 150.0, size=(args.steps, n, 8))
    rates: dict[str, list[float]] = {name: [] for name in variants}
    cpu: dict[str, list[float]] = {name: [] for name in variants}
    for step in variants.values():  # warm-up
        for a in actions[:10]:
            step(a)
    for _ in range(args.rounds):
        for name, step in variants.items():
            start, start_cpu = time.perf_counter(), time.process_time()
            for a in actions:
                step(a)
            rates[name].append(args.steps * n / (time.perf_counter() - start))
            cpu[name].append(args.steps * n / (time.process_time() - start_cpu))
    print(f"mujoco {mujoco.__version__}, {n} copies, {k} threads, {args.steps} steps x {args.rounds} rounds")
    print("wall-clock steps/s (median, min, max) and steps per CPU-second of this process (median)")
    for name, r in rates.items():
        ref = "raw-walls" if name in ("AntGather", "raw-walls") and "raw-walls" in rates else "raw"
        med, med_cpu = statistics.median(r), statistics.median(cpu[name])
        ratio = ""
        if ref in rates:
            base, base_cpu = statistics.median(rates[ref]), statistics.median(cpu[ref])
            ratio = f"{100 * med / base:6.1f} % / {100 * med_cpu / base_cpu:6.1f} % of {ref}"
        print(f"{name:20s} {med:8.0f} ({min(r):6.0f}, {max(r):6.0f}) steps/s  {med_cpu:8.0f} per CPU-s  {ratio}")


if __name__ == "__main__":
    main()
