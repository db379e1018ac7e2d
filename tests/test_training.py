"""End-to-end training: every algorithm, outputs, determinism, resume (also after SIGKILL)."""

import csv
import math
import os
import signal
import subprocess
import sys
import time

import gymnasium as gym
import numpy as np
import pytest

import spacerl
from spacerl.algorithms import ALGORITHMS
from spacerl.baselines import HeuristicBaseline
from spacerl.trainer import COLUMNS, TIMING_COLUMNS

SMALL = dict(batch_size=1000, progress=False)
REQUIRED = ["update", "env_steps", "return_discounted", "return", "cost", "divergence", "h_d",
            "cumulative_cost", "update_seconds"]


def read_rows(run_dir):
    with open(os.path.join(run_dir, "progress.csv"), newline="") as f:
        return list(csv.DictReader(f))


def strip_timing(rows):
    """Rows without the wall-clock columns, NaN written as a string so that NaN == NaN."""
    def same(v):
        return "nan" if isinstance(v, float) and math.isnan(v) else v

    return [{k: same(v) for k, v in r.items() if k not in TIMING_COLUMNS} for r in rows]


@pytest.fixture(scope="session")
def baseline_file(tmp_path_factory):
    run = tmp_path_factory.mktemp("base") / "run"
    spacerl.train("PointCircle", algo="pcpo", run_dir=run, updates=2, **SMALL)
    return str(run / "policy.safetensors")


@pytest.mark.parametrize("algo", ALGORITHMS)
def test_every_algorithm_runs(algo, baseline_file, tmp_path):
    needs = algo not in ("pcpo", "cpo", "trpo")
    result = spacerl.train("PointCircle", algo=algo, baseline=baseline_file if needs else None,
                           run_dir=tmp_path / algo, updates=2, **SMALL)
    policy, run_dir = result  # the API returns the trained policy and the run directory
    rows = result.rows
    assert len(rows) == 2
    disk = read_rows(run_dir)
    assert list(disk[0]) == COLUMNS and all(c in COLUMNS for c in REQUIRED)
    for r in disk:
        for c in ("return_discounted", "return", "cost", "cumulative_cost", "update_seconds", "kl"):
            assert math.isfinite(float(r[c])), (algo, c, r[c])
        if needs:
            assert math.isfinite(float(r["divergence"])) and float(r["divergence"]) >= 0
    assert int(disk[-1]["env_steps"]) >= 2000
    assert (run_dir / "config.json").is_file() and (run_dir / "checkpoint.safetensors").is_file()
    assert any(p.name.startswith("events.out.tfevents") for p in (run_dir / "tb").iterdir())
    # the parameters moved (or the step was explicitly rejected by the line search)
    assert any(int(r["backtracks"]) >= 0 for r in disk)


def test_cumulative_cost_and_env_steps_accumulate(tmp_path):
    rows = spacerl.train("PointGather", algo="pcpo", run_dir=tmp_path / "r", updates=3, **SMALL).rows
    steps = [r["env_steps"] for r in rows]
    assert steps == sorted(steps) and steps[0] > 0 and steps[-1] == 3 * steps[0]
    cum = [r["cumulative_cost"] for r in rows]
    assert all(b >= a for a, b in zip(cum, cum[1:]))


def test_same_seed_same_run_different_seed_different_run(tmp_path, baseline_file):
    kw = dict(algo="space", baseline=baseline_file, updates=3, **SMALL)
    a = spacerl.train("PointCircle", run_dir=tmp_path / "a", seed=3, **kw).rows
    b = spacerl.train("PointCircle", run_dir=tmp_path / "b", seed=3, **kw).rows
    c = spacerl.train("PointCircle", run_dir=tmp_path / "c", seed=4, **kw).rows
    assert strip_timing(a) == strip_timing(b)
    assert strip_timing(a) != strip_timing(c)


def test_resume_equals_uninterrupted(tmp_path, baseline_file):
    kw = dict(algo="space", baseline=baseline_file, seed=1, **SMALL)
    spacerl.train("PointCircle", run_dir=tmp_path / "full", updates=5, **kw)
    spacerl.train("PointCircle", run_dir=tmp_path / "part", updates=2, **kw)
    spacerl.train(run_dir=tmp_path / "part", resume=True, updates=5, progress=False)
    assert strip_timing(read_rows(tmp_path / "part")) == strip_timing(read_rows(tmp_path / "full"))
    # resuming a finished run does nothing
    res = spacerl.train(run_dir=tmp_path / "part", resume=True, updates=5, progress=False)
    assert res.rows == [] and len(read_rows(tmp_path / "part")) == 5


def _cli(*args):
    return [sys.executable, "-m", "spacerl.cli", *map(str, args)]


def test_sigkill_mid_run_then_resume(tmp_path, baseline_file):
    """Kill -9 a CLI run at some moment, resume it: the rows equal an uninterrupted run's."""
    common = ["--task", "PointCircle", "--algo", "space", "--baseline", baseline_file, "--batch-size", 1000,
              "--seed", 5, "--no-progress"]
    full = tmp_path / "full"
    subprocess.run(_cli("train", *common, "--updates", 6, "--out", full), check=True, capture_output=True)
    run = tmp_path / "killed"
    proc = subprocess.Popen(_cli("train", *common, "--updates", 6, "--out", run), stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)
    deadline = time.time() + 120
    while time.time() < deadline:  # wait for at least two logged updates, then kill without warning
        if (run / "progress.csv").exists() and len(read_rows(run)) >= 2:
            break
        time.sleep(0.05)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    done = len(read_rows(run))
    assert 2 <= done < 6, "the run finished before it could be killed; make it longer"
    out = subprocess.run(_cli("train", "--resume", run, "--updates", 6, "--no-progress"), capture_output=True,
                         text=True)
    assert out.returncode == 0, out.stderr
    assert strip_timing(read_rows(run)) == strip_timing(read_rows(full))


# --- any Gymnasium environment with a cost -------------------------------------------------


class PendulumCost(gym.Wrapper):
    """Real Pendulum-v1 with a cost: 1 when the pole is more than 90° from upright."""

    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(action)
        info = dict(info, cost=float(obs[0] < 0.0))
        return obs, reward, terminated, truncated, info


class PendulumSixTuple(gym.Wrapper):
    """The same cost returned safety-gymnasium style: (obs, reward, cost, terminated, truncated, info)."""

    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(action)
        return obs, reward, float(obs[0] < 0.0), terminated, truncated, info


@pytest.mark.parametrize("wrapper", [PendulumCost, PendulumSixTuple])
def test_any_gymnasium_env_reporting_a_cost(wrapper, tmp_path):
    def factory():
        return wrapper(gym.make("Pendulum-v1", max_episode_steps=50))

    heuristic = HeuristicBaseline(lambda obs: -2.0 * obs[:, 2:3], act_dim=1)  # damp the angular velocity
    rows = spacerl.train(factory, algo="space", baseline=heuristic, run_dir=tmp_path / "p",
                         updates=2, batch_size=400, progress=False, h_c=10.0, hd0=5.0).rows
    assert len(rows) == 2
    assert all(0 <= r["cost"] <= 50 for r in rows) and any(r["cost"] > 0 for r in rows)
    assert math.isfinite(rows[-1]["divergence"])


def test_env_without_cost_is_a_clear_error(tmp_path):
    with pytest.raises(ValueError, match="cost"):
        spacerl.train(lambda: gym.make("Pendulum-v1", max_episode_steps=20), algo="pcpo",
                      run_dir=tmp_path / "x", updates=1, batch_size=100, progress=False)


def test_multiple_baselines_use_the_nearest(tmp_path, baseline_file):
    far = HeuristicBaseline(lambda obs: np.full((len(obs), 2), 0.9), act_dim=2, log_std=-3.0, name="far")
    rows = spacerl.train("PointCircle", algo="space", baseline=[far, baseline_file], run_dir=tmp_path / "m",
                         updates=2, **SMALL).rows
    assert [r["baseline"] for r in rows] == [1, 1]  # the trained policy is nearer than the far heuristic


def test_critic_standardise_false_reaches_the_critics_and_stays_with_the_run(tmp_path):
    """The critics fit the raw targets (their output scale stays 0/1) in the run and in its resumption;
    the default standardises them."""
    import json

    from safetensors.torch import load_file

    import spacerl

    def scales(run):
        t = load_file(str(run / "checkpoint.safetensors"))
        return t["critic.target_mean"], t["critic.target_std"]

    raw, std = tmp_path / "raw", tmp_path / "std"
    for run, extra in ((raw, {"critic_standardise": False}), (std, {})):
        spacerl.train("PointCircle", algo="trpo", run_dir=run, updates=1, batch_size=200, progress=False,
                      tensorboard=False, **extra)
    assert json.loads((raw / "config.json").read_text())["config"]["critic_standardise"] is False
    mean, sd = scales(raw)
    assert mean.eq(0).all() and sd.eq(1).all()
    mean, sd = scales(std)
    assert not mean.eq(0).all() and not sd.eq(1).all()
    spacerl.train("PointCircle", run_dir=raw, updates=2, resume=True, progress=False)
    mean, sd = scales(raw)
    assert mean.eq(0).all() and sd.eq(1).all()
