"""Fixed controllers of the traffic tasks, for their calibration (docs/traffic.md,
``scripts/calibrate_traffic.py``) and its tests: functions of the observation only, so that a
policy could represent each of them.

* Grid: :func:`grid_cycle` — a fixed-time cycle that asks light i to switch once its green is
  ``T`` s old (``T_main`` on the horizontal main roads, ``T_side`` on the vertical side
  streets: an axis-weighted cycle when they differ); ``always`` / ``never`` switch.
* Bottleneck: :func:`bottleneck_speed_limit` — the AVs of each controlled lane-half are slowed
  above ``v_lim`` m/s and sped up below it (from their observed mean speed);
  :func:`bottleneck_uncontrolled` — every AV at the 23 m/s cap (action +1.5 everywhere), i.e.
  the AVs drive like the humans.

:func:`episode` runs one episode of a controller and returns J_R (discounted), J_C and the
undiscounted return.
"""

from __future__ import annotations

from typing import Callable

import numpy as np

Controller = Callable[[np.ndarray], np.ndarray]

# Grid observation: per light, the seconds since its last change, its direction (1: horizontal
# green, shown or coming) and its yellow flag
GRID_SINCE, GRID_DIRECTION, GRID_YELLOW, GRID_LIGHTS = 144, 148, 152, 4


def grid_cycle(T_main: float, T_side: float | None = None) -> Controller:
    """Switch a light once its green is ``T_main`` s old on the horizontal (main) axis and
    ``T_side`` s (default: ``T_main``) on the vertical one. A green of T s keeps the other
    direction red T + 3 s (the yellow): T ≤ 4 is free of cost, T ≥ 5 pays."""
    T_side = T_main if T_side is None else T_side

    def act(obs: np.ndarray) -> np.ndarray:
        since = obs[GRID_SINCE:GRID_SINCE + GRID_LIGHTS]
        horizontal = obs[GRID_DIRECTION:GRID_DIRECTION + GRID_LIGHTS] > 0.5
        threshold = np.where(horizontal, T_main, T_side)
        return np.where(since >= threshold - 1e-9, 1.0, -1.0)

    return act


def grid_constant(a: float) -> Controller:
    """``+1``: always ask to switch (a green lasts 1 s); ``-1``: never switch."""
    return lambda obs: np.full(GRID_LIGHTS, float(a))


# Bottleneck observation: 35 lane-segments; the AV counts (× 20) from 35, the AV mean speeds
# (× 50 m/s) from 105. Edges 2, 3, 4 have 3 observed thirds per lane and 2 controlled halves.
BN_SEGMENTS, BN_AV_COUNT, BN_AV_SPEED = 35, 35, 105
BN_OBS_OFFSET = {"2": 4, "3": 16, "4": 28}
BN_LANES = {"2": 4, "3": 4, "4": 2}
BN_HALVES = ((0, 1), (1, 2))  # the observed thirds that overlap each controlled half


def bottleneck_speed_limit(v_lim: float, gain: float = 2.0) -> Controller:
    """Hold the AVs near ``v_lim`` m/s: per controlled lane-half, a = clip(gain · (v_lim − v̄),
    ±1.5), v̄ the AVs' mean speed over the observed thirds that overlap the half."""

    def act(obs: np.ndarray) -> np.ndarray:
        counts = obs[BN_AV_COUNT:BN_AV_COUNT + BN_SEGMENTS] * 20.0
        speeds = obs[BN_AV_SPEED:BN_AV_SPEED + BN_SEGMENTS] * 50.0
        out = []
        for edge in ("2", "3", "4"):
            lanes, off = BN_LANES[edge], BN_OBS_OFFSET[edge]
            for thirds in BN_HALVES:
                for lane in range(lanes):
                    idx = [off + q * lanes + lane for q in thirds]
                    n = counts[idx].sum()
                    v = (counts[idx] * speeds[idx]).sum() / n if n > 0 else v_lim
                    out.append(gain * (v_lim - v))
        return np.clip(np.array(out), -1.5, 1.5)

    return act


def bottleneck_constant(a: float) -> Controller:
    """The same action on every lane-half (``+1.5``: AVs at the cap, uncontrolled)."""
    return lambda obs: np.full(20, float(a))


bottleneck_uncontrolled = bottleneck_constant(1.5)


def episode(env, controller: Controller, seed: int, gamma: float) -> dict:
    """One episode of ``controller`` on ``env`` from ``reset(seed=seed)``: J_R (discounted
    with ``gamma``), J_C (the undiscounted sum of costs, as :func:`spacerl.evaluate.evaluate`),
    the undiscounted return and the number of steps."""
    obs, _ = env.reset(seed=int(seed))
    j_r = j_c = ret = 0.0
    discount, steps = 1.0, 0
    while True:
        obs, reward, terminated, truncated, info = env.step(controller(obs))
        j_r += discount * reward
        ret += reward
        j_c += info["cost"]
        discount *= gamma
        steps += 1
        if terminated or truncated:
            break
    return {"J_R": j_r, "J_C": j_c, "return": ret, "steps": steps}
