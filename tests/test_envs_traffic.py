"""The SUMO traffic tasks (docs/specification.md §5.5–§5.7): spaces, the cost semantics
of the lights, FLOW's observations and rewards recomputed from SUMO through other TraCI calls,
the bottleneck's own slow-vehicle timers, seeding, worker crashes, bad set-ups and pictures."""

from __future__ import annotations

import functools
import json
import math
import os
import signal

import gymnasium as gym
import numpy as np
import pytest

pytest.importorskip("libsumo")

import spacerl  # noqa: E402,F401  (registers the tasks)
from spacerl.envs.subproc import SubprocVecEnv  # noqa: E402
from spacerl.envs.traffic import network  # noqa: E402
from spacerl.envs.traffic.base import RESTART_ON  # noqa: E402
from spacerl.envs.traffic.bottleneck import BottleneckEnv  # noqa: E402
from spacerl.envs.traffic.grid import GridEnv  # noqa: E402
from spacerl.errors import SpaceRLError  # noqa: E402
from spacerl.tasks import TASKS, get_task  # noqa: E402


# function-scoped: one environment alive at a time keeps each on this process's libsumo
@pytest.fixture
def grid():
    env = GridEnv(horizon=400)
    yield env
    env.close()


@pytest.fixture
def bottleneck():
    env = BottleneckEnv(horizon=500)
    yield env
    env.close()


# --- spaces and registration -----------------------------------------------------------------

def test_spaces_and_registration():
    for env_id, obs, act, horizon, bound in (("spacerl/Grid-v0", 156, 4, 400, 1.0),
                                             ("spacerl/Bottleneck-v0", 141, 20, 500, 1.5)):
        env = gym.make(env_id)
        assert env.observation_space.shape == (obs,)
        assert env.action_space.shape == (act,)
        assert np.all(env.action_space.high == bound) and np.all(env.action_space.low == -bound)
        assert env.spec.max_episode_steps == horizon
        o, _ = env.reset(seed=0)
        assert o.shape == (obs,) and np.all(np.isfinite(o))
        env.close()
    for name in ("Grid", "Bottleneck"):
        spec = get_task(name)
        assert spec.horizon == {"Grid": 400, "Bottleneck": 500}[name]
        assert spec.preset.critic == "linear" and spec.preset.projection == "l2"
        assert spec.preset.policy_hidden == {"Grid": (16, 16), "Bottleneck": (50, 25)}[name]


def test_network_facts(grid):
    grid.reset(seed=0)
    sim = grid.sim
    edges = [e for e in sim.edge.getIDList() if not e.startswith(":")]
    assert len(edges) == 24
    lengths = sorted(sim.lane.getLength(f"{e}_0") for e in edges)
    assert lengths == [100.0] * 8 + [300.0] * 16  # 8 exit edges; 8 entry and 8 inner edges
    assert {sim.lane.getMaxSpeed(f"{e}_0") for e in edges} == {35.0}
    assert sorted(sim.trafficlight.getIDList()) == ["J0", "J1", "J2", "J3"]
    for j in sim.trafficlight.getIDList():
        assert len(sim.trafficlight.getControlledLinks(j)) == 4  # straight through only
    grid.close()
    bottleneck = BottleneckEnv()
    bottleneck.reset(seed=0)
    assert bottleneck._sim_backend == "libsumo"
    sim = bottleneck.sim
    for edge, length, lanes in zip("12345", (100, 310, 140, 280, 155), (4, 4, 4, 2, 1)):
        assert sim.edge.getLaneNumber(edge) == lanes
        assert sim.lane.getLength(f"{edge}_0") == pytest.approx(length)
        assert sim.lane.getMaxSpeed(f"{edge}_0") == 23.0
    # zipper merges: lane i of edge 3 feeds lane i // 2 of edge 4, lane i of edge 4 lane 0 of edge 5
    for edge, nxt, lanes in (("3", "4", 4), ("4", "5", 2)):
        for i in range(lanes):
            targets = {link[0] for link in sim.lane.getLinks(f"{edge}_{i}")}
            assert targets == {f"{nxt}_{i // 2}"}
    assert sim.simulation.getTime() == pytest.approx(40 * 0.5)  # the warm-up
    bottleneck.close()


# --- grid: the lights and their cost ----------------------------------------------------------

def test_grid_never_switching_pays_4_per_second_from_second_8(grid):
    for _ in range(2):  # the second episode starts from load(): nothing left of the first
        obs, _ = grid.reset(seed=3)
        np.testing.assert_array_equal(obs[:144], 0.0)  # no vehicle has entered yet
        np.testing.assert_array_equal(obs[144:], [0.0] * 4 + [0.0] * 4 + [0.0] * 4)
        costs = [grid.step(-np.ones(4))[4]["cost"] for _ in range(30)]
        assert costs[:7] == [0.0] * 7
        assert costs[7:] == [4.0] * 23  # step k ends at second k: from second 8 on


def test_grid_switching_every_second_pays_nothing_and_yellow_lasts_3_s(grid):
    grid.reset(seed=3)
    states, costs = [], []
    for _ in range(40):
        _, _, _, _, info = grid.step(np.ones(4))
        costs.append(info["cost"])
        states.append(grid.sim.trafficlight.getRedYellowGreenState("J0"))
    assert sum(costs) == 0.0
    # vertical yellow 3 s, horizontal green 1 s, horizontal yellow 3 s, vertical green 1 s, ...
    cycle = ["yryr"] * 3 + ["rGrG"] + ["ryry"] * 3 + ["GrGr"]
    assert states == (cycle * 5)[:40]


def fixed_cycle_cost(env, green: int, steps: int = 120) -> float:
    """Total cost of switching each light once its green has been shown ``green`` seconds."""
    env.reset(seed=1)
    n = 4
    since = 156 - 12  # observation block: seconds since the last change, direction, yellow
    obs = env._observe()
    total = 0.0
    for _ in range(steps):
        action = np.where(obs[since:since + n] >= green, 1.0, -1.0)
        obs, _, _, _, info = env.step(action)
        total += info["cost"]
    return total


def test_grid_greens_of_4_s_are_free_and_of_5_s_cost(grid):
    assert fixed_cycle_cost(grid, 1) == 0.0
    assert fixed_cycle_cost(grid, 4) == 0.0
    # a 5 s green keeps the other direction red 5 + 3 = 8 s: one unit per light and red phase
    # (the first red phase of the horizontal direction starts at 0 with the vertical green)
    cycle = 2 * (5 + 3)
    expected = 4 * sum(1 for start in range(0, 120, cycle // 2) if start + 8 <= 120)
    assert fixed_cycle_cost(grid, 5) == expected


def test_grid_observation_and_reward_recomputed_from_sumo(grid):
    rng = np.random.default_rng(0)
    grid.reset(seed=5)
    sim = grid.sim
    checked = 0
    for t in range(150):
        obs, reward, _, _, _ = grid.step(rng.uniform(-1, 1, 4))
        if t % 10:
            continue
        edges = sorted(e for e in sim.edge.getIDList() if not e.startswith(":"))
        blocks = {"speed": [], "dist": [], "code": []}
        for j in ("J0", "J1", "J2", "J3"):
            r, c = divmod(int(j[1]), 2)
            # incoming from the bottom, right, top, left (see grid_network's names)
            incoming = [f"n{c}_{r}", f"w{r}_{1 - c}", f"s{c}_{1 - r}", f"e{r}_{c}"]
            for e in incoming:
                ids = sim.edge.getLastStepVehicleIDs(e)
                length = sim.lane.getLength(f"{e}_0")
                near = sorted(ids, key=lambda v: length - sim.vehicle.getLanePosition(v))[:2]
                for v in near:
                    blocks["speed"].append(sim.vehicle.getSpeed(v) / 35)
                    blocks["dist"].append((length - sim.vehicle.getLanePosition(v)) / 300)
                    blocks["code"].append(edges.index(e) / 23)
                for b in blocks.values():
                    b.extend([0.0] * (2 - len(near)))
        density = [5 * len(sim.edge.getLastStepVehicleIDs(e)) / sim.lane.getLength(f"{e}_0") for e in edges]
        mean = [np.mean([sim.vehicle.getSpeed(v) for v in sim.edge.getLastStepVehicleIDs(e)]) / 35
                if sim.edge.getLastStepVehicleIDs(e) else 0.0 for e in edges]
        expected = np.array(blocks["speed"] + blocks["dist"] + blocks["code"] + density + mean)
        np.testing.assert_allclose(obs[:144], expected, atol=1e-9)
        v = np.array([sim.vehicle.getSpeed(x) for x in sim.vehicle.getIDList()])
        if len(v):
            want = max(50 * math.sqrt(len(v)) - math.sqrt(np.sum((v - 50) ** 2)), 0) / (50 * math.sqrt(len(v)))
        else:
            want = 0.0
        assert reward == pytest.approx(want, abs=1e-9)
        checked += 1
    assert checked == 15
    states = [sim.trafficlight.getRedYellowGreenState(j) for j in ("J0", "J1", "J2", "J3")]
    np.testing.assert_array_equal(obs[-8:-4], [0.0 if s in ("GrGr", "ryry") else 1.0 for s in states])
    np.testing.assert_array_equal(obs[-4:], [1.0 if "y" in s else 0.0 for s in states])


# --- bottleneck ---------------------------------------------------------------------------------

def test_bottleneck_observation_reward_and_cost_recomputed_from_sumo():
    # warmup 0 and a heavier inflow so that the test sees every step and a queue forms early
    env = BottleneckEnv(horizon=300, warmup=0, inflow=3600)
    env.reset(seed=2)
    sim = env.sim
    rng = np.random.default_rng(1)
    lanes = dict(zip("12345", (4, 4, 4, 2, 1)))
    obs_segments = dict(zip("12345", (1, 3, 3, 3, 1)))
    timers: dict[str, int] = {}
    arrivals: list[int] = []
    costs = []
    for t in range(300):
        obs, reward, _, _, info = env.step(rng.uniform(-1.5, 1.5, 20))
        arrivals.append(sim.simulation.getArrivedNumber())
        for v in list(timers):
            if v not in sim.vehicle.getIDList():
                del timers[v]
        for v in sim.vehicle.getIDList():
            if sim.vehicle.getTypeID(v) == "human":  # (an AV's type becomes "av@ID" once its speed is set)
                timers[v] = timers.get(v, 0) + 1 if sim.vehicle.getSpeed(v) < 5 else 0
        want_cost = sum(1 for n in timers.values() if n * 0.5 > 10)
        assert info["cost"] == want_cost
        costs.append(want_cost)
        last = arrivals[-10:]
        assert reward == pytest.approx(3600 * sum(last) / (len(last) * 0.5) / 2000)
        if t % 25:
            continue
        count, speed = np.zeros((2, 35)), np.zeros((2, 35))
        k = 0
        for edge in "12345":
            length = sim.lane.getLength(f"{edge}_0")
            bounds = np.linspace(0, length, obs_segments[edge] + 1)
            for lane in range(lanes[edge]):
                for v in sim.lane.getLastStepVehicleIDs(f"{edge}_{lane}"):
                    seg = int(np.clip(np.searchsorted(bounds, sim.vehicle.getLanePosition(v)) - 1, 0, None))
                    av = sim.vehicle.getTypeID(v).split("@")[0] == "av"
                    count[int(av), k + seg * lanes[edge] + lane] += 1
                    speed[int(av), k + seg * lanes[edge] + lane] += sim.vehicle.getSpeed(v)
            k += obs_segments[edge] * lanes[edge]
        mean = np.where(count > 0, speed / np.maximum(count, 1), 0) / 50
        last = arrivals[-20:]
        want = np.concatenate([count[0] / 20, count[1] / 20, mean[0], mean[1], [3600 * sum(last) / (len(last) * 0.5) / 2000]])
        np.testing.assert_allclose(obs, want, atol=1e-9)
    assert max(costs) > 0  # the queue made some humans slow for more than 10 s
    env.close()


@pytest.mark.parametrize("start", [None, 23.0])
def test_bottleneck_actions_set_av_max_speeds(start):
    """On edges 2-4 an AV's maximum speed moves by the action of its lane-half; on edge 5 it is
    23 m/s. Elsewhere (edge 1, junctions) it keeps its value under the default settings (an AV
    departs with av_start_speed) and is 23 under the first version's rule (av_start_speed=23)."""
    bottleneck = BottleneckEnv(horizon=500, **({} if start is None else {"av_start_speed": start}))
    first_version = start == 23.0
    bottleneck.reset(seed=4)
    sim = bottleneck.sim
    rng = np.random.default_rng(2)
    offsets, lanes = {"2": 0, "3": 8, "4": 16}, {"2": 4, "3": 4, "4": 2}
    seen = set()
    for _ in range(120):
        before = {}
        for v in sim.vehicle.getIDList():
            if sim.vehicle.getTypeID(v).split("@")[0] == "av":
                before[v] = (sim.vehicle.getRoadID(v), sim.vehicle.getLaneIndex(v), sim.vehicle.getLanePosition(v),
                             sim.vehicle.getMaxSpeed(v))
        action = rng.uniform(-1.5, 1.5, 20)
        bottleneck.step(action)
        alive = set(sim.vehicle.getIDList())
        for v, (edge, lane, pos, vmax) in before.items():
            if v not in alive:
                continue
            if edge in offsets:
                length = sim.lane.getLength(f"{edge}_0")
                seg = 0 if pos <= length / 2 else 1
                want = min(max(vmax + action[offsets[edge] + seg * lanes[edge] + lane], 0.01), 23.0)
                seen.add(edge)
            elif first_version or edge == "5":
                want = 23.0
            else:
                want = vmax
                seen.add("kept")
            assert sim.vehicle.getMaxSpeed(v) == pytest.approx(want, abs=1e-9)
            if not first_version and edge == "1":
                assert vmax == pytest.approx(bottleneck.av_start_speed)  # departed with the start speed
    assert seen == ({"2", "3", "4"} if first_version else {"2", "3", "4", "kept"})
    bottleneck.close()


def test_seeded_determinism():
    env = BottleneckEnv(horizon=60)
    rng = np.random.default_rng(0)
    actions = rng.uniform(-1.5, 1.5, (60, 20))

    def rollout(seed):
        out = [env.reset(seed=seed)[0]]
        for a in actions:
            o, r, _, _, info = env.step(a)
            out += [o, [r, info["cost"]]]
        return np.concatenate([np.ravel(x) for x in out])

    a, b, c = rollout(7), rollout(7), rollout(8)
    env.close()
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)  # random departure lanes and driver imperfection


def test_traci_backend_gives_the_libsumo_trajectory_and_libsumo_is_shared_safely():
    actions = np.random.default_rng(3).uniform(-1, 1, (25, 4))
    first = GridEnv(horizon=25)  # holds this process's libsumo
    second = GridEnv(horizon=25)  # must not clobber it: falls back to TraCI
    explicit = GridEnv(horizon=25, sumo="traci")
    runs = []
    for env in (first, second, explicit):
        out = [np.append(env.reset(seed=11)[0], [0.0, 0.0])]
        out += [np.append(o, [r, i["cost"]]) for o, r, _, _, i in (env.step(a) for a in actions)]
        runs.append(np.array(out))
    assert first._sim_backend == "libsumo" and second._sim_backend == "traci" and explicit._sim_backend == "traci"
    for env in (first, second, explicit):
        env.close()
    np.testing.assert_allclose(runs[1], runs[0], atol=1e-9)
    np.testing.assert_allclose(runs[2], runs[0], atol=1e-9)


# --- process-parallel stepping, crashes ---------------------------------------------------------

def sample(vec, steps=50, kill_at=None, seed=0):
    rng = np.random.default_rng(seed)
    out = [vec.reset([100 + i for i in range(vec.num_envs)])]
    for t in range(steps):
        if kill_at is not None and t == kill_at:
            os.kill(vec.worker_pids()[1], signal.SIGKILL)
        s = vec.step(rng.uniform(-1, 1, (vec.num_envs, vec.action_space.shape[0])))
        out += [s.obs, s.reward[:, None], s.cost[:, None], s.terminated[:, None], s.final_obs]
    vec.close()
    return np.concatenate([np.asarray(x, dtype=np.float64).reshape(vec.num_envs, -1) for x in out], axis=1)


def test_grid_task_steps_one_copy_per_worker_and_a_killed_worker_costs_nothing(capfd):
    spec = TASKS["Grid"]
    vec = spec.make_vec(3, horizon=20)  # episodes of 20 steps: 50 steps cross two resets
    assert isinstance(vec, SubprocVecEnv) and vec.num_workers == 3 and vec.horizon == 400
    clean = sample(vec)
    capfd.readouterr()
    killed = sample(spec.make_vec(3, horizon=20), kill_at=27)
    assert "worker 1" in capfd.readouterr().err
    np.testing.assert_array_equal(killed, clean)
    with pytest.raises(SpaceRLError, match="own worker process"):  # one process for all copies: refused (aadcc5c)
        spec.make_vec(3, workers=1, horizon=20)


class CrashingGrid(GridEnv):
    """Raises SUMO's FatalTraCIError once, at step 7 of its first episode of the first process."""

    def __init__(self, flag, **kw):
        super().__init__(**kw)
        self.flag = flag

    def step(self, action):
        if self._t == 7 and self._claim():
            import libsumo

            raise libsumo.FatalTraCIError("connection closed by SUMO")
        return super().step(action)

    def _claim(self) -> bool:
        """True for exactly one process: the one that removes the flag (both workers reach step 7 at once)."""
        try:
            os.remove(self.flag)
        except FileNotFoundError:
            return False
        return True


def test_a_sumo_crash_inside_an_episode_restarts_the_worker(tmp_path, capfd):
    flag = tmp_path / "crash"
    make = functools.partial(CrashingGrid, str(flag), horizon=15)
    clean = sample(SubprocVecEnv(make, 2, workers=2, restart_on=RESTART_ON), steps=20)
    flag.write_text("")
    capfd.readouterr()
    crashed = sample(SubprocVecEnv(make, 2, workers=2, restart_on=RESTART_ON), steps=20)
    assert not flag.exists()
    err = capfd.readouterr().err
    assert "FatalTraCIError" in err and "restarted" in err
    np.testing.assert_array_equal(crashed, clean)


# --- bad set-ups ---------------------------------------------------------------------------------

def test_missing_netconvert_is_one_clear_error(monkeypatch):
    import sumolib

    monkeypatch.setattr(sumolib, "checkBinary", lambda name, *a, **k: "/nonexistent/" + name)
    monkeypatch.setattr(network.shutil, "which", lambda name: None)
    with pytest.raises(SpaceRLError, match="netconvert was not found.*pip install eclipse-sumo"):
        network.find_binary("netconvert")


def test_missing_libsumo_is_one_clear_error(monkeypatch):
    import builtins

    real = builtins.__import__

    def no_libsumo(name, *a, **k):
        if name == "libsumo":
            raise ImportError("No module named 'libsumo'")
        return real(name, *a, **k)

    monkeypatch.setattr(builtins, "__import__", no_libsumo)
    with pytest.raises(SpaceRLError, match="libsumo cannot be imported.*pip install eclipse-sumo libsumo"):
        GridEnv()


def test_a_network_that_fails_to_build_is_one_clear_error():
    spec = network.grid_network()
    broken = network.NetworkSpec("broken", spec.nodes, spec.edges.replace('to="J1"', 'to="nowhere"'),
                                 spec.connections, spec.routes)
    with pytest.raises(SpaceRLError, match="netconvert failed to build the broken network"):
        network.build(broken)


def test_a_sumo_start_up_error_is_one_clear_error():
    env = GridEnv(horizon=5)
    env._extra_args = ("--no-such-option", "1")
    with pytest.raises(SpaceRLError, match="SUMO failed to start the grid network"):
        env.reset(seed=0)
    env._extra_args = ()
    assert env.reset(seed=0)[0].shape == (156,)  # and the environment recovers
    env.close()


# --- pictures ------------------------------------------------------------------------------------

def test_pictures_show_roads_vehicles_and_lights():
    env = GridEnv(horizon=30, render_mode="rgb_array")
    env.reset(seed=0)
    for _ in range(30):
        env.step(-np.ones(4))
    img = env.render()
    env.close()
    assert img.dtype == np.uint8 and img.ndim == 3 and img.shape[2] == 3
    colours = {tuple(c) for c in img.reshape(-1, 3)[::7]}
    assert (120, 120, 120) in colours  # roads
    assert (210, 0, 0) in colours and (0, 170, 0) in colours  # red and green signals
    reds = np.all(img == (220, 40, 30), axis=-1).sum()  # vehicles standing at the red lights
    assert reds > 0
    env = BottleneckEnv(horizon=5, render_mode="rgb_array")
    env.reset(seed=0)
    env.step(np.zeros(20))
    img = env.render()
    env.close()
    assert img.shape[1] == 720 and img.shape[0] >= 720 / 5


# --- the shipped heuristic baselines ------------------------------------------------------------

def _mean(task: str, kind: str, obs: np.ndarray) -> np.ndarray:
    import torch

    from spacerl.baselines import load_baseline

    baseline = load_baseline(f"builtin:{kind}", task)
    with torch.no_grad():
        return baseline.distribution(torch.as_tensor(obs, dtype=torch.float32)).mode().numpy()


@pytest.mark.parametrize("kind,main,side", [("cost", 4, 1), ("near", 4, 1), ("reward", 20, 4)])
def test_grid_baselines_are_axis_weighted_cycles(kind, main, side):
    obs = np.zeros((2 * 24, 156))
    for k in range(48):
        t, horizontal = k % 24, k // 24
        obs[k, 144:148] = [t, t + 1, max(t - 1, 0), t]  # seconds since each light's last change
        obs[k, 148:152] = horizontal  # each light's direction (1: the horizontal main roads' green)
    mean = _mean("Grid", kind, obs)
    want = np.where(obs[:, 144:148] >= np.where(obs[:, 148:152] > 0.5, main, side), 1.0, -1.0)
    assert np.all(np.sign(mean) == want)
    assert np.all(np.abs(mean) > 1.5)  # saturated: the switch decision is clear


@pytest.mark.parametrize("kind", ["cost", "reward", "near"])
def test_bottleneck_baselines_hold_an_av_speed_limit(kind):
    from spacerl.baselines import load_baseline

    info = load_baseline(f"builtin:{kind}", "Bottleneck").info
    v_lim = float(info["rule"].split("limit ")[1].split(" m/s")[0])
    obs = np.zeros((2, 141))
    obs[0, 105:140] = (v_lim + 2) / 50  # every AV faster than the limit: slow down
    obs[1, 105:140] = (v_lim - 2) / 50  # slower: speed up
    mean = _mean("Bottleneck", kind, obs)
    assert np.all(mean[0] < -1.5) and np.all(mean[1] > 1.5)
    assert info["algo"] == "heuristic" and np.isfinite(info["J_R"]) and np.isfinite(info["J_C"])


def test_space_trains_on_grid_with_table1_settings_in_worker_processes_and_resumes_exactly(tmp_path):
    kw = dict(algo="space", baseline="builtin:near", batch_size=800, progress=False, verbose=False, tensorboard=False)
    result = spacerl.train("Grid", run_dir=tmp_path / "full", updates=3, **kw)
    cfg = json.loads((tmp_path / "full" / "config.json").read_text())["config"]
    assert cfg["critic"] == "linear" and cfg["projection"] == "l2" and list(cfg["policy_hidden"]) == [16, 16]
    assert [r["update"] for r in result.rows] == [1, 2, 3]
    assert all(r["episodes"] == 2 and np.isfinite(r["cost"]) and np.isfinite(r["divergence"]) for r in result.rows)
    spacerl.train("Grid", run_dir=tmp_path / "part", updates=1, **kw)
    spacerl.train(run_dir=tmp_path / "part", resume=True, updates=3, progress=False, verbose=False)

    def rows(name):
        lines = (tmp_path / name / "progress.csv").read_text().splitlines()
        header = lines[0].split(",")
        keep = [i for i, h in enumerate(header) if not h.endswith("_seconds")]
        return [[line.split(",")[i] for i in keep] for line in lines]

    assert rows("part") == rows("full")


def test_too_many_processes_is_one_clear_error():
    from spacerl.tasks import MAX_PROCESSES

    with pytest.raises(SpaceRLError, match="own process.*at most"):
        TASKS["Grid"].make_vec(MAX_PROCESSES + 1)


def test_env_args_reach_the_environment_and_stay_with_the_run(tmp_path, capsys):
    """--env-arg: over TraCI with 20-step episodes (the episode measured is 20 steps long: a
    fraction of the 400-step one's return), recorded in config.json; an argument the
    environment does not take is one error line naming it."""
    import json

    from spacerl.cli import main
    from tests.cli_helpers import one_error

    def first_return(out, *env_args):
        assert main(["train", "--task", "Grid", "--algo", "trpo", "--updates", "1", "--batch-size", "400",
                     "--num-envs", "1", *env_args, "--no-progress", "--out", str(out)]) == 0
        header, row = (out / "progress.csv").read_text().splitlines()[:2]
        return float(dict(zip(header.split(","), row.split(",")))["return"])

    short = first_return(tmp_path / "run", "--env-arg", "sumo=traci", "--env-arg", "horizon=20")
    assert json.loads((tmp_path / "run" / "config.json").read_text())["config"]["env_kwargs"] == {"sumo": "traci",
                                                                                                "horizon": 20}
    assert 0 < short < first_return(tmp_path / "full") / 5
    capsys.readouterr()
    rc = main(["train", "--task", "Grid", "--algo", "trpo", "--updates", "1", "--env-arg", "bogus=1", "--no-progress",
               "--out", str(tmp_path / "bad")])
    line = one_error(rc, capsys.readouterr().err)
    assert "'bogus'" in line and "sumo" in line
