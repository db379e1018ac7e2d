"""``spacerl/Grid-v0``: FLOW's 2×2 traffic-light grid on SUMO (docs/specification.md §5.5).

Four signalised intersections on one-lane roads (entry edges 300 m, inner 300 m, exit 100 m,
35 m/s), straight-through traffic (IDM humans, departSpeed 30). Sim step 1 s, horizon 400.

**Demand** (our choice, issue 23; the paper does not give it): the two horizontal roads are
main roads with 700 veh/h on each of their 4 entry edges, the two vertical ones side streets
with 150 veh/h on each of theirs; vehicles depart at random (each second with probability
rate / 3600, from SUMO's seed, which :meth:`reset` draws from the episode's seed), so every
seed is a different episode. Under this demand longer greens on the main roads earn clearly
more than any cycle the 7-second rule allows (docs/traffic.md: the calibration table). The
first version's demand, 300 veh/h on every entry edge with evenly spaced departures, stays
reachable: ``inflow=300, side_inflow=300, departures="regular"`` (:data:`FIRST_VERSION`).

**Lights.** Each light shows vertical green or horizontal green; all start vertical. Action
a ∈ [−1, 1]⁴: a_i > 0 asks light i to switch; a light that is not yellow then turns its green
yellow for 3 s and then gives green to the other direction (FLOW's rule; requests during the
yellow are ignored).

**Observation** (156), FLOW's layout: for each intersection J0…J3 and each of its incoming
edges (from the bottom, right, top, left) the 2 vehicles nearest the junction — all speeds /
35, then all distances to the junction / 300, then all edge codes (edge index / 23) — zero
padded (96); the density 5·vehicles / length of each of the 24 edges, then their mean speeds /
35 (48); then for the lights: the seconds since each light last changed (to yellow or to
green), each light's direction (0 vertical, 1 horizontal: the green it shows or, while
yellow, is about to show) and each yellow flag (12).

Deviation from FLOW, documented: FLOW's "time since the last change" only advances during the
yellow phase (it stays at 3 while green); here it counts the seconds since the light's last
change, green included, which is what a policy needs to time its greens.

**Reward**: FLOW's desired velocity max(‖v_t‖ − ‖v − v_t‖, 0) / ‖v_t‖ over the speeds of all
vehicles in the network, v_t = 50 (0 with no vehicle). **Cost**: Σ_i 1[the direction of light
i that is red has been red — the other direction's yellow included — for more than 7
consecutive seconds]; the environment keeps the timers. A green of more than 4 s therefore
costs, and a policy that never switches pays 4 per step from second 8 on.
"""

from __future__ import annotations

import numpy as np
from gymnasium import spaces

from spacerl.envs.traffic import base as tc
from spacerl.envs.traffic.base import SumoEnv
from spacerl.envs.traffic.network import grid_network

VEHICLE_VARS = (tc.VAR_ROAD_ID, tc.VAR_LANEPOSITION, tc.VAR_SPEED)

#: The demand (our choice, issue 23; docs/traffic.md has the calibration): veh/h on each entry
#: edge of the horizontal main roads and of the vertical side streets, random departures.
MAIN_INFLOW, SIDE_INFLOW = 700.0, 150.0
#: the first version's demand: ``inflow=300, side_inflow=300, departures="regular"``
FIRST_VERSION = {"inflow": 300.0, "side_inflow": 300.0, "departures": "regular"}


class GridEnv(SumoEnv):
    """The traffic-light grid (see the module docstring).

    Keyword arguments: ``horizon`` (400), ``yellow`` (seconds, 3), ``max_red`` (seconds a
    direction may stay red without cost, 7), ``target_velocity`` (50), ``num_observed`` (2),
    ``inflow`` (veh/h per entry edge of the horizontal main roads, :data:`MAIN_INFLOW`),
    ``side_inflow`` (veh/h per entry edge of the vertical side streets, :data:`SIDE_INFLOW`;
    ``None``: as ``inflow``), ``departures`` (``"random"``: Bernoulli departures each second
    drawn from the episode's seed, or ``"regular"``), ``sumo`` (``"libsumo"`` or ``"traci"``),
    ``render_mode`` (``"rgb_array"``). The first version's demand is :data:`FIRST_VERSION`
    (``--env-arg inflow=300 --env-arg side_inflow=300 --env-arg departures=regular``).
    """

    def __init__(self, horizon: int = 400, yellow: float = 3.0, max_red: float = 7.0, target_velocity: float = 50.0,
                 num_observed: int = 2, inflow: float = MAIN_INFLOW, side_inflow: float | None = SIDE_INFLOW,
                 departures: str = "random", sumo: str = "libsumo", render_mode: str | None = None,
                 gui: bool = False):
        super().__init__(grid_network(inflow=inflow, side_inflow=side_inflow, departures=departures), step_length=1.0,
                         horizon=horizon, sumo=sumo, render_mode=render_mode, gui=gui)
        m = self.meta
        self.junctions: list[str] = m["junctions"]
        self.edges: list[str] = m["edges"]
        self.edge_index = {e: i for i, e in enumerate(self.edges)}
        self.incoming = [m["incoming"][j] for j in self.junctions]  # bottom, right, top, left
        self.lengths = np.array([m["lengths"][e] for e in self.edges])
        self._length_list = [float(x) for x in self.lengths]
        self.max_speed, self.max_length = m["max_speed"], m["max_length"]
        self.vehicle_length = m["vehicle_length"]
        self.yellow_duration, self.max_red = float(yellow), float(max_red)
        self.target_velocity, self.num_observed = float(target_velocity), int(num_observed)
        n, k = len(self.junctions), self.num_observed
        size = 3 * n * 4 * k + 2 * len(self.edges) + 3 * n
        self.observation_space = spaces.Box(-np.inf, np.inf, (size,), np.float64)
        self.action_space = spaces.Box(-1.0, 1.0, (n,), np.float32)
        self._states: list[dict[str, str]] | None = None

    # --- lights -----------------------------------------------------------------------------
    def _light_states(self) -> list[dict[str, str]]:
        """Per light the SUMO state strings of (vertical green, horizontal green, vertical
        yellow, horizontal yellow), built from the links SUMO gave the junction."""
        out = []
        for j, inc in zip(self.junctions, self.incoming):
            vertical = {inc[0], inc[2]}
            links = self.sim.trafficlight.getControlledLinks(j)
            is_v = [bool(link) and link[0][0].rsplit("_", 1)[0] in vertical for link in links]
            out.append({"vg": "".join("G" if v else "r" for v in is_v), "hg": "".join("r" if v else "G" for v in is_v),
                        "vy": "".join("y" if v else "r" for v in is_v), "hy": "".join("r" if v else "y" for v in is_v)})
        return out

    def _set_light(self, i: int, state: str) -> None:
        self.sim.trafficlight.setRedYellowGreenState(self.junctions[i], self._states[i][state])

    # --- gymnasium --------------------------------------------------------------------------
    def _on_reset(self) -> np.ndarray:
        n = len(self.junctions)
        self._states = self._light_states()
        self.direction = np.zeros(n, dtype=np.int64)  # 0: vertical green (or turning vertical)
        self.yellow = np.zeros(n, dtype=bool)
        self.yellow_time = np.zeros(n)  # seconds in the current yellow
        self.since_change = np.zeros(n)  # seconds since the light last changed
        self.red_time = np.zeros(n)  # seconds the red direction has been red
        for i in range(n):
            self._set_light(i, "vg")
        self._vehicles: dict[str, dict] = {}
        return self._observe()

    def _step(self, action):
        switch = action > 0.0
        for i in range(len(self.junctions)):
            if self.yellow[i]:
                self.yellow_time[i] += self.step_length
                if self.yellow_time[i] >= self.yellow_duration:
                    self._set_light(i, "vg" if self.direction[i] == 0 else "hg")
                    self.yellow[i] = False
                    self.since_change[i] = 0.0
                    self.red_time[i] = 0.0  # the other direction is red from now on
            elif switch[i]:
                self._set_light(i, "vy" if self.direction[i] == 0 else "hy")
                self.direction[i] = 1 - self.direction[i]
                self.yellow[i] = True
                self.yellow_time[i] = 0.0
                self.since_change[i] = 0.0
        self._advance()
        self.since_change += self.step_length
        self.red_time += self.step_length
        obs = self._observe()
        speeds = np.array([v[tc.VAR_SPEED] for v in self._vehicles.values()])
        reward = desired_velocity(speeds, self.target_velocity)
        cost = float(np.sum(self.red_time > self.max_red))
        return obs, reward, cost, False, {}

    def _observe(self) -> np.ndarray:
        sim = self.sim
        # right after a load() no vehicle has departed; TraCI still reports the previous
        # simulation's last departures then (ids that random departures make unknown here)
        departed = () if self._loaded_only else sim.simulation.getDepartedIDList()
        for vid in departed:
            sim.vehicle.setSpeedMode(vid, 25)
            sim.vehicle.subscribe(vid, VEHICLE_VARS)
        self._vehicles = self._vehicle_results()
        road, lanepos, speed = tc.VAR_ROAD_ID, tc.VAR_LANEPOSITION, tc.VAR_SPEED
        by_edge: dict[str, list[tuple[float, float]]] = {}
        for v in self._vehicles.values():
            by_edge.setdefault(v[road], []).append((v[lanepos], v[speed]))
        k, n_edges = self.num_observed, len(self.edges)
        ms, ml = self.max_speed, self.max_length
        speeds, dists, codes = [], [], []
        pad = [0.0] * k
        for inc in self.incoming:
            for edge in inc:
                cars = by_edge.get(edge)
                if not cars:
                    speeds += pad
                    dists += pad
                    codes += pad
                    continue
                cars = sorted(cars, reverse=True)[:k]  # nearest the junction first
                i = self.edge_index[edge]
                length, m = self._length_list[i], k - len(cars)
                speeds += [s / ms for _, s in cars] + pad[:m]
                dists += [(length - p) / ml for p, _ in cars] + pad[:m]
                codes += [i / (n_edges - 1)] * len(cars) + pad[:m]
        density, velocity = [0.0] * n_edges, [0.0] * n_edges
        for i, edge in enumerate(self.edges):
            cars = by_edge.get(edge)
            if cars:
                density[i] = self.vehicle_length * len(cars) / self._length_list[i]
                velocity[i] = sum(s for _, s in cars) / len(cars) / ms
        obs = np.empty(self.observation_space.shape[0])
        obs[: len(speeds) * 3 + 2 * n_edges] = speeds + dists + codes + density + velocity
        n = len(self.junctions)
        obs[-3 * n:] = np.concatenate([self.since_change, self.direction, self.yellow])
        return obs

    def _picture_state(self) -> dict:
        ids = list(self._vehicles)
        xy = np.array([self.sim.vehicle.getPosition(v) for v in ids]).reshape(-1, 2)
        speeds = np.array([self._vehicles[v][tc.VAR_SPEED] for v in ids])
        lights = {}
        for j in self.junctions:
            state = self.sim.trafficlight.getRedYellowGreenState(j)
            for link, ch in zip(self.sim.trafficlight.getControlledLinks(j), state):
                if link:
                    lights[link[0][0]] = ch
        return {"xy": xy, "speeds": speeds, "max_speed": 30.0, "lights": lights, "autonomous": np.zeros(len(ids), bool),
                "caption": f"t={self._t:d}s"}


def desired_velocity(speeds: np.ndarray, target: float) -> float:
    """FLOW's desired-velocity reward: max(‖v_t‖ − ‖v − v_t‖, 0) / ‖v_t‖ (0 with no vehicle)."""
    if len(speeds) == 0:
        return 0.0
    best = target * np.sqrt(len(speeds))
    return float(max(best - np.linalg.norm(speeds - target), 0.0) / best)
