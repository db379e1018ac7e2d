"""What is left of a grid: `spacerl experiment ... --out DIR --dry-run` with each run's state and time."""

from __future__ import annotations

import statistics

from spacerl.cli import main
from spacerl.experiments.left import RunLeft, describe, runs_left, summary
from spacerl.io import read_csv


def _specs(out, updates, seeds):
    from spacerl.experiments.grids import expand

    return expand("fig10", ["PointGather"], seeds, "quick", updates, 300, 0, ["space", "pcpo"], {}, None)


def test_dry_run_gives_each_runs_state_and_its_time_at_the_measured_seconds(tmp_path, capsys):
    out = tmp_path / "grid"
    assert main(["experiment", "fig10", "--tasks", "PointGather", "--methods", "space,pcpo", "--updates", "2",
                 "--batch-size", "300", "--seeds", "1", "--out", str(out), "--workers", "1"]) == 0
    # the same grid extended to 5 updates and 2 seeds: seed 0's runs are at update 2, seed 1's are new
    left = {r.run_id: r for r in runs_left(out, _specs(out, 5, 2))}
    assert len(left) == 4
    own = {}
    for run_id, r in left.items():
        if "-s0-" in run_id:
            assert (r.status, r.at, r.updates) == ("partial", 2, 5)
            per = statistics.median(float(x["update_seconds"]) for x in read_csv(out / "runs" / run_id / "progress.csv"))
            own[run_id.split("-")[1]] = per
            assert r.seconds == per * 3  # its own seconds per update times the 3 updates left
    for run_id, r in left.items():
        if "-s1-" in run_id:  # a new run: the same task, algorithm and batch size's measurement, 5 updates
            assert (r.status, r.at) == ("new", 0)
            assert r.seconds == own[run_id.split("-")[1]] * 5
    capsys.readouterr()
    assert main(["experiment", "fig10", "--tasks", "PointGather", "--methods", "space,pcpo", "--updates", "5",
                 "--batch-size", "300", "--seeds", "2", "--out", str(out), "--dry-run"]) == 0
    text = capsys.readouterr().out
    assert text.count("[at update 2: about") == 2 and text.count("[new: about") == 2
    assert "4 runs: 0 done, 2 started, 2 to start; about" in text
    # at the grid's own budget every run is done, and nothing is left
    capsys.readouterr()
    assert main(["experiment", "fig10", "--tasks", "PointGather", "--methods", "space,pcpo", "--updates", "2",
                 "--batch-size", "300", "--seeds", "1", "--out", str(out), "--dry-run"]) == 0
    text = capsys.readouterr().out
    assert text.count("[done]") == 2 and "2 runs: 2 done, 0 started, 0 to start\n" in text


def test_a_run_with_nothing_measured_has_no_estimate_and_the_total_says_so():
    runs = [RunLeft("a", "partial", 3, 10, 700.0), RunLeft("b", "new", 0, 10, None), RunLeft("c", "done", 10, 10, 0.0)]
    assert describe(runs[0]) == " [at update 3: about 12 min left]"
    assert describe(runs[1]) == " [new]"
    assert describe(RunLeft("d", "new", 0, 10, 7200.0)) == " [new: about 2.0 h]"
    text = summary(runs, "OUT")
    assert text == ("3 runs: 1 done, 1 started, 1 to start; about 0.2 core-hours left at the seconds per update "
                    "measured in OUT (1 run with no measurement left out)")
    assert summary(runs[1:2], "OUT").endswith("no measurement to estimate their time from")


def test_dry_run_without_an_output_directory_lists_the_runs_only(capsys):
    assert main(["experiment", "fig12", "--tasks", "PointCircle", "--seeds", "1", "--dry-run"]) == 0
    text = capsys.readouterr().out
    assert " [new" not in text and " [done" not in text and text.strip().endswith("\n2 runs")


def _grid_left(*args):
    import subprocess
    import sys
    from pathlib import Path

    root = Path(__file__).resolve().parent.parent
    return subprocess.run([sys.executable, str(root / "scripts" / "grid_left.py"), *args], capture_output=True,
                          text=True, cwd=root, timeout=300)


def test_grid_left_counts_a_stages_runs_and_the_selections_picks_by_stand_ins():
    done = _grid_left("results/run_study.sh", "point-learning", "selection-ant")
    assert done.returncode == 0, done.stderr
    rows = {ln.split(" | ")[0].strip("| "): ln.strip("|").split("|") for ln in done.stdout.splitlines()
            if ln.startswith("| ") and not ln.startswith("| stage")}
    # the point tasks' TRPO and PCPO, 3 seeds each, all committed and finished
    assert [c.strip() for c in rows["point-learning"][1:5]] == ["12", "12", "0", "0"]
    # ant circle's PCPO (3 seeds) and three picked candidates × 3 seeds: "paper" in their place would be 6 runs
    counts = [int(c) for c in rows["selection-ant"][1:5]]
    assert counts[0] == 12 and sum(counts[1:]) == 12
    assert "core-hours left" in done.stdout


def test_grid_left_refuses_a_missing_script_and_an_unknown_stage_in_one_error_line():
    for args in (["no-such-script.sh"], ["results/run_study.sh", "no-such-stage"]):
        done = _grid_left(*args)
        assert done.returncode == 2 and done.stdout == ""
        lines = done.stderr.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith("error: ") and "Traceback" not in done.stderr
