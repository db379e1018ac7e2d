"""The thread policy (issue 25 item 1): decided once per run from the load while it starts."""

import dataclasses

import pytest
import torch

import spacerl.trainer as trainer_mod
from spacerl.trainer import ThreadPolicy


class FakeMachine:
    """perf_counter, process_time and /proc/stat's busy ticks, moved by hand."""

    def __init__(self, monkeypatch, cores=2):
        self.wall = self.cpu = 0.0
        self.busy = 0
        monkeypatch.setattr(trainer_mod, "usable_cores", lambda: cores)
        monkeypatch.setattr(trainer_mod.os, "sched_getaffinity", lambda pid: set(range(cores)), raising=False)
        monkeypatch.setattr(trainer_mod, "_busy_jiffies", lambda cpus: self.busy)
        monkeypatch.setattr(trainer_mod.time, "perf_counter", lambda: self.wall)
        monkeypatch.setattr(trainer_mod.time, "process_time", lambda: self.cpu)
        monkeypatch.setattr(trainer_mod.time, "sleep", lambda s: self.run(s, 0, self.other))
        self.other = 0.0
        for v in trainer_mod.THREAD_ENV_VARS:
            monkeypatch.delenv(v, raising=False)

    def run(self, seconds, own_cores, other_cores):
        """``seconds`` pass in which we use ``own_cores`` and the rest of the machine ``other_cores``."""
        self.other = other_cores
        self.wall += seconds
        self.cpu += seconds * own_cores
        self.busy += round(100 * seconds * (own_cores + other_cores))


def _policy_after_start(machine, seconds, other):
    p = ThreadPolicy(None)
    machine.run(seconds, 1, other)  # start-up and the first batch's sampling
    return p, p.begin()


def test_alone_on_an_idle_machine_it_takes_every_core(monkeypatch):
    before = torch.get_num_threads()
    machine = FakeMachine(monkeypatch)
    p, threads = _policy_after_start(machine, 2.0, other=0.05)
    try:
        assert threads == 2 and torch.get_num_threads() == 2
        machine.run(5.0, 2, 1.5)  # another job starts later: the run keeps its count
        assert p.begin() == 2
    finally:
        p.restore()
    assert torch.get_num_threads() == before


def test_beside_another_job_it_takes_one_thread(monkeypatch):
    for other in (1.0, 0.5, 0.25):
        machine = FakeMachine(monkeypatch)
        p, threads = _policy_after_start(machine, 2.0, other=other)
        try:
            assert threads == 1 and torch.get_num_threads() == 1, other
            assert abs(p.last_load - other) < 0.02
        finally:
            p.restore()


def test_a_short_start_is_measured_for_at_least_the_minimum_window(monkeypatch):
    machine = FakeMachine(monkeypatch)
    p, threads = _policy_after_start(machine, 0.01, other=1.0)  # the sleep sees the other job too
    try:
        assert threads == 1 and machine.wall >= ThreadPolicy.MIN_WINDOW
    finally:
        p.restore()


def test_setting_environment_variables_and_a_recorded_count_win(monkeypatch):
    machine = FakeMachine(monkeypatch)
    p = ThreadPolicy(3)
    machine.run(1.0, 1, 0)
    try:
        assert p.begin() == 3
    finally:
        p.restore()
    p = ThreadPolicy(None)
    p.fix(2)  # what a resumed run's checkpoint says
    machine.run(1.0, 1, 1.0)
    try:
        assert p.begin() == 2
    finally:
        p.restore()
    monkeypatch.setenv("OMP_NUM_THREADS", "2")
    torch.set_num_threads(2)  # what torch does when it starts with OMP_NUM_THREADS=2
    try:
        p = ThreadPolicy(None)
        machine.run(1.0, 1, 1.0)
        assert p.begin() == 2
        p.restore()
    finally:
        torch.set_num_threads(1)


def test_single_core_machine_uses_one_thread(monkeypatch):
    machine = FakeMachine(monkeypatch, cores=1)
    p, threads = _policy_after_start(machine, 1.0, other=0)
    try:
        assert threads == 1
    finally:
        p.restore()


def test_the_count_is_recorded_and_a_resumed_run_keeps_it(tmp_path, monkeypatch):
    import json

    from safetensors import safe_open

    import spacerl

    for v in trainer_mod.THREAD_ENV_VARS:
        monkeypatch.delenv(v, raising=False)
    spacerl.train("PointCircle", algo="trpo", run_dir=tmp_path / "r", updates=1, batch_size=400, progress=False)
    with safe_open(str(tmp_path / "r" / "checkpoint.safetensors"), "pt") as f:
        state = json.loads(f.metadata()["spacerl"])["state"]
    assert state["torch_threads"] in range(1, trainer_mod.usable_cores() + 1)
    fixed = []
    real_fix = ThreadPolicy.fix
    monkeypatch.setattr(ThreadPolicy, "fix", lambda self, n: (fixed.append(n), real_fix(self, n)))
    spacerl.train(run_dir=tmp_path / "r", resume=True, updates=2, progress=False)
    assert fixed == [state["torch_threads"]]



def _state(run_dir):
    import json

    from safetensors import safe_open

    with safe_open(str(run_dir / "checkpoint.safetensors"), "pt") as f:
        return json.loads(f.metadata()["spacerl"])["state"]


def _recorded(run_dir):
    import json

    from safetensors import safe_open

    with safe_open(str(run_dir / "checkpoint.safetensors"), "pt") as f:
        state = json.loads(f.metadata()["spacerl"])["state"]
    config = json.loads((run_dir / "config.json").read_text())["config"]
    return state["torch_threads"], config["torch_threads"]


def test_an_explicit_environment_beats_the_record_and_says_so(tmp_path, monkeypatch, capfd):
    import spacerl

    monkeypatch.setenv("OMP_NUM_THREADS", "2")
    torch.set_num_threads(2)  # what torch does when it starts with OMP_NUM_THREADS=2
    try:
        spacerl.train("PointCircle", algo="trpo", run_dir=tmp_path / "r", updates=1, batch_size=400, progress=False)
    finally:
        torch.set_num_threads(1)
    assert _recorded(tmp_path / "r") == (2, None)
    capfd.readouterr()
    monkeypatch.setenv("OMP_NUM_THREADS", "1")
    spacerl.train(run_dir=tmp_path / "r", resume=True, updates=2, progress=False)
    assert _recorded(tmp_path / "r") == (1, None)
    assert "torch threads 1 from update 2 (it was trained with 2)" in capfd.readouterr().err


def test_a_resumed_run_takes_another_thread_count_and_records_it(tmp_path, monkeypatch, capfd):
    import spacerl
    from spacerl.errors import SpaceRLError

    for v in trainer_mod.THREAD_ENV_VARS:
        monkeypatch.delenv(v, raising=False)
    run = tmp_path / "r"
    spacerl.train("PointCircle", algo="trpo", run_dir=run, updates=1, batch_size=400, progress=False, torch_threads=2)
    assert _recorded(run) == (2, 2)
    capfd.readouterr()
    spacerl.train(run_dir=run, resume=True, updates=2, progress=False, torch_threads=1)
    assert _recorded(run) == (1, 1)  # config.json too: a later resume keeps the new count
    assert _state(run)["thread_changes"] == [[2, 2, 1]]  # and the checkpoint says from where
    assert "torch threads 1 from update 2 (it was trained with 2)" in capfd.readouterr().err
    spacerl.train(run_dir=run, resume=True, updates=3, progress=False)
    assert _recorded(run) == (1, 1) and "torch threads" not in capfd.readouterr().err
    with pytest.raises(SpaceRLError, match="torch_threads must be a positive integer"):
        spacerl.train(run_dir=run, resume=True, updates=4, progress=False, torch_threads=0)


def test_a_sweep_follows_omp_num_threads_for_new_and_resumed_runs(tmp_path, monkeypatch, capfd):
    from spacerl.experiments import runner
    from spacerl.experiments.grids import expand

    for v in trainer_mod.THREAD_ENV_VARS:
        monkeypatch.delenv(v, raising=False)
    monkeypatch.setattr(runner.os, "cpu_count", lambda: 4)
    assert runner.threads_per_run(1) == 4
    assert runner.threads_per_run(2) == 2
    monkeypatch.setenv("OMP_NUM_THREADS", "1")  # results/chains.sh: two one-worker sweeps side by side
    assert runner.threads_per_run(1) == 1
    # a run a sweep started with two threads, resumed by a sweep at OMP_NUM_THREADS=1
    spec = expand("fig12", ["PointCircle"], 1, updates=2, batch_size=400)[0]
    out = tmp_path / "out"
    first = dataclasses.replace(spec, updates=1)
    assert runner.execute_run(dataclasses.asdict(first), str(out), 2)["status"] == "ran"
    run = out / "runs" / spec.run_id
    assert _recorded(run) == (2, 2)
    assert runner.execute_run(dataclasses.asdict(spec), str(out), 2)["status"] == "resumed"
    assert _recorded(run) == (1, 1)
    # the notice goes to stderr, which is the run's log in a sweep's worker (pytest keeps sys.stderr here)
    assert "torch threads 1 from update 2" in (run / "run.log").read_text() + capfd.readouterr().err


def test_thread_changes_read_back_and_a_corrupt_record_is_refused():
    from spacerl.errors import SpaceRLError
    from spacerl.state import RunState

    base = RunState(update=3, env_steps=30).to_dict()
    assert "thread_changes" not in base  # older checkpoints and unchanged runs: no key
    assert RunState.from_dict({**base, "thread_changes": [[2, 2, 1]]}).thread_changes == [[2, 2, 1]]
    with pytest.raises(SpaceRLError, match="thread_changes"):
        RunState.from_dict({**base, "thread_changes": [[2, "two", 1]]})
