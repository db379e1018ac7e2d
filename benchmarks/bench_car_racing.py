"""CarRacing: steps/s of Gymnasium's CarRacing-v3 and of spacerl/CarRacing-v0 side by side, and the
equivalence of the fast ``state_pixels`` renderer with Gymnasium's own pictures.

    python benchmarks/bench_car_racing.py [--steps 1000] [--repeats 3] [--episodes 4] [--episode-steps 400]
    python benchmarks/bench_car_racing.py --vec 8 --workers 2 --steps 300   # copies as training steps them

Speed: both environments (through ``gymnasium.make``, with their wrappers) step the same
actions from the same seeded track in alternation, ``--repeats`` runs of ``--steps`` steps each
from a reset (1000: a whole episode, its zoom-in included) after a warm-up; the best run of
each counts (the machine may be shared). The ratio is also given for the renderer alone (the same state drawn by both).

Equivalence: ``--episodes`` seeded episodes of ``--episode-steps`` steps with ``step_penalty=0.1``
(so that the score text is Gymnasium's); even episodes are driven by a random policy that holds
full gas, steers hard in bursts (grass, spins) and brakes, odd ones by a track follower that
brakes before sharp turns (hard turns and their kerbs); every ``--every``-th frame (the first 50, the
zoom-in, all of them) is drawn by both renderers from the same state: mean |Δ| over all values
and the share of values off by more than 16 grey levels, overall and for the worst frame.
"""

from __future__ import annotations

import argparse
import math
import time

import gymnasium as gym
import numpy as np

import spacerl  # noqa: F401  (registers spacerl/CarRacing-v0)
from spacerl.envs.car_racing import CarRacingEnv


def driver(rng: np.random.Generator):
    """A random driver: gas most of the time, hard steering in bursts, some braking."""
    state = {"steer": 0.0, "left": 0}

    def act(t: int) -> np.ndarray:
        if state["left"] <= 0:
            state["steer"] = float(rng.choice([-1.0, 0.0, 0.0, 1.0]))
            state["left"] = int(rng.integers(5, 30))
        state["left"] -= 1
        gas = 1.0 if rng.random() < 0.75 else 0.0
        brake = 0.2 if rng.random() < 0.12 else 0.0
        return np.array([state["steer"], gas, brake], dtype=np.float32)

    return act


def follower(env):
    """A slow track follower from the true car state: steers toward the centre line 4 points ahead,
    brakes before sharp turns (drives along the kerbs of hard turns)."""
    track = np.array([(x, y) for _, _, x, y in env.track])

    def act(t: int) -> np.ndarray:
        p = np.array(env.car.hull.position)
        i = int(np.argmin(((track - p) ** 2).sum(1)))
        tgt = track[(i + 4) % len(track)]
        ang = env.car.hull.angle
        fwd = np.array([-math.sin(ang), math.cos(ang)])
        d = tgt - p
        err = math.atan2(fwd[0] * d[1] - fwd[1] * d[0], fwd @ d)  # > 0: the target is to the left
        ahead = track[(i + 12) % len(track)] - tgt
        turn = abs(math.atan2(d[0] * ahead[1] - d[1] * ahead[0], d @ ahead))
        speed = float(np.hypot(*env.car.hull.linearVelocity))
        brake = 0.2 if (turn > 0.5 and speed > 30) else 0.0
        return np.array([-np.clip(3 * err, -1, 1), 0.0 if brake or speed > 45 else 1.0, brake])

    return act


def bench_speed(steps: int, repeats: int, seed: int = 0) -> dict:
    gym_env = gym.make("CarRacing-v3")
    our_env = gym.make("spacerl/CarRacing-v0")
    rng = np.random.default_rng(seed)
    act = driver(rng)
    actions = [act(t) for t in range(steps)]
    best = {"gymnasium": 0.0, "spacerl": 0.0}
    for env in (gym_env, our_env):  # warm-up (numba's cache, pygame's font)
        env.reset(seed=seed)
        for a in actions[:20]:
            env.step(a)
    for _ in range(repeats):
        for name, env in (("gymnasium", gym_env), ("spacerl", our_env)):
            env.reset(seed=seed)
            t0 = time.perf_counter()
            for a in actions:
                _, _, term, trunc, _ = env.step(a)
                if term or trunc:
                    env.reset(seed=seed)
            best[name] = max(best[name], steps / (time.perf_counter() - t0))
    # the renderers alone, on one state
    env = CarRacingEnv(step_penalty=0.1)
    env.reset(seed=seed)
    for a in actions[:60]:
        env.step(a)
    render = {"gymnasium": np.inf, "spacerl": np.inf}
    for _ in range(repeats):
        t0 = time.perf_counter()
        for _ in range(20):
            env.gymnasium_state_pixels()
        render["gymnasium"] = min(render["gymnasium"], (time.perf_counter() - t0) / 20)
        t0 = time.perf_counter()
        for _ in range(200):
            env.fast_state_pixels()
        render["spacerl"] = min(render["spacerl"], (time.perf_counter() - t0) / 200)
    return {"steps_per_s": best, "render_s": render}


def bench_equivalence(episodes: int, episode_steps: int, every: int, seed0: int = 0, supersample: int = 4) -> dict:
    means, offs = [], []
    for ep in range(episodes):
        env = CarRacingEnv(step_penalty=0.1, supersample=supersample)
        env.reset(seed=seed0 + ep)
        act = driver(np.random.default_rng(seed0 + ep)) if ep % 2 == 0 else follower(env)
        for t in range(episode_steps):
            if t < 50 or t % every == 0:
                d = np.abs(env.fast_state_pixels().astype(np.int16) - env.gymnasium_state_pixels().astype(np.int16))
                means.append(float(d.mean()))
                offs.append(float((d > 16).mean()))
            _, _, term, trunc, _ = env.step(act(t))
            if term or trunc:
                break
        env.close()
    means, offs = np.array(means), np.array(offs)
    return {"frames": len(means), "mean_abs": means.mean(), "off16": offs.mean(), "worst_mean_abs": means.max(),
            "worst_off16": offs.max()}


def _step_own_copies(vec, heartbeat, seeds, steps: int, seed: int) -> float:
    """In a worker: reset its copies and step them ``steps`` times with random actions (no message
    per step); returns the seconds the steps took there."""
    rng = np.random.default_rng(seed)
    vec.reset(seeds)
    t0 = time.perf_counter()
    for t in range(steps):
        if t % 50 == 0:
            heartbeat()
        vec.step(rng.uniform(-1, 1, (vec.num_envs, 3)))
    return time.perf_counter() - t0


def bench_vec(num_envs: int, steps: int, workers: int, seed: int = 0) -> dict:
    """Steps/s of ``num_envs`` copies as training steps them: Gymnasium's CarRacing-v3 alone (one
    copy, the reference), then ``make_vec_env("CarRacing", num_envs)`` in this process and in
    ``workers`` worker processes — stepped with random actions (in the workers both through a
    message per step and by each worker stepping its own copies, resets included), and sampling a
    batch of ``steps`` steps per copy with Table 1's CNN policy (the sampler; in the workers, each
    samples its own copies' batch)."""
    import torch

    from spacerl.policies import policy_for_spaces
    from spacerl.sampling import Sampler, batch_generator, batch_seeds
    from spacerl.tasks import make_vec_env

    out = {}
    gym_env = gym.make("CarRacing-v3")
    act = driver(np.random.default_rng(seed))
    actions = [act(t) for t in range(steps)]
    gym_env.reset(seed=seed)
    t0 = time.perf_counter()
    for a in actions:
        _, _, term, trunc, _ = gym_env.step(a)
        if term or trunc:
            gym_env.reset()
    out["gymnasium, 1 copy"] = steps / (time.perf_counter() - t0)
    gym_env.close()
    torch.manual_seed(0)
    rng = np.random.default_rng(seed)
    for w in (None, workers):
        env = make_vec_env("CarRacing", num_envs, workers=w)
        where = "this process" if not w else f"{w} workers"
        policy = policy_for_spaces(env.observation_space, env.action_space)
        env.reset(list(range(num_envs)))
        for _ in range(10):  # warm-up (numba, the workers' first frames)
            env.step(rng.uniform(-1, 1, (num_envs, 3)))
        t0 = time.perf_counter()
        for _ in range(steps):
            env.step(rng.uniform(-1, 1, (num_envs, 3)))
        out[f"{num_envs} copies, {where}, env.step (random actions)"] = num_envs * steps / (time.perf_counter() - t0)
        if w:  # each worker steps its own copies: the environment's rate on the workers' cores, no messages
            blocks = env.blocks
            env.call_in_workers(_step_own_copies, [([int(i) for i in b], 10, seed + k) for k, b in enumerate(blocks)])
            took = env.call_in_workers(_step_own_copies, [([int(i) for i in b], steps, seed + k)
                                                          for k, b in enumerate(blocks)])
            # the workers step side by side: the slowest one's stepping time (after its resets)
            out[f"{num_envs} copies, {where}, each stepping its own (random actions)"] = num_envs * steps / max(took)
        sampler = Sampler(env, steps, in_workers=bool(w))
        t0 = time.perf_counter()
        sampler.collect(policy, batch_seeds(seed, 0, num_envs), batch_generator(seed, 0, 1))
        out[f"{num_envs} copies, {where}, sampler with the CNN policy"] = num_envs * steps / (time.perf_counter() - t0)
        env.close()
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=1000, help="steps per timed run (1000: a whole episode)")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--episodes", type=int, default=4)
    ap.add_argument("--episode-steps", type=int, default=400)
    ap.add_argument("--every", type=int, default=5, help="after the first 50 frames, compare every N-th")
    ap.add_argument("--supersample", type=int, default=4)
    ap.add_argument("--skip-speed", action="store_true")
    ap.add_argument("--skip-equivalence", action="store_true")
    ap.add_argument("--vec", type=int, default=0, help="only time N copies as training steps them (bench_vec)")
    ap.add_argument("--workers", type=int, default=2, help="worker processes for --vec")
    args = ap.parse_args()
    if args.vec:
        rates = bench_vec(args.vec, args.steps, args.workers)
        ref = rates["gymnasium, 1 copy"]
        for name, r in rates.items():
            print(f"{name:60s} {r:8.0f} steps/s  {r / ref:6.1f}x Gymnasium")
        return
    if not args.skip_speed:
        s = bench_speed(args.steps, args.repeats)
        g, o = s["steps_per_s"]["gymnasium"], s["steps_per_s"]["spacerl"]
        print(f"steps/s (best of {args.repeats} runs of {args.steps} steps): Gymnasium CarRacing-v3 {g:.0f}, "
              f"spacerl/CarRacing-v0 {o:.0f}: {o / g:.1f}x")
        rg, ro = s["render_s"]["gymnasium"], s["render_s"]["spacerl"]
        print(f"state_pixels alone: Gymnasium {rg * 1e3:.2f} ms, fast {ro * 1e3:.3f} ms: {rg / ro:.0f}x")
    if not args.skip_equivalence:
        e = bench_equivalence(args.episodes, args.episode_steps, args.every, supersample=args.supersample)
        print(f"equivalence over {e['frames']} frames of {args.episodes} episodes: mean |d| {e['mean_abs']:.3f} "
              f"(worst frame {e['worst_mean_abs']:.3f}), values off by > 16: {100 * e['off16']:.3f} % "
              f"(worst frame {100 * e['worst_off16']:.3f} %)")


if __name__ == "__main__":
    main()
