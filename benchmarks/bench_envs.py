"""Sampling speed of the vectorised point tasks (docs/specification.md §5.2–§5.4): env steps per second.

Usage: ``python benchmarks/bench_envs.py [--num-envs 1000] [--steps 200]``. Uniform random
actions, drawn before timing; automatic resets included.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from spacerl.envs.circle import PointCircleVecEnv
from spacerl.envs.gather import PointGatherVecEnv


def bench(env_cls, num_envs: int, steps: int, seed: int = 0) -> float:
    """Env steps per second of ``env_cls(num_envs)`` over ``steps`` vector steps."""
    env = env_cls(num_envs)
    rng = np.random.default_rng(seed)
    low, high = env.action_space.low, env.action_space.high
    actions = rng.uniform(low, high, size=(steps, num_envs, len(low)))
    env.reset(list(range(seed, seed + num_envs)))
    for a in actions[:5]:  # warm-up
        env.step(a)
    start = time.perf_counter()
    for a in actions:
        env.step(a)
    elapsed = time.perf_counter() - start
    return steps * num_envs / elapsed


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--num-envs", type=int, default=1000)
    parser.add_argument("--steps", type=int, default=200)
    args = parser.parse_args()
    for name, cls in [("PointCircle", PointCircleVecEnv), ("PointGather", PointGatherVecEnv)]:
        rate = bench(cls, args.num_envs, args.steps)
        print(f"{name:12s} num_envs={args.num_envs}: {rate:10.0f} env-steps/s "
              f"({50_000 / rate:.3f} s per 50,000 samples)")


if __name__ == "__main__":
    main()
