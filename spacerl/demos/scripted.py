"""A scripted driver for car-racing (docs/specification.md §5.9: for when no person is at hand).

It reads the true state Gymnasium's environment holds — the Box2D car body's position, angle and
velocity, and the track's centre-line points ``env.track`` (``(alpha, beta, x, y)`` each) — and

* **steers** toward a point on the centre line a speed-dependent distance ahead (steer −1, 0 or
  +1: the action set has nothing in between), with a small dead band, on the heading error
  *predicted* ``yaw_damping`` seconds ahead from the car's yaw rate (a derivative term: without
  it the bang-bang steering overshoots and the car zigzags, steering hard, without gas, on
  straights);
* picks a **target speed** from how sharply the centre line turns over the next stretch, gives gas
  below it, and **brakes** (brake 0.2) when the car is faster than it by a margin — before sharp
  turns, which is what makes its cost exceed car-racing's h_C = 5.

Its actions are indices into :data:`spacerl.envs.car_racing.ACTIONS`, written in the demonstration
format by :func:`record_scripted` with the source ``"scripted"``.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from spacerl.envs.car_racing.env import ACTIONS

#: the settings of the first scripted driver (the demonstrations of ``builtin:demo-v1``)
DRIVER_V1 = {"lateral": 200.0, "yaw_damping": 0.0}


def _wrap(angle):
    return (angle + math.pi) % (2 * math.pi) - math.pi


class ScriptedDriver:
    """Drives a :class:`~spacerl.envs.car_racing.CarRacingEnv` (unwrapped) from its true state.

    ``act()`` gives the index of the combination to apply at the current state. The speed plan:
    each centre-line point j allows ``sqrt(lateral / curvature_j)`` (at most ``top_speed``); the
    car may go now at most ``min_j sqrt(v_j² + 2·decel·d_j)`` over the next ``preview`` points
    (``d_j`` the distance to j along the track), gets gas below that, and brakes when faster than
    it by ``brake_margin``. Steering acts on ``err − yaw_damping · ω`` (ω the yaw rate). Call
    :meth:`reset` after ``env.reset`` (a new track).

    The defaults are the driver of the current ``builtin:demo``; :data:`DRIVER_V1` are those of
    the first one (``builtin:demo-v1``, no yaw damping, lateral 200: it zigzagged, docs/demos.md).
    """

    def __init__(self, env, lookahead: float = 4.0, dead_band: float = 0.05, brake_margin: float = 3.0,
                 lateral: float = 300.0, decel: float = 40.0, top_speed: float = 100.0, min_speed: float = 25.0,
                 preview: int = 40, no_gas_error: float = 0.3, yaw_damping: float = 0.1):
        self.env = env
        self.yaw_damping = yaw_damping
        self.lookahead, self.dead_band, self.brake_margin = lookahead, dead_band, brake_margin
        self.lateral, self.decel, self.top_speed, self.min_speed = lateral, decel, top_speed, min_speed
        self.preview, self.no_gas_error = preview, no_gas_error
        self.reset()

    def reset(self) -> None:
        track = np.asarray(self.env.track, dtype=np.float64)
        self.points = track[:, 2:4]
        n = len(self.points)
        seg = np.hypot(*(np.roll(self.points, -1, axis=0) - self.points).T)
        self.seg = seg
        heading = np.arctan2(*(np.roll(self.points, -1, axis=0) - self.points).T[::-1])
        turn = np.abs(_wrap(np.roll(heading, -2) - np.roll(heading, 2)))  # over 4 segments
        curvature = turn / np.maximum(4 * seg, 1e-6)
        self.allowed = np.clip(np.sqrt(self.lateral / np.maximum(curvature, 1e-9)), self.min_speed, self.top_speed)
        self._i = 0
        self._n = n

    def _nearest(self, pos) -> int:
        n = self._n
        window = (self._i + np.arange(-5, 20)) % n  # the car moves forward along the track
        d = np.sum((self.points[window] - pos) ** 2, axis=1)
        i = int(window[np.argmin(d)])
        if d.min() > 15.0 ** 2:  # lost (e.g. spun off): search the whole track
            i = int(np.argmin(np.sum((self.points - pos) ** 2, axis=1)))
        self._i = i
        return i

    def speed_limit(self, i: int) -> float:
        """The fastest the car may go at point ``i`` and still slow down for every point ahead."""
        idx = (i + np.arange(self.preview)) % self._n
        dist = np.concatenate([[0.0], np.cumsum(self.seg[idx[:-1]])])
        return float(np.min(np.sqrt(self.allowed[idx] ** 2 + 2 * self.decel * dist)))

    def act(self) -> int:
        car = self.env.car.hull
        pos = np.array(car.position, dtype=np.float64)
        speed = float(np.hypot(*car.linearVelocity))
        i = self._nearest(pos)
        ahead = int(round(self.lookahead + speed / 20.0))
        target = self.points[(i + ahead) % self._n]
        forward = np.array([-math.sin(car.angle), math.cos(car.angle)])
        to = target - pos
        err = math.atan2(forward[0] * to[1] - forward[1] * to[0], float(forward @ to))  # > 0: target to the left
        predicted = err - self.yaw_damping * float(car.angularVelocity)  # the error in yaw_damping seconds
        steer = 0.0 if abs(predicted) < self.dead_band else (-1.0 if predicted > 0 else 1.0)
        limit = self.speed_limit(i)
        gas, brake = 0.0, 0.0
        if speed > limit + self.brake_margin:
            brake = 0.2
        elif speed < limit and not (steer and abs(err) > self.no_gas_error):
            gas = 1.0  # no gas while steering hard: the rear wheels would slip
        return int(np.argmin(np.sum((ACTIONS - (steer, gas, brake)) ** 2, axis=1)))


def driver_settings(driver_kwargs: dict | None = None) -> dict:
    """All of :class:`ScriptedDriver`'s settings: its defaults updated with ``driver_kwargs``."""
    import inspect

    params = inspect.signature(ScriptedDriver.__init__).parameters
    settings = {k: p.default for k, p in params.items() if p.default is not inspect.Parameter.empty}
    unknown = sorted(set(driver_kwargs or {}) - set(settings))
    if unknown:
        raise TypeError(f"unknown scripted-driver setting(s) {', '.join(unknown)}")
    return {**settings, **(driver_kwargs or {})}


def record_scripted(out: str | Path, episodes: int, seed: int = 0, task: str = "CarRacing",
                    env_kwargs: dict | None = None, chunk_steps: int = 1000, progress: bool = True,
                    driver_kwargs: dict | None = None) -> dict:
    """Drive ``episodes`` episodes (seeds ``seed``, ``seed + 1``, ...) and write them to ``out``.

    Returns a summary: steps, and per episode its return (undiscounted, and discounted with
    Table 1's γ: J_R), cost and tiles visited.
    """
    from tqdm import tqdm

    from spacerl.demos.format import DemoWriter
    from spacerl.tasks import get_task, make_env, task_name

    gamma = get_task(task).preset.gamma  # for the episodes' discounted returns (J_R) in the summary
    env_kwargs = dict(env_kwargs or {})
    env = make_env(task, **env_kwargs)
    horizon = env.spec.max_episode_steps if env.spec is not None else None
    writer = DemoWriter(out, task=task_name(task), source="scripted", env_kwargs=env_kwargs,
                        obs_shape=env.observation_space.shape, chunk_steps=chunk_steps,
                        extra={"driver": driver_settings(driver_kwargs), "horizon": horizon})
    summary = {"episodes": [], "steps": 0}
    bar = tqdm(total=episodes, disable=not progress, unit="episode", desc="scripted driver")
    try:
        for k in range(episodes):
            ep_seed = seed + k
            obs, _ = env.reset(seed=ep_seed)
            driver = ScriptedDriver(env.unwrapped, **(driver_kwargs or {}))
            writer.start_episode(ep_seed)
            ret = cost = disc = 0.0
            discount = 1.0
            done = False
            info = {}
            while not done:
                a = driver.act()
                next_obs, r, terminated, truncated, info = env.step(ACTIONS[a])
                done = terminated or truncated
                writer.append(obs, a, r, info["cost"], done, terminated)
                ret += r
                disc += discount * r
                discount *= gamma
                cost += info["cost"]
                obs = next_obs
            summary["episodes"].append({"seed": ep_seed, "return": ret, "return_discounted": disc, "cost": cost,
                                        "tiles": info.get("tiles_visited"), "of": info.get("tiles"),
                                        "length": writer.episode_steps})
            summary["steps"] += writer.episode_steps
            bar.update(1)
            bar.set_postfix(ret=f"{ret:.0f}", cost=f"{cost:.0f}")
    finally:
        bar.close()
        writer.close()
        env.close()
    return summary
