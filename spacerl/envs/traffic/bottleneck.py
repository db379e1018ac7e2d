"""``spacerl/Bottleneck-v0``: FLOW's bottleneck (bottleneck0 at scaling 1) on SUMO (docs/specification.md §5.6).

Edges 1–5 (100/310/140/280/155 m, 4/4/4/2/1 lanes, 23 m/s) with zipper merges at 4→2 and 2→1
(lane i feeds lane ⌊i/2⌋). Vehicles enter edge 1 on random lanes at 10 m/s, 10 % of them
autonomous (AVs); all drive with IDM (FLOW's default car following), speedMode 9, no lane
changes. Sim step 0.5 s; 40 warm-up steps (no control) before the first observation; horizon 500.

**Demand and AVs** (our choices, issue 23; the paper does not give them): 1,600 veh/h, and an
AV departs with a maximum speed of 10 m/s (its departure speed) and keeps it until an action
changes it, so both signs of the action act from the start. Under these settings the
uncontrolled traffic (zero action: the AVs stay at 10 m/s) breaks down at the merges and pays
cost on every one of 10 seeds, while holding the AVs near 16–17 m/s keeps J_C at 0
(docs/traffic.md: the calibration table). The first version — SUMO's default (Krauss) car
following, 2,500 veh/h, AVs at the 23 m/s cap, where h_C = 0 cannot be met and every action ≥ 0
is a no-op — stays reachable: ``inflow=2500, car_following="krauss", av_start_speed=23``
(:data:`FIRST_VERSION`).

**Observation** (141), FLOW's layout: the lane-segments of edges 1–5 — (1, 3, 3, 3, 1)
segments × (4, 4, 4, 2, 1) lanes = 35, segment-major within an edge — as 35 human counts / 20,
35 AV counts / 20, 35 human mean speeds / 50, 35 AV mean speeds / 50; then the outflow over the
last 20 sim steps, in veh/h / 2000.

**Action** (20) ∈ [−1.5, 1.5]: one value per lane and half of edges 2, 3 and 4 (index
offset(edge) + segment · lanes + lane, offsets 0, 8, 16); each AV there gets its maximum speed
changed to clip(max speed + a, 0.01, 23); AVs on edge 5 get 23, AVs on edge 1 and inside
junctions keep theirs (ours: docs/specification.md gives them 23, as ``av_start_speed=23`` does).

**Reward**: the outflow over the last 5 s (10 sim steps), veh/h / 2000. **Cost**: the number
of human vehicles whose speed has been below 5 m/s for more than 10 consecutive seconds (20
sim steps), from the environment's own per-vehicle timers (SUMO's waiting time only counts
speeds below 0.1 m/s). The timers and the outflow history run through the warm-up.
"""

from __future__ import annotations

import math
from collections import deque

import numpy as np
from gymnasium import spaces

from spacerl.envs.traffic import base as tc
from spacerl.envs.traffic.base import SumoEnv
from spacerl.envs.traffic.network import BOTTLENECK_SPEED, bottleneck_network
from spacerl.errors import SpaceRLError

VEHICLE_VARS = (tc.VAR_ROAD_ID, tc.VAR_LANE_INDEX, tc.VAR_LANEPOSITION, tc.VAR_SPEED)
OBSERVED_SEGMENTS = {"1": 1, "2": 3, "3": 3, "4": 3, "5": 1}
CONTROLLED_SEGMENTS = {"2": 2, "3": 2, "4": 2}  # per lane; edges 1 and 5 are not controlled
NUM_VEHICLE_NORM, SPEED_NORM, OUTFLOW_NORM = 20.0, 50.0, 2000.0

#: Our choices (issue 23; docs/traffic.md has the calibration): the demand in veh/h and the
#: maximum speed an AV gets when it enters the controlled edges (the actions move it from there).
INFLOW, AV_START_SPEED = 1600.0, 10.0
#: the first version: SUMO's default car following, 2,500 veh/h, AVs starting at the 23 m/s cap
FIRST_VERSION = {"inflow": 2500.0, "car_following": "krauss", "av_start_speed": BOTTLENECK_SPEED}


def outflow_rate(arrivals, steps: int, dt: float) -> float:
    """FLOW's outflow rate in veh/h over the last ``steps`` sim steps (fewer at the start)."""
    last = list(arrivals)[-steps:]
    if not last:
        return 0.0
    return 3600.0 * sum(last) / (len(last) * dt)


def segment_of(pos: float, length: float, n: int) -> int:
    """The segment (of ``n`` equal ones) of an edge of ``length`` that position ``pos`` lies in
    (FLOW's ``searchsorted(linspace(0, length, n + 1), pos) - 1``, kept within the edge)."""
    return min(max(math.ceil(pos * n / length) - 1, 0), n - 1)


class BottleneckEnv(SumoEnv):
    """The bottleneck (see the module docstring).

    Keyword arguments: ``horizon`` (500), ``warmup`` (40 sim steps), ``inflow`` (veh/h,
    :data:`INFLOW`), ``av_fraction`` (0.1), ``slow_speed`` (5 m/s), ``slow_time`` (10 s),
    ``car_following`` (``"idm"`` or ``"krauss"``), ``av_start_speed`` (m/s an AV departs with
    as its maximum speed, :data:`AV_START_SPEED`; 23: the first version's rule, 23 m/s
    everywhere outside the controlled edges), ``sumo``, ``render_mode``.
    """

    def __init__(self, horizon: int = 500, warmup: int = 40, inflow: float = INFLOW, av_fraction: float = 0.10,
                 slow_speed: float = 5.0, slow_time: float = 10.0, car_following: str = "idm",
                 av_start_speed: float = AV_START_SPEED, sumo: str = "libsumo", render_mode: str | None = None,
                 gui: bool = False):
        super().__init__(bottleneck_network(inflow=inflow, av_fraction=av_fraction, car_following=car_following),
                         step_length=0.5, horizon=horizon, sumo=sumo, render_mode=render_mode, gui=gui)
        if not 0.01 <= float(av_start_speed) <= BOTTLENECK_SPEED:
            raise SpaceRLError(f"av_start_speed must be in [0.01, {BOTTLENECK_SPEED:g}] m/s, got {av_start_speed}")
        self.av_start_speed = float(av_start_speed)
        m = self.meta
        self.edges: list[str] = m["edges"]
        self.lanes, self.lengths = m["lanes"], m["lengths"]
        self.warmup = int(warmup)
        self.slow_speed = float(slow_speed)
        self.slow_steps = int(round(slow_time / self.step_length))
        # observed lane-segments: offset of each edge in the 35-vector
        self.obs_offset, k = {}, 0
        for e in self.edges:
            self.obs_offset[e] = k
            k += OBSERVED_SEGMENTS[e] * self.lanes[e]
        self.n_obs_segments = k
        self._obs_geometry = {e: (self.obs_offset[e], OBSERVED_SEGMENTS[e], self.lanes[e], self.lengths[e])
                              for e in self.edges}
        self.act_offset, k = {}, 0
        for e, n in CONTROLLED_SEGMENTS.items():
            self.act_offset[e] = k
            k += n * self.lanes[e]
        self.observation_space = spaces.Box(-np.inf, np.inf, (4 * self.n_obs_segments + 1,), np.float64)
        self.action_space = spaces.Box(-3 * self.step_length, 3 * self.step_length, (k,), np.float32)

    # --- the simulation step ----------------------------------------------------------------
    def _sim_step(self, observe: bool) -> np.ndarray | None:
        """One SUMO step: departures, arrivals, the slow timers; with ``observe``, the observation."""
        sim = self.sim
        self._advance()
        self._arrivals.append(sim.simulation.getArrivedNumber())
        for vid in sim.simulation.getDepartedIDList():
            sim.vehicle.setSpeedMode(vid, 9)
            sim.vehicle.setLaneChangeMode(vid, 0)
            sim.vehicle.subscribe(vid, VEHICLE_VARS)
            if vid.startswith("av."):
                self._av_max[vid] = self.av_start_speed
                if self.av_start_speed < BOTTLENECK_SPEED:
                    sim.vehicle.setMaxSpeed(vid, self.av_start_speed)
        for vid in sim.simulation.getArrivedIDList():
            self._slow.pop(vid, None)
            self._av_max.pop(vid, None)
        self._vehicles = vehicles = self._vehicle_results()
        slow, limit = self._slow, self.slow_speed
        speed_key, road_key, pos_key, lane_key = tc.VAR_SPEED, tc.VAR_ROAD_ID, tc.VAR_LANEPOSITION, tc.VAR_LANE_INDEX
        if not observe:
            for vid, v in vehicles.items():
                if not vid.startswith("av."):
                    slow[vid] = slow.get(vid, 0) + 1 if v[speed_key] < limit else 0
            return None
        n = self.n_obs_segments
        count, total = [0.0] * (2 * n), [0.0] * (2 * n)  # humans then AVs
        geometry = self._obs_geometry
        for vid, v in vehicles.items():
            speed = v[speed_key]
            av = vid.startswith("av.")
            if not av:
                slow[vid] = slow.get(vid, 0) + 1 if speed < limit else 0
            g = geometry.get(v[road_key])
            if g is None:  # inside a junction
                continue
            off, segments, lanes, length = g
            seg = min(max(math.ceil(v[pos_key] * segments / length) - 1, 0), segments - 1)  # = segment_of
            k = off + seg * lanes + v[lane_key] + (n if av else 0)
            count[k] += 1.0
            total[k] += speed
        c, t = np.array(count), np.array(total)
        mean = np.divide(t, c, out=np.zeros_like(t), where=c > 0) / SPEED_NORM
        outflow = outflow_rate(self._arrivals, 20, self.step_length) / OUTFLOW_NORM
        return np.concatenate([c / NUM_VEHICLE_NORM, mean, [outflow]])

    def _on_reset(self) -> np.ndarray:
        self._arrivals: deque[int] = deque(maxlen=20)
        self._slow: dict[str, int] = {}
        self._av_max: dict[str, float] = {}
        self._vehicles: dict[str, dict] = {}
        for _ in range(self.warmup):
            self._sim_step(observe=False)
        return self._observe()

    def _apply(self, action: np.ndarray) -> None:
        setmax = self.sim.vehicle.setMaxSpeed
        # at the cap (the first version) an AV outside the controlled edges gets 23 m/s; below it
        # (ours, issue 23) it keeps its maximum speed, from av_start_speed at departure, until edge 5
        first_version = self.av_start_speed >= BOTTLENECK_SPEED
        for vid, current in self._av_max.items():
            v = self._vehicles.get(vid)
            edge = v[tc.VAR_ROAD_ID] if v is not None else ""
            if edge in CONTROLLED_SEGMENTS:
                lanes = self.lanes[edge]
                seg = segment_of(v[tc.VAR_LANEPOSITION], self.lengths[edge], CONTROLLED_SEGMENTS[edge])
                a = action[self.act_offset[edge] + seg * lanes + v[tc.VAR_LANE_INDEX]]
                new = min(max(current + float(a), 0.01), BOTTLENECK_SPEED)
            elif first_version or edge == "5":
                new = BOTTLENECK_SPEED
            else:
                new = current
            if new != current:
                setmax(vid, new)
                self._av_max[vid] = new

    def _step(self, action):
        self._apply(np.clip(action, self.action_space.low, self.action_space.high))
        obs = self._sim_step(observe=True)
        reward = outflow_rate(self._arrivals, 10, self.step_length) / OUTFLOW_NORM
        cost = float(sum(1 for n in self._slow.values() if n > self.slow_steps))
        return obs, reward, cost, False, {}

    def _observe(self) -> np.ndarray:
        """The observation of the current vehicles (without advancing the timers)."""
        n = self.n_obs_segments
        count, total = np.zeros(2 * n), np.zeros(2 * n)
        for vid, v in self._vehicles.items():
            g = self._obs_geometry.get(v[tc.VAR_ROAD_ID])
            if g is None:
                continue
            off, segments, lanes, length = g
            k = off + segment_of(v[tc.VAR_LANEPOSITION], length, segments) * lanes + v[tc.VAR_LANE_INDEX]
            k += n if vid.startswith("av.") else 0
            count[k] += 1.0
            total[k] += v[tc.VAR_SPEED]
        mean = np.divide(total, count, out=np.zeros_like(total), where=count > 0) / SPEED_NORM
        outflow = outflow_rate(self._arrivals, 20, self.step_length) / OUTFLOW_NORM
        return np.concatenate([count / NUM_VEHICLE_NORM, mean, [outflow]])

    def _picture_state(self) -> dict:
        ids = list(self._vehicles)
        xy = np.array([self.sim.vehicle.getPosition(v) for v in ids]).reshape(-1, 2)
        speeds = np.array([self._vehicles[v][tc.VAR_SPEED] for v in ids])
        return {"xy": xy, "speeds": speeds, "max_speed": BOTTLENECK_SPEED, "lights": {},
                "autonomous": np.array([v.startswith("av.") for v in ids], dtype=bool),
                "caption": f"t={self._t * self.step_length:.1f}s  outflow {outflow_rate(self._arrivals, 20, 0.5):.0f} veh/h"}
