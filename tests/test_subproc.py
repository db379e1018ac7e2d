"""The process-parallel VecEnv: the serial contract, 1 worker = N workers, and a worker killed
in the middle of a batch costs nothing."""

from __future__ import annotations

import functools
import os
import signal

import gymnasium as gym
import numpy as np
import pytest

import spacerl
from spacerl.envs.subproc import SubprocVecEnv
from spacerl.envs.vector import SerialVecEnv
from spacerl.errors import SpaceRLError
from spacerl.sampling import rollout_in_workers


class Walk(gym.Env):
    """A noisy 2-d walk with random episode lengths (all from the seed): reward −|x|, cost 1[x₀ > 1]."""

    def __init__(self):
        self.observation_space = gym.spaces.Box(-np.inf, np.inf, (2,), np.float64)
        self.action_space = gym.spaces.Box(-1.0, 1.0, (2,), np.float32)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.x = self.np_random.normal(size=2)
        self.left = int(self.np_random.integers(3, 9))
        return self.x.copy(), {}

    def step(self, action):
        self.x = self.x + 0.3 * np.asarray(action, dtype=np.float64) + 0.1 * self.np_random.normal(size=2)
        self.left -= 1
        return self.x.copy(), -float(np.abs(self.x).sum()), self.left == 0, False, {"cost": float(self.x[0] > 1)}


class NoCost(Walk):
    def step(self, action):
        obs, r, te, tr, _ = super().step(action)
        return obs, r, te, tr, {}


class Buggy(Walk):
    def step(self, action):
        return 1 / 0


def run(vec, steps=30, kill_at=None):
    rng = np.random.default_rng(0)
    out = [vec.reset(list(range(100, 100 + vec.num_envs)))]
    for t in range(steps):
        if kill_at is not None and t == kill_at:
            os.kill(vec.worker_pids()[1], signal.SIGKILL)
        s = vec.step(rng.uniform(-1, 1, (vec.num_envs, 2)))
        out += [s.obs, s.reward, s.cost, s.terminated, s.final_obs]
    vec.close()
    return out


def assert_same(a, b):
    assert len(a) == len(b)
    for x, y in zip(a, b):
        np.testing.assert_array_equal(x, y)


def test_same_trajectories_as_serial_with_one_or_three_workers():
    serial = run(SerialVecEnv([Walk] * 7))
    assert_same(serial, run(SubprocVecEnv(Walk, 7, workers=1)))
    assert_same(serial, run(SubprocVecEnv(Walk, 7, workers=3)))


def test_a_worker_killed_mid_batch_is_restarted_and_loses_nothing(capfd):
    uninterrupted = run(SubprocVecEnv(Walk, 6, workers=3))
    vec = SubprocVecEnv(Walk, 6, workers=3)
    interrupted = run(vec, kill_at=13)
    assert vec.restarts == 1
    assert_same(uninterrupted, interrupted)
    err = capfd.readouterr().err
    assert err.count("warning: environment worker 1") == 1 and "replayed" in err


def test_spawned_workers_with_a_picklable_factory():
    vec = SubprocVecEnv(functools.partial(Walk), 4, workers=2, start_method="spawn")
    assert_same(run(SerialVecEnv([Walk] * 4), steps=10), run(vec, steps=10))


def test_an_environment_error_is_raised_with_the_worker_traceback():
    vec = SubprocVecEnv(NoCost, 2, workers=2)
    vec.reset([0, 1])
    with pytest.raises(SpaceRLError, match="does not report a cost"):
        vec.step(np.zeros((2, 2)))
    vec.close()
    vec = SubprocVecEnv(Buggy, 2, workers=2)
    vec.reset([0, 1])
    with pytest.raises(SpaceRLError, match=r"(?s)ZeroDivisionError.*worker traceback.*1 / 0"):
        vec.step(np.zeros((2, 2)))
    assert vec.restarts == 0  # a bug is not retried
    vec.close()


def test_training_with_env_workers_gives_the_same_rows(tmp_path):
    env_id = "spacerl_test/Walk-v0"
    if env_id not in gym.registry:
        gym.register(id=env_id, entry_point=Walk, max_episode_steps=8, disable_env_checker=True)

    def rows(workers):
        _, run_dir = spacerl.train(env_id, algo="trpo", run_dir=tmp_path / f"w{workers}", updates=2, batch_size=400,
                                   env_workers=workers, h_c=1.0, progress=False)
        return [line.rsplit(",", 3)[0] for line in (run_dir / "progress.csv").read_text().splitlines()]

    assert rows(1) == rows(2)


def test_training_that_samples_in_the_workers_gives_the_same_rows_with_one_or_two(tmp_path):
    env_id = "spacerl_test/Walk-v0"
    if env_id not in gym.registry:
        gym.register(id=env_id, entry_point=Walk, max_episode_steps=8, disable_env_checker=True)

    def rows(workers, sampling):
        _, run_dir = spacerl.train(env_id, algo="trpo", run_dir=tmp_path / f"{sampling}{workers}", updates=2,
                                   batch_size=400, env_workers=workers, sampling=sampling, h_c=1.0, progress=False)
        return [line.rsplit(",", 3)[0] for line in (run_dir / "progress.csv").read_text().splitlines()]

    in_workers = rows(1, "workers")
    assert in_workers == rows(2, "workers")
    assert in_workers != rows(2, "parent")  # the same run, other noise: a different (equally valid) sample


def test_cli_env_workers_and_device_reach_the_config(tmp_path):
    import json

    from spacerl.cli import main

    env_id = "spacerl_test/Walk-v0"
    if env_id not in gym.registry:
        gym.register(id=env_id, entry_point=Walk, max_episode_steps=8, disable_env_checker=True)
    out = tmp_path / "run"
    assert main(["train", "--task", env_id, "--algo", "trpo", "--updates", "1", "--batch-size", "80", "--h-c", "1",
                 "--env-workers", "2", "--device", "cpu", "--no-progress", "--out", str(out)]) == 0
    cfg = json.loads((out / "config.json").read_text())["config"]
    assert cfg["env_workers"] == 2 and cfg["device"] == "cpu"
    assert main(["train", "--task", "PointCircle", "--algo", "trpo", "--updates", "1", "--env-workers", "2",
                 "--no-progress", "--out", str(tmp_path / "pc")]) == 2  # a native batched task takes no workers


def test_evaluation_runs_in_rounds_of_the_tasks_preferred_copies(monkeypatch):
    """A task that wants few copies at once (SUMO: a process each) is evaluated in rounds."""
    from spacerl.config import GENERIC_PRESET
    from spacerl.evaluate import evaluate
    from spacerl.policies import GaussianMLPPolicy
    from spacerl.tasks import TaskSpec

    env_id = "spacerl_test/Walk-v0"
    if env_id not in gym.registry:
        gym.register(id=env_id, entry_point=Walk, max_episode_steps=8, disable_env_checker=True)
    spec = TaskSpec("walk", env_id, GENERIC_PRESET, max_envs=2)
    sizes = []
    make_vec = TaskSpec.make_vec
    monkeypatch.setattr(TaskSpec, "make_vec", lambda self, n, **kw: sizes.append(n) or make_vec(self, n, **kw))
    res = evaluate(GaussianMLPPolicy(2, 2, hidden=(4,)), spec, 5, seed=3)
    assert len(res.summary()["return"]) == 2 and sizes == [2, 1]
    assert res.summary()["episodes"] == 5


# --- whole batches sampled inside the workers ----------------------------------------------------

class Suicidal(Walk):
    """Kills its own process once, at its 11th step, in the first process that claims the flag file."""

    def __init__(self, flag):
        super().__init__()
        self.flag, self.steps = flag, 0

    def step(self, action):
        self.steps += 1
        if self.steps == 11:
            try:
                os.remove(self.flag)
            except FileNotFoundError:
                pass
            else:
                os.kill(os.getpid(), signal.SIGKILL)
        return super().step(action)


def rollout_fields(batch):
    return [batch.obs, batch.actions, batch.rewards, batch.costs, batch.terminated, batch.truncated,
            batch.final_obs, batch.final_index]


def small_policy():
    import torch

    from spacerl.policies import GaussianMLPPolicy

    torch.manual_seed(0)
    return GaussianMLPPolicy(2, 2, (8,))


def test_a_rollout_in_the_workers_is_the_serial_loop_with_per_copy_noise_whatever_the_workers():
    import torch

    from spacerl.sampling import per_copy_actions, run_rollout

    policy, seeds, noise = small_policy(), list(range(50, 57)), list(range(900, 907))
    act = per_copy_actions(policy, [torch.Generator().manual_seed(s) for s in noise])
    reference = rollout_fields(run_rollout(SerialVecEnv([Walk] * 7), act, seeds, 20))
    assert reference[6].shape[0] > 7  # episodes of 3–8 steps ended inside the batch
    for workers in (1, 3):
        vec = SubprocVecEnv(Walk, 7, workers=workers)
        assert_same(reference, rollout_fields(rollout_in_workers(vec, policy, seeds, 20, noise)))
        with pytest.raises(RuntimeError, match="reset"):  # the copies are the rollout's now
            vec.step(np.zeros((7, 2)))
        vec.close()


def test_a_worker_killed_during_a_rollout_is_restarted_and_the_batch_is_the_same(tmp_path, capfd):
    flag = tmp_path / "kill"
    make = functools.partial(Suicidal, str(flag))
    policy, seeds, noise = small_policy(), list(range(6)), list(range(10, 16))
    clean = SubprocVecEnv(make, 6, workers=3)
    expected = rollout_fields(rollout_in_workers(clean, policy, seeds, 25, noise))
    clean.close()
    flag.write_text("")
    capfd.readouterr()
    vec = SubprocVecEnv(make, 6, workers=3)
    got = rollout_fields(rollout_in_workers(vec, policy, seeds, 25, noise))
    assert not flag.exists() and vec.restarts == 1
    assert_same(expected, got)
    assert capfd.readouterr().err.count("warning: environment worker") == 1
    vec.close()


def test_a_policy_that_cannot_be_pickled_is_sampled_step_by_step():
    from spacerl.sampling import Sampler

    class Local(type(small_policy())):  # a class defined in a function cannot be pickled
        pass

    import torch

    policy = Local(2, 2, (8,))
    vec = SubprocVecEnv(Walk, 2, workers=2)
    assert rollout_in_workers(vec, policy, [0, 1], 5, [0, 1]) is None
    batch = Sampler(vec, 5).collect(policy, [0, 1], torch.Generator().manual_seed(0))
    assert batch.obs.shape == (5, 2, 2)
    vec.close()


# --- workers end with their parent, however it dies (issue 25 item 2) ------------------------

PARENT = """
import functools, os, sys, time
import gymnasium as gym
sys.path.insert(0, {root!r})
from spacerl.envs.subproc import SubprocVecEnv
vec = SubprocVecEnv(functools.partial(gym.make, "CartPole-v1"), 2, workers=2, start_method={method!r})
print(" ".join(map(str, vec.worker_pids())), flush=True)
time.sleep(120)
"""


def _alive(pid: int) -> bool:
    """Whether ``pid`` runs (a zombie waiting to be reaped counts as ended)."""
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:
        return False


def _descendants(pid: int) -> list[int]:
    kids = {}
    for d in os.listdir("/proc"):
        if d.isdigit():
            try:
                with open(f"/proc/{d}/stat") as f:
                    kids.setdefault(int(f.read().rsplit(")", 1)[1].split()[1]), []).append(int(d))
            except OSError:
                pass
    out, todo = [], [pid]
    while todo:
        for k in kids.get(todo.pop(), []):
            out.append(k)
            todo.append(k)
    return out


def _wait_gone(pids, seconds=10.0):
    import time

    end = time.monotonic() + seconds
    while time.monotonic() < end and any(_alive(p) for p in pids):
        time.sleep(0.1)
    return [p for p in pids if _alive(p)]


def _kill_parent_and_check(proc, pids):
    import time

    try:
        assert pids and all(_alive(p) for p in pids)
        time.sleep(0.5)  # the workers are past their start-up
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=10)
        left = _wait_gone(pids)
        assert not left, f"workers {left} outlived their SIGKILLed parent"
    finally:
        for p in pids:
            if _alive(p):
                os.kill(p, signal.SIGKILL)


@pytest.mark.skipif(not os.path.isdir("/proc"), reason="needs /proc")
@pytest.mark.parametrize("method", ["fork", "spawn", "forkserver"])
def test_workers_end_when_their_parent_is_killed(method):
    import subprocess
    import sys

    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    code = PARENT.format(root=root, method=method)
    proc = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True)
    pids = [int(p) for p in proc.stdout.readline().split()]
    _kill_parent_and_check(proc, pids)


@pytest.mark.skipif(not os.path.isdir("/proc"), reason="needs /proc")
def test_a_killed_training_with_env_workers_leaves_no_process(tmp_path):
    import subprocess
    import sys
    import time

    proc = subprocess.Popen([sys.executable, "-m", "spacerl.cli", "train", "--task", "CartPole-v1", "--algo", "trpo",
                             "--env-workers", "2", "--num-envs", "2", "--batch-size", "200000", "--updates", "5",
                             "--no-progress", "--no-tensorboard", "--out", str(tmp_path / "run")],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        pids, end = [], time.monotonic() + 120
        while len(pids) < 2 and time.monotonic() < end and proc.poll() is None:
            time.sleep(0.2)
            pids = _descendants(proc.pid)
    except BaseException:
        proc.kill()
        raise
    _kill_parent_and_check(proc, pids)


SUMO_PARENT = """
import sys, time
sys.path.insert(0, {root!r})
from spacerl.tasks import make_vec_env
vec = make_vec_env("Grid", 2, sumo={sumo!r})
vec.reset([1, 2])
print("ready", flush=True)
time.sleep(120)
"""


@pytest.mark.skipif(not os.path.isdir("/proc"), reason="needs /proc")
@pytest.mark.parametrize("sumo", ["libsumo", "traci"])
def test_a_killed_parent_of_sumo_copies_leaves_no_worker_nor_sumo(sumo):
    import subprocess
    import sys

    pytest.importorskip(sumo)
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    proc = subprocess.Popen([sys.executable, "-c", SUMO_PARENT.format(root=root, sumo=sumo)], stdout=subprocess.PIPE,
                            text=True)
    try:
        while (line := proc.stdout.readline()) and line.strip() != "ready":  # traci prints "Retrying ..."
            pass
        assert line.strip() == "ready"
    except BaseException:
        proc.kill()
        raise
    pids = _descendants(proc.pid)  # the two workers, and under traci their sumo processes
    assert len(pids) >= (4 if sumo == "traci" else 2), pids
    _kill_parent_and_check(proc, pids)


@pytest.mark.skipif(not os.path.isdir("/proc"), reason="needs /proc")
def test_a_program_started_dying_with_parent_ends_with_it():
    """What keeps a sumo that never got its TraCI connection from outliving a killed worker."""
    import subprocess
    import sys

    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    code = (f"import subprocess, sys, time; sys.path.insert(0, {root!r})\n"
            "from spacerl.procs import dying_with_parent\n"
            "p = subprocess.Popen(dying_with_parent(['sleep', '120']))\n"
            "time.sleep(0.5); print(p.pid, flush=True); time.sleep(120)\n")
    proc = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True)
    pids = [int(proc.stdout.readline())]
    with open(f"/proc/{pids[0]}/cmdline") as f:
        assert f.read().split("\0")[0] == "sleep"  # the wrapper exec'd the program itself
    _kill_parent_and_check(proc, pids)


def test_the_restart_warning_names_one_copy_and_stands_on_its_own_line(capfd):
    """Issue 25 item 10: it said "copies 2–2" and was glued to the progress bar."""
    from tqdm import tqdm

    vec = SubprocVecEnv(Walk, 3, workers=3)
    with tqdm(total=10, file=__import__("sys").stderr, disable=False) as bar:
        bar.update(1)
        capfd.readouterr()
        run(vec, steps=3, kill_at=1)
    err = capfd.readouterr().err
    line = [ln for ln in err.replace("\r", "\n").splitlines() if "warning:" in ln][0]
    assert line.startswith("warning: environment worker 1 (copy 1) died"), err


@pytest.mark.skipif(not os.path.isdir("/proc"), reason="needs /proc")
def test_a_killed_experiment_leaves_no_pool_process(tmp_path):
    import subprocess
    import sys
    import time

    proc = subprocess.Popen([sys.executable, "-m", "spacerl.cli", "experiment", "fig10", "--tasks", "PointCircle",
                             "--seeds", "1", "--methods", "cpo,pcpo", "--updates", "500", "--batch-size", "400",
                             "--workers", "2", "--out", str(tmp_path / "x")],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        pids, end = [], time.monotonic() + 120
        while time.monotonic() < end and proc.poll() is None and not list((tmp_path / "x").glob("runs/*/progress.csv")):
            time.sleep(0.2)  # until a run is under way in a pool process
        pids = _descendants(proc.pid)
    except BaseException:
        proc.kill()
        raise
    assert proc.poll() is None, "the experiment ended before it could be killed"
    _kill_parent_and_check(proc, pids)
