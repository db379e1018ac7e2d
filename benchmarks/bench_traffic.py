"""Speed of the SUMO traffic tasks and of the process-parallel VecEnv (issue 10).

Three measurements, each printed as one line (``--out FILE`` appends them as markdown):

* ``sim``: libsumo simulation steps per second of each network alone (``simulationStep``
  only, the tasks' traffic, no observation, no control, one process), in whole episodes from
  an empty network;
* ``vec``: the environment's steps per second through :class:`SubprocVecEnv` with one copy
  per worker, 1 and 2 workers (uniform random actions, automatic resets included), and at
  the task's default of 25 copies;
* ``user``: a user's environment, Gymnasium's Hopper-v5 with a velocity cost
  (``info['cost'] = 1[x velocity > 1]``), trained through ``spacerl.train(factory,
  env_workers=N)`` for a few TRPO updates: sampling seconds per update with 1 and 2 workers,
  the policy acting in this process (``sampling=parent``) or in the workers (``sampling=workers``).

Usage: ``python benchmarks/bench_traffic.py [--only sim,vec,user] [--steps 2000] [--out FILE]``.
Seconds per SPACE update are measured with ``spacerl bench`` (see docs/benchmarks.md).
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time

import gymnasium as gym
import numpy as np

from spacerl.envs.subproc import SubprocVecEnv
from spacerl.envs.traffic.base import RESTART_ON
from spacerl.envs.traffic.bottleneck import BottleneckEnv
from spacerl.envs.traffic.grid import GridEnv

TASKS = {"Grid": GridEnv, "Bottleneck": BottleneckEnv}


def load() -> str:
    return "load average " + ", ".join(f"{x:.1f}" for x in os.getloadavg())


def bench_sim(name: str, steps: int) -> float:
    """simulationStep calls per second of the task's network and traffic, nothing else: whole
    episodes (the horizon, plus the bottleneck's warm-up) from an empty network, reset by
    ``load()`` (included), no control."""
    env = TASKS[name]()
    per_episode = env.horizon + getattr(env, "warmup", 0)
    done, elapsed, seed = 0, 0.0, 0
    while done < steps:
        start = time.perf_counter()
        env._load(seed)
        for _ in range(min(per_episode, steps - done)):
            env.sim.simulationStep()
        elapsed += time.perf_counter() - start
        done, seed = done + min(per_episode, steps - done), seed + 1
    env.close()
    return done / elapsed


def bench_vec(name: str, copies: int, workers: int, steps: int) -> float:
    """Env steps per second of ``copies`` copies in ``workers`` processes."""
    vec = SubprocVecEnv(TASKS[name], copies, workers=workers, restart_on=RESTART_ON)
    rng = np.random.default_rng(0)
    low, high = vec.action_space.low, vec.action_space.high
    vec.reset(list(range(copies)))
    for _ in range(3):
        vec.step(rng.uniform(low, high, (copies, len(low))))
    n = max(1, steps // copies)
    actions = rng.uniform(low, high, (n, copies, len(low)))
    start = time.perf_counter()
    for a in actions:
        vec.step(a)
    rate = n * copies / (time.perf_counter() - start)
    vec.close()
    return rate


class VelocityCost(gym.Wrapper):
    """Hopper-v5 with a velocity constraint: cost 1 when the forward velocity exceeds 1 m/s."""

    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(action)
        info["cost"] = float(info.get("x_velocity", 0.0) > 1.0)
        return obs, reward, terminated, truncated, info


def hopper() -> gym.Env:
    return VelocityCost(gym.make("Hopper-v5"))


def bench_user(workers: int, batch: int, updates: int, sampling: str = "parent") -> float:
    """Mean sampling seconds per update of TRPO on the Hopper factory (the first update left out),
    with the policy acting in this process (``parent``) or in the workers (``workers``)."""
    import spacerl

    with tempfile.TemporaryDirectory() as tmp:
        result = spacerl.train(hopper, algo="trpo", run_dir=os.path.join(tmp, "run"), updates=updates, batch_size=batch,
                               env_workers=workers, sampling=sampling, num_envs=16, progress=False,
                               verbose=False, tensorboard=False)
    rows = result.rows[1:] if len(result.rows) > 1 else result.rows
    return float(np.mean([float(r["sample_seconds"]) for r in rows]))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--only", default="sim,vec,user")
    ap.add_argument("--steps", type=int, default=2000, help="env steps per measurement (default 2000)")
    ap.add_argument("--user-batch", type=int, default=16000)
    ap.add_argument("--user-updates", type=int, default=3)
    ap.add_argument("--out", default=None, help="append the results as markdown lines to this file")
    args = ap.parse_args()
    only = set(args.only.split(","))
    lines = [f"machine: {os.cpu_count()} cores, {load()} at the start"]
    if "sim" in only:
        for name in TASKS:
            rate = bench_sim(name, args.steps)
            lines.append(f"sim {name}: {rate:,.0f} libsumo steps/s ({1e3 / rate:.3f} ms per step)")
    if "vec" in only:
        for name in TASKS:
            for copies, workers in ((1, 1), (2, 2), (25, 25)):
                rate = bench_vec(name, copies, workers, args.steps)
                lines.append(f"vec {name}: {copies} copies in {workers} worker(s): {rate:,.0f} env steps/s")
    if "user" in only:
        for sampling in ("parent", "workers"):
            secs = {w: bench_user(w, args.user_batch, args.user_updates, sampling) for w in (1, 2)}
            for w, s in secs.items():
                lines.append(f"user Hopper-v5 (velocity cost), 16 copies, sampling={sampling}, env_workers={w}: "
                             f"{s:.2f} s sampling per {args.user_batch:,} samples ({args.user_batch / s:,.0f} steps/s)")
            lines.append(f"user speed-up of 2 workers over 1 (sampling={sampling}): {secs[1] / secs[2]:.2f}x")
    lines.append(f"{load()} at the end")
    for line in lines:
        print(line, flush=True)
    if args.out:
        with open(args.out, "a") as f:
            f.write("".join(f"    {line}\n" for line in lines))


if __name__ == "__main__":
    main()
