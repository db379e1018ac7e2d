"""Adding a task is one environment module and one registry entry (issue 29).

The toy task below is all a new task needs: a Gymnasium environment that reports
``info["cost"]`` (here in this module) and one :class:`~spacerl.tasks.TaskSpec` with its
preset (:func:`~spacerl.tasks.register_task`, the run-time form of a ``TASKS`` entry). Training,
evaluation and an experiment grid then take it by name, as they take the shipped tasks; and
``MODULE:FUNCTION`` is a task wherever a task is accepted.
"""

import dataclasses
import json

import gymnasium as gym
import numpy as np
import pytest
from cli_helpers import run

from spacerl import tasks
from spacerl.config import GENERIC_PRESET
from spacerl.tasks import TaskSpec, get_task, register_task

HORIZON = 20


class ToyEnv(gym.Env):
    """Walk on a line: the reward is the step to the right, the cost is being beyond x = 1."""

    def __init__(self, step_size: float = 0.1):
        self.observation_space = gym.spaces.Box(-np.inf, np.inf, (2,), np.float32)
        self.action_space = gym.spaces.Box(-1.0, 1.0, (1,), np.float32)
        self.step_size = float(step_size)

    def _obs(self):
        return np.array([self.x, self.t / HORIZON], dtype=np.float32)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.x, self.t = float(self.np_random.uniform(-0.1, 0.1)), 0
        return self._obs(), {}

    def step(self, action):
        a = float(np.clip(np.asarray(action, dtype=np.float64).reshape(-1)[0], -1.0, 1.0))
        self.x += self.step_size * a
        self.t += 1
        return self._obs(), a, False, self.t >= HORIZON, {"cost": float(self.x > 1.0)}


PRESET = dataclasses.replace(GENERIC_PRESET, name="Toy", horizon=HORIZON, batch_size=200, updates=2,
                             policy_hidden=(8,))


@pytest.fixture
def toy():
    spec = register_task(TaskSpec("Toy", "spacerl-test/Toy-v0", PRESET, env=f"{__name__}:ToyEnv", max_envs=4))
    try:
        yield spec
    finally:
        tasks.TASKS.pop("Toy", None)
        gym.registry.pop("spacerl-test/Toy-v0", None)


def test_a_registered_task_trains_evaluates_and_has_experiment_grids(toy, capsys, tmp_path):
    assert get_task("Toy") is toy and get_task("toy") is toy and get_task("spacerl-test/Toy-v0") is toy
    rc, out, err = run(capsys, "train", "--task", "Toy", "--algo", "trpo", "--out", tmp_path / "run", "--no-progress")
    assert rc == 0, err
    config = json.loads((tmp_path / "run" / "config.json").read_text())["config"]
    # the run took the task's preset from its registry entry (the generic one has other values)
    assert (config["task"], config["batch_size"], config["updates"], config["policy_hidden"]) == ("Toy", 200, 2, [8])
    assert len((tmp_path / "run" / "progress.csv").read_text().splitlines()) == 1 + 2

    rc, out, err = run(capsys, "eval", tmp_path / "run", "--episodes", 2)
    assert rc == 0 and "on Toy" in out, err

    rc, out, err = run(capsys, "experiment", "fig10", "--tasks", "Toy", "--seeds", 1, "--dry-run")
    assert rc == 0, err
    assert "Toy" in out and "pcpo" in out.lower()


def test_module_function_is_a_task_for_train_and_eval(capsys, tmp_path, monkeypatch):
    spec = gym.envs.registration.EnvSpec("ToyFactory-v0", entry_point=ToyEnv, max_episode_steps=HORIZON)
    monkeypatch.setitem(globals(), "make_toy", lambda **kw: gym.make(spec, **kw))  # with its time limit
    task = f"{__name__}:make_toy"
    assert get_task(task).factory is not None
    rc, out, err = run(capsys, "train", "--task", task, "--algo", "trpo", "--updates", 1, "--batch-size", 200,
                       "--set", "policy_hidden=[8]", "--set", "num_envs=2", "--out", tmp_path / "run", "--no-progress")
    assert rc == 0, err
    rc, out, err = run(capsys, "eval", tmp_path / "run", "--episodes", 2)  # the run's task, imported again
    assert rc == 0 and task in out, err


class FallAt7(ToyEnv):
    """ToyEnv whose every episode ends (terminated, as a fall) at its 7th step."""

    def step(self, action):
        obs, reward, _, truncated, info = super().step(action)
        return obs, reward, self.t >= 7, truncated, info


def test_progress_logs_the_mean_episode_length(capsys, tmp_path, monkeypatch):
    """progress.csv's episode_length is the batch's mean episode length (the scale of the
    per-episode gradients), so a run's log says when its episodes end early: 7 here, 20 for the
    same walk run to its horizon."""
    import csv

    lengths = {}
    for name, cls in (("fall", FallAt7), ("full", ToyEnv)):
        spec = gym.envs.registration.EnvSpec(f"Toy{name}-v0", entry_point=cls, max_episode_steps=HORIZON)
        monkeypatch.setitem(globals(), f"make_{name}", lambda spec=spec, **kw: gym.make(spec, **kw))
        rc, out, err = run(capsys, "train", "--task", f"{__name__}:make_{name}", "--algo", "trpo", "--updates", 2,
                           "--batch-size", 200, "--set", "policy_hidden=[8]", "--set", "num_envs=2",
                           "--out", tmp_path / name, "--no-progress")
        assert rc == 0, err
        with open(tmp_path / name / "progress.csv", newline="") as f:
            lengths[name] = [float(r["episode_length"]) for r in csv.DictReader(f)]
    assert lengths == {"fall": [7.0, 7.0], "full": [20.0, 20.0]}


def test_a_run_begun_before_episode_length_resumes_with_the_column(capsys, tmp_path, monkeypatch):
    """A committed run whose progress.csv predates the episode_length column resumes: its old rows
    keep an empty cell, the new rows are filled."""
    import csv

    spec = gym.envs.registration.EnvSpec("ToyOld-v0", entry_point=ToyEnv, max_episode_steps=HORIZON)
    monkeypatch.setitem(globals(), "make_old", lambda **kw: gym.make(spec, **kw))
    args = ["--task", f"{__name__}:make_old", "--algo", "trpo", "--batch-size", 200, "--set", "policy_hidden=[8]",
            "--set", "num_envs=2", "--no-progress"]
    rc, out, err = run(capsys, "train", *args, "--updates", 1, "--out", tmp_path / "run")
    assert rc == 0, err
    path = tmp_path / "run" / "progress.csv"
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    old_columns = [c for c in rows[0] if c != "episode_length"]
    with open(path, "w", newline="") as f:
        writer = csv.DictWriter(f, old_columns, extrasaction="ignore", lineterminator="\n")
        writer.writeheader()
        writer.writerows(rows)
    rc, out, err = run(capsys, "train", "--resume", tmp_path / "run", "--updates", 2, "--no-progress")
    assert rc == 0, err
    with open(path, newline="") as f:
        assert [r["episode_length"] for r in csv.DictReader(f)] == ["", "20.0"]
