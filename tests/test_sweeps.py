"""Sweeps that survive (issue 13): a killed worker is replaced and its run resumed, a failing run
is recorded and the rest of the sweep finishes, on the local pool and on Ray."""

from __future__ import annotations

import csv
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from spacerl.cli import main
from spacerl.experiments.grids import RunSpec, expand
from spacerl.experiments.runner import LOG, RUNS, run_local, sweep_summary
from spacerl.trainer import TIMING_COLUMNS

GRID = ["fig12", "--tasks", "PointCircle", "--updates", "8", "--batch-size", "2000", "--seeds", "2"]


def rows_of(out: Path) -> dict[str, list[dict]]:
    result = {}
    for run in sorted((out / RUNS).iterdir()):
        if run.is_dir():
            with open(run / "progress.csv", newline="") as f:
                result[run.name] = [{k: v for k, v in r.items() if k not in TIMING_COLUMNS} for r in csv.DictReader(f)]
    return result


def children(pid: int) -> list[tuple[int, str]]:
    """(pid, command line) of the processes whose parent is ``pid``."""
    out = []
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            stat = (entry / "stat").read_text()
            cmd = (entry / "cmdline").read_bytes().replace(b"\0", b" ").decode(errors="replace")
        except OSError:
            continue
        if int(stat.rsplit(")", 1)[1].split()[1]) == pid:
            out.append((int(entry.name), cmd))
    return out


def wait_for_rows(out: Path, n: int, timeout: float = 120.0) -> None:
    deadline = time.time() + timeout
    while time.time() < deadline:
        for p in (out / RUNS).glob("*/progress.csv") if (out / RUNS).exists() else []:
            try:
                if len(p.read_text().splitlines()) > n:
                    return
            except OSError:
                pass
        time.sleep(0.05)
    raise AssertionError("no run got going")


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    out = tmp_path_factory.mktemp("ref")
    assert main(["experiment", *GRID, "--out", str(out), "--workers", "2"]) == 0
    return rows_of(out)


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="finds the pool's workers in /proc")
def test_a_killed_local_worker_is_replaced_and_its_run_resumed(tmp_path, reference):
    out = tmp_path / "sweep"
    proc = subprocess.Popen([sys.executable, "-m", "spacerl.cli", "experiment", *GRID, "--out", str(out),
                             "--workers", "2"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        wait_for_rows(out, 2)
        workers = [pid for pid, cmd in children(proc.pid) if "spawn_main" in cmd and "resource_tracker" not in cmd]
        assert workers, children(proc.pid)
        os.kill(workers[0], signal.SIGKILL)
        stdout, stderr = proc.communicate(timeout=300)
    finally:
        proc.kill()
    assert proc.returncode == 0, stderr
    assert "worker process died" in stderr and "Traceback" not in stderr
    assert "retried after a lost worker" in stdout
    assert rows_of(out) == reference  # every run finished with the rows of the uninterrupted sweep
    assert not list((out / RUNS).glob("*.lock"))  # the dead worker's lock did not survive


def test_a_failing_run_is_recorded_and_the_others_finish(tmp_path, monkeypatch, capsys):
    good = expand("fig12", ["PointCircle"], 1, updates=2, batch_size=500)
    bad = RunSpec("fig12", "broken", "PointCircle", "space", str(tmp_path / "missing.safetensors"), 0, 2,
                  dict(batch_size=500))
    results = run_local([*good, bad], tmp_path / "out", workers=2)
    by_id = {r["run_id"]: r for r in results}
    assert by_id[bad.run_id]["status"] == "failed" and "missing.safetensors" in by_id[bad.run_id]["error"]
    log = Path(by_id[bad.run_id]["log"])
    assert log == tmp_path / "out" / RUNS / bad.run_id / LOG and "Traceback" in log.read_text()
    assert all(by_id[s.run_id]["status"] == "ran" for s in good)
    text, ok = sweep_summary(results)
    assert not ok and "FAILED" in text and bad.run_id in text
    # the logs of the good runs hold what the runs printed
    assert all((tmp_path / "out" / RUNS / s.run_id / LOG).read_text() for s in good)

    # the command line: the sweep finishes, exits 1 naming the failure, and prints no traceback
    import spacerl.experiments.cli as exp_cli

    monkeypatch.setattr(exp_cli, "expand", lambda *a, **k: [*good, bad])
    rc = main(["experiment", "fig12", "--tasks", "PointCircle", "--out", str(tmp_path / "out")])  # good runs: done
    err = capsys.readouterr().err
    assert rc == 1 and bad.run_id in err and "Traceback" not in err and "error:" in err


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="finds Ray's workers in /proc")
def test_a_killed_ray_worker_is_retried_and_its_run_resumed(tmp_path, reference):
    pytest.importorskip("ray")
    out = tmp_path / "sweep"
    proc = subprocess.Popen([sys.executable, "-m", "spacerl.cli", "experiment", *GRID, "--out", str(out),
                             "--executor", "ray", "--workers", "2"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        wait_for_rows(out, 2, timeout=240)
        victims = []
        for entry in Path("/proc").iterdir():
            if entry.name.isdigit():
                try:
                    cmd = (entry / "cmdline").read_bytes().decode(errors="replace")
                except OSError:
                    continue
                if cmd.startswith("ray::execute_run"):
                    victims.append(int(entry.name))
        assert victims
        os.kill(victims[0], signal.SIGKILL)
        stdout, stderr = proc.communicate(timeout=400)
    finally:
        proc.kill()
    assert proc.returncode == 0, stderr[-3000:]
    assert rows_of(out) == reference
