"""The thread policy (issue 25 item 1): one torch thread unless the machine has cores to spare."""

import torch

import spacerl.trainer as trainer_mod
from spacerl.trainer import ThreadPolicy


class FakeClock:
    """perf_counter, process_time and /proc/stat's busy ticks, moved by hand."""

    def __init__(self, monkeypatch, cores=2):
        self.wall = self.cpu = 0.0
        self.busy = 0
        monkeypatch.setattr(trainer_mod, "usable_cores", lambda: cores)
        monkeypatch.setattr(trainer_mod.os, "sched_getaffinity", lambda pid: set(range(cores)), raising=False)
        monkeypatch.setattr(trainer_mod, "_busy_jiffies", lambda cpus: self.busy)
        monkeypatch.setattr(trainer_mod.time, "perf_counter", lambda: self.wall)
        monkeypatch.setattr(trainer_mod.time, "process_time", lambda: self.cpu)
        for v in trainer_mod.THREAD_ENV_VARS:
            monkeypatch.delenv(v, raising=False)

    def phase(self, policy, seconds, own_cores, other_cores):
        """One training phase of ``seconds`` in which we use ``own_cores`` and others ``other_cores``."""
        policy.begin()
        self.wall += seconds
        self.cpu += seconds * own_cores
        self.busy += round(100 * seconds * (own_cores + other_cores))
        policy.end()
        return policy.threads


def test_default_starts_on_one_thread_and_takes_free_cores(monkeypatch):
    before = torch.get_num_threads()
    clock = FakeClock(monkeypatch)
    p = ThreadPolicy(None)
    try:
        assert p.adaptive and p.threads == 1 and torch.get_num_threads() == 1
        assert clock.phase(p, 1.0, own_cores=1, other_cores=0) == 2  # alone: both cores
        assert torch.get_num_threads() == 1  # the count changes at the next phase
        p.begin()
        assert torch.get_num_threads() == 2
        p.end()
    finally:
        p.restore()
    assert torch.get_num_threads() == before


def test_default_stays_on_one_thread_beside_another_job(monkeypatch):
    clock = FakeClock(monkeypatch)
    p = ThreadPolicy(None)
    try:
        assert clock.phase(p, 1.0, own_cores=1, other_cores=1) == 1  # another run on the other core
        assert clock.phase(p, 1.0, own_cores=1, other_cores=0.7) == 1
        assert clock.phase(p, 1.0, own_cores=1, other_cores=0.1) == 2  # the other job ended
        assert clock.phase(p, 1.0, own_cores=2, other_cores=1.2) == 1  # a new one started
    finally:
        p.restore()


def test_short_phases_are_summed_before_deciding(monkeypatch):
    clock = FakeClock(monkeypatch)
    p = ThreadPolicy(None)
    try:
        assert clock.phase(p, 0.1, own_cores=1, other_cores=0) == 1  # too short a window to judge
        assert clock.phase(p, 0.1, own_cores=1, other_cores=0) == 1
        assert clock.phase(p, 0.2, own_cores=1, other_cores=0) == 2
    finally:
        p.restore()


def test_setting_and_environment_variables_win(monkeypatch):
    clock = FakeClock(monkeypatch)
    p = ThreadPolicy(3)
    try:
        assert not p.adaptive and torch.get_num_threads() == 3
        assert clock.phase(p, 1.0, own_cores=1, other_cores=1) == 3
    finally:
        p.restore()
    monkeypatch.setenv("OMP_NUM_THREADS", "2")
    torch.set_num_threads(2)  # what torch does when it starts with OMP_NUM_THREADS=2
    try:
        p = ThreadPolicy(None)
        assert not p.adaptive and p.threads == 2
        assert clock.phase(p, 1.0, own_cores=2, other_cores=1) == 2
        p.restore()
    finally:
        torch.set_num_threads(1)


def test_single_core_machine_uses_one_thread(monkeypatch):
    clock = FakeClock(monkeypatch, cores=1)
    p = ThreadPolicy(None)
    try:
        assert clock.phase(p, 1.0, own_cores=1, other_cores=0) == 1
    finally:
        p.restore()
