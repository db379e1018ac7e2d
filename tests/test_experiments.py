"""Experiment grids: expansion, both executors on a tiny grid, skipping finished runs, outputs."""

import csv

import pytest

from spacerl.cli import main
from spacerl.experiments.grids import EXPERIMENTS, expand
from spacerl.experiments.report import SUMMARY_COLUMNS

TINY = ["--updates", "2", "--batch-size", "500", "--seeds", "2"]


def test_grids_have_the_papers_methods():
    methods = {n: sorted({s.label for s in expand(n, ["PointCircle"], 1)}) for n in EXPERIMENTS}
    assert len(methods["fig10"]) == 7 and "SPACE (π_B^cost)" in methods["fig10"]
    assert {"d-CPO", "d-PCPO", "pre-training"} <= set(methods["fig13"])
    assert len(methods["fig11"]) == 3 and len(methods["fig15"]) == 3
    specs = expand("fig15", ["PointCircle", "PointGather"], 5)
    assert len(specs) == 3 * 2 * 5 and {s.seed for s in specs} == set(range(5))
    assert {s.settings["hd0"] for s in specs} == {1.0, 5.0, 25.0}


def test_budgets():
    quick = expand("fig12", ["PointGather"], 1, "quick")
    paper = expand("fig12", ["PointGather"], 1, "paper")
    assert {s.updates for s in paper} == {1200} and {s.settings["batch_size"] for s in paper} == {50_000}
    assert all(q.updates < p.updates for q, p in zip(quick, paper))
    over = expand("fig12", ["PointGather"], 1, "paper", updates=7, batch_size=300)
    assert {s.updates for s in over} == {7} and {s.settings["batch_size"] for s in over} == {300}
    shifted = expand("fig12", ["PointGather"], 3, first_seed=5)
    assert {s.seed for s in shifted} == {5, 6, 7}
    assert not {s.run_id for s in shifted} & {s.run_id for s in expand("fig12", ["PointGather"], 5)}
    t2 = expand("table2", ["PointCircle"], 1)
    assert {s.settings["batch_size"] for s in t2} == {50_000}


def test_all_tasks_with_their_quick_budgets_and_figure_baselines(capsys, tmp_path):
    from spacerl.experiments.grids import QUICK_BUDGETS
    from spacerl.tasks import TASKS

    assert set(QUICK_BUDGETS) == set(TASKS) and len(TASKS) == 7
    assert main(["experiment", "fig10", "--tasks", "all", "--seeds", "1", "--out", str(tmp_path / "x"), "--dry-run"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[-1] == f"{7 * 7} runs"
    for task, (updates, batch) in QUICK_BUDGETS.items():
        mine = [ln for ln in lines if ln.startswith(task + "-")]
        assert len(mine) == 7 and all(f"{updates} updates of {batch:,} samples" in ln for ln in mine), mine
    racing = expand("fig10", ["CarRacing"], 1)
    assert {s.baseline for s in racing} == {"builtin:demo", None}  # the paper guides car-racing by demonstrations
    assert [s.label for s in expand("fig11", ["CarRacing"], 1)][0] == "SPACE (π_B^demo)"


def test_figures_share_identical_runs():
    ids = lambda n: {s.run_id for s in expand(n, ["PointCircle"], 1)}  # noqa: E731
    # SPACE guided by the cost baseline with Table 1's settings is one run, whatever the figure
    assert ids("fig10") & ids("fig11") & ids("fig12") & ids("fig14") & ids("fig15")
    # ... and the explicit KL projection of Fig. 14 is Table 1's default for the point tasks
    assert len(ids("fig14")) == 2


def test_unknown_names_are_clear_errors(capsys, tmp_path):
    for args in (["fig99"], ["fig10", "--tasks", "AntCircle2"], ["fig10", "--tasks", "Nope"]):
        try:
            rc = main(["experiment", *args, "--out", str(tmp_path)])
        except SystemExit as exc:
            rc = exc.code
        err = capsys.readouterr().err
        assert rc == 2 and err.startswith("error:") and "Traceback" not in err


def read_summary(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def test_local_executor_tiny_grid_and_rerun_skips(tmp_path, capsys):
    out = tmp_path / "exp"
    assert main(["experiment", "fig13", "--tasks", "PointCircle", *TINY, "--out", str(out), "--workers", "2"]) == 0
    rows = read_summary(out / "summary.csv")
    assert list(rows[0]) == SUMMARY_COLUMNS
    assert len(rows) == 4 * 2 and {r["method"] for r in rows} == {"SPACE (π_B^cost)", "d-CPO", "d-PCPO", "pre-training"}
    assert all(r["updates"] == "2" for r in rows)
    assert (out / "fig13_PointCircle.png").stat().st_size > 0
    assert "fig13" in (out / "commands.txt").read_text()
    stamps = {p: p.stat().st_mtime_ns for p in (out / "runs").glob("*/progress.csv")}
    assert len(stamps) == 8
    # a finished command re-run skips every run
    assert main(["experiment", "fig13", "--tasks", "PointCircle", *TINY, "--out", str(out)]) == 0
    assert {p: p.stat().st_mtime_ns for p in (out / "runs").glob("*/progress.csv")} == stamps
    # more updates: the same runs are resumed, not restarted
    assert main(["experiment", "fig13", "--tasks", "PointCircle", "--updates", "3", "--batch-size", "500",
                 "--seeds", "2", "--out", str(out)]) == 0
    rows3 = read_summary(out / "summary.csv")
    assert all(r["updates"] == "3" for r in rows3)
    assert len(list((out / "runs").iterdir())) == 8


def test_table2_and_fig10_outputs(tmp_path):
    out = tmp_path / "t2"
    assert main(["experiment", "table2", "--tasks", "PointGather", "--updates", "1", "--batch-size", "300",
                 "--seeds", "1", "--out", str(out)]) == 0
    md = (out / "table2.md").read_text()
    assert "| PointGather | space |" in md and "25.2" in md  # next to the paper's seconds
    assert main(["experiment", "fig10", "--tasks", "PointGather", "--updates", "1", "--batch-size", "300",
                 "--seeds", "1", "--out", str(out)]) == 0
    assert (out / "fig10_PointGather.png").stat().st_size > 0
    # one summary holds both experiments' rows
    assert {r["experiment"] for r in read_summary(out / "summary.csv")} == {"fig10", "table2"}


def test_ray_executor_tiny_grid(tmp_path):
    pytest.importorskip("ray")
    out = tmp_path / "ray"
    assert main(["experiment", "fig14", "--tasks", "PointGather", "--updates", "2", "--batch-size", "300",
                 "--seeds", "1", "--out", str(out), "--executor", "ray", "--workers", "2"]) == 0
    rows = read_summary(out / "summary.csv")
    assert len(rows) == 2 and {r["method"] for r in rows} == {"SPACE, KL projection", "SPACE, 2-norm projection"}
    # the local executor sees the Ray-made runs as finished
    stamps = {p: p.stat().st_mtime_ns for p in (out / "runs").glob("*/progress.csv")}
    assert main(["experiment", "fig14", "--tasks", "PointGather", "--updates", "2", "--batch-size", "300",
                 "--seeds", "1", "--out", str(out)]) == 0
    assert {p: p.stat().st_mtime_ns for p in (out / "runs").glob("*/progress.csv")} == stamps


def test_run_lock_excludes_a_second_worker_and_expires_with_its_holder(tmp_path):
    import os
    import socket
    import subprocess

    from spacerl.experiments.runner import RunLock

    run = tmp_path / "runs" / "r1"
    first, second = RunLock(run), RunLock(run)
    assert first.acquire() and not second.acquire()
    first.release()
    assert second.acquire()
    second.release()
    # a lock left by a process of this machine that has died is taken over at once
    dead = subprocess.Popen(["true"])
    dead.wait()
    first.path.write_text(f"{socket.gethostname()} {dead.pid}\n")
    assert RunLock(run).acquire()
    # a fresh lock of a live process (this one) is respected
    first.path.write_text(f"{socket.gethostname()} {os.getpid()}\n")
    assert not RunLock(run).acquire()


def test_run_counts_as_done_only_when_its_checkpoint_is(tmp_path):
    import spacerl
    from spacerl.experiments.runner import run_status
    from spacerl.io import read_csv

    run = tmp_path / "r"
    assert run_status(run, 2) == "new"
    spacerl.train("PointGather", algo="trpo", run_dir=run, updates=1, batch_size=300, progress=False)
    assert run_status(run, 1) == "done" and run_status(run, 2) == "partial"
    # killed after logging update 2 but before its checkpoint: progress.csv has 2 rows, the run is not done
    rows = read_csv(run / "progress.csv")
    with open(run / "progress.csv", "a") as f:
        f.write(",".join(rows[0].values()).replace(rows[0]["update"], "2", 1) + "\n")
    assert len(read_csv(run / "progress.csv")) == 2 and run_status(run, 2) == "partial"
    # a committed result keeps config.json and progress.csv only: done if complete, else new
    for heavy in run.glob("*.safetensors"):
        heavy.unlink()
    assert run_status(run, 2) == "done" and run_status(run, 3) == "new"


def test_rerunning_a_committed_grid_skips_its_runs(tmp_path, capsys):
    """The committed quick-budget runs (config.json and progress.csv only) are found done: the
    same command on a copy of them runs nothing and leaves their rows as they are."""
    import shutil
    from pathlib import Path

    runs = Path(__file__).resolve().parent.parent / "results" / "quick" / "runs"
    if not runs.is_dir():
        pytest.skip("no committed results")
    out = tmp_path / "quick"
    ids = {s.run_id for s in expand("fig12", ["PointGather"], 5)}
    for run_id in ids:
        shutil.copytree(runs / run_id, out / "runs" / run_id)
    before = {i: (out / "runs" / i / "progress.csv").read_text() for i in ids}
    assert main(["experiment", "fig12", "--tasks", "PointGather", "--seeds", "5", "--out", str(out)]) == 0
    assert "10 runs: 10 skipped" in capsys.readouterr().out
    assert before == {i: (out / "runs" / i / "progress.csv").read_text() for i in ids}


def test_run_ids_of_the_committed_quick_runs_are_stable():
    """New settings must not change the ids of existing runs: the committed quick-budget grid
    (results/quick/runs) is found again, so re-running its commands skips it."""
    from pathlib import Path

    from spacerl.experiments.grids import expand

    runs = Path(__file__).resolve().parent.parent / "results" / "quick" / "runs"
    if not runs.is_dir():
        pytest.skip("no committed results in this checkout")
    ids = {s.run_id for n in ("fig10", "fig11", "fig12", "fig13", "fig14", "fig15", "table2")
           for s in expand(n, ["PointCircle", "PointGather"], 5)}
    assert len(ids) == 215 and ids <= {p.name for p in runs.iterdir()}


def test_run_ids_of_the_committed_study_runs_are_stable():
    """The same for results/study: the point tasks' learning grid and the ant probes are found again."""
    from pathlib import Path

    from spacerl.experiments.grids import expand

    runs = Path(__file__).resolve().parent.parent / "results" / "study" / "runs"
    if not runs.is_dir():
        pytest.skip("no committed results in this checkout")
    ids = {s.run_id for s in expand("learning", ["PointCircle", "PointGather"], 3, "study")}
    ids |= {s.run_id for d in (0.01, 0.08) for s in expand("learning", ["AntCircle"], 1, "study", algos=["pcpo"],
                                                            settings={"delta": d})}
    assert len(ids) == 14 and ids <= {p.name for p in runs.iterdir()}


def test_a_figure_on_another_task_joins_the_summary_and_commands(tmp_path):
    """Running fig12 on a second task into the same directory keeps the first task's rows and
    command line; running it again on the same task replaces them (table2.md likewise)."""
    from spacerl.experiments.report import _merge_commands, _merge_summary, table2_markdown
    from spacerl.io import atomic_write_csv

    def row(exp, task, secs=1.0):
        return {c: "" for c in SUMMARY_COLUMNS} | {"experiment": exp, "task": task, "algo": "space", "seed": 0,
                                                   "samples_per_update": 100, "seconds_per_update": secs,
                                                   "sample_seconds": secs / 2, "train_seconds": secs / 2}

    path = tmp_path / "summary.csv"
    atomic_write_csv(path, SUMMARY_COLUMNS, [row("fig12", "PointCircle"), row("fig11", "PointCircle"),
                                             row("table2", "PointCircle", 2.0)])
    merged = _merge_summary(path, [row("fig12", "AntCircle")])
    assert sorted((r["experiment"], r["task"]) for r in merged) == [
        ("fig11", "PointCircle"), ("fig12", "AntCircle"), ("fig12", "PointCircle"), ("table2", "PointCircle")]
    again = _merge_summary(path, [row("fig12", "PointCircle", 9.0)])
    assert [float(r["seconds_per_update"]) for r in again if r["experiment"] == "fig12"] == [9.0]
    md = table2_markdown([r for r in merged if r["experiment"] == "table2"] + [row("table2", "AntCircle", 3.0)])
    assert "| PointCircle | space | 100 |" in md and "| AntCircle | space | 100 |" in md
    commands = tmp_path / "commands.txt"
    commands.write_text("spacerl experiment fig12 --tasks PointCircle,PointGather --seeds 5 --out x\n")
    text = _merge_commands(commands, "fig12", "spacerl experiment fig12 --tasks AntCircle --seeds 5 --out x")
    assert text.count("fig12") == 2
    commands.write_text(text)
    text = _merge_commands(commands, "fig12", "spacerl experiment fig12 --tasks AntCircle --seeds 3 --out x")
    assert text.count("fig12") == 2 and "--seeds 3" in text and "PointGather" in text


def test_a_subset_of_a_figure_keeps_the_other_methods_and_seeds_in_the_summary(tmp_path):
    """A call that runs only some of a figure's methods (--methods) or seeds (--first-seed)
    replaces those runs' rows and keeps the rest: the summary accumulates every run measured."""
    from spacerl.experiments.report import _merge_commands, _merge_summary
    from spacerl.io import atomic_write_csv

    def row(method, seed, ret=1.0):
        return {c: "" for c in SUMMARY_COLUMNS} | {"experiment": "fig10", "task": "AntGather", "method": method,
                                                   "seed": seed, "run_id": f"{method}-s{seed}",
                                                   "final_return": ret}

    path = tmp_path / "summary.csv"
    atomic_write_csv(path, SUMMARY_COLUMNS, [row(m, s) for m in ("SPACE", "PCPO", "CPO") for s in (0, 1)])
    merged = _merge_summary(path, [row("SPACE", 1, 7.0), row("PCPO", 1, 7.0)])
    assert sorted((r["method"], int(r["seed"])) for r in merged) == sorted(
        (m, s) for m in ("SPACE", "PCPO", "CPO") for s in (0, 1))
    assert sorted(float(r["final_return"]) for r in merged) == [1.0] * 4 + [7.0] * 2
    atomic_write_csv(path, SUMMARY_COLUMNS, merged)
    seed2 = _merge_summary(path, [row("SPACE", 2)])
    assert len(seed2) == 7
    commands = tmp_path / "commands.txt"
    full = "spacerl experiment fig10 --tasks AntGather --seeds 5 --out x"
    part = "spacerl experiment fig10 --tasks AntGather --methods space,pcpo --seeds 1 --first-seed 4 --out x"
    commands.write_text(full + "\n")
    text = _merge_commands(commands, "fig10", part)
    assert sorted(text.splitlines()) == sorted([full, part])
    commands.write_text(text)
    assert _merge_commands(commands, "fig10", part.replace("--seeds 1", "--seeds 2")).count("--first-seed 4") == 1


def test_commands_keep_an_extension_and_a_stable_order(tmp_path):
    """A run extended by ``--updates N`` keeps the command that extended it when the shorter call is
    run again (both lines stay: together they reproduce the run), and the file's order does not
    depend on the order the calls ran in, so a resumed chain does not rewrite it."""
    from spacerl.experiments.report import _merge_commands

    commands = tmp_path / "commands.txt"
    base = "spacerl experiment learning --tasks AntCircle --methods pcpo --seeds 1 --set delta=0.01 --out x"
    longer = base.replace("--out x", "--updates 5000 --out x")
    other = "spacerl experiment learning --tasks Grid --seeds 3 --out x"
    orders = []
    for calls in ((base, longer, other, base), (other, longer, base)):
        commands.unlink(missing_ok=True)
        for call in calls:
            commands.write_text(_merge_commands(commands, "learning", call))
        orders.append(commands.read_text())
    assert orders[0] == orders[1]
    assert longer in orders[0].splitlines() and base in orders[0].splitlines()


def test_options_grid_and_methods_filter(capsys, tmp_path):
    """The options grid (beyond the paper) has one distinct run per setting, even a setting whose
    value is falsy (π_B's log std = 0), and shares plain SPACE's run with fig10; --methods keeps
    only the named algorithms' methods and names an algorithm the figure lacks in one error line."""
    options = expand("options", ["PointGather"], 3, "paper")
    assert len({s.run_id for s in options}) == 4 * 3
    assert {s.run_id for s in options} & {s.run_id for s in expand("fig10", ["PointGather"], 3, "paper")}
    assert {s.settings.get("baseline_log_std") for s in options} == {None, 0.0}
    two = expand("fig10", ["PointGather", "PointCircle"], 5, "paper", algos=["space", "pcpo"])
    assert {s.algo for s in two} == {"space", "pcpo"} and len(two) == 2 * 2 * 5
    assert "options" not in EXPERIMENTS  # `experiment all` is the paper's figures only
    rc = main(["experiment", "fig10", "--methods", "space,spcae", "--out", str(tmp_path), "--dry-run"])
    err = capsys.readouterr().err
    assert rc == 2 and err.startswith("error:") and "spcae" in err and "Traceback" not in err


def test_learning_grid_shares_pcpo_with_fig10_and_runs_trpo():
    """The "learning" grid (issue 26) is the two reference learners: its PCPO run is fig10's (one
    run directory serves both), its TRPO is the reward-only learner without a baseline, and at
    the study budget both take Table 1's number of updates on every task."""
    from spacerl.config import TABLE1

    learning = expand("learning", ["PointCircle", "Grid"], 3, "study")
    assert sorted({s.algo for s in learning}) == ["pcpo", "trpo"] and len(learning) == 2 * 2 * 3
    fig10_pcpo = {s.run_id for s in expand("fig10", ["PointCircle", "Grid"], 3, "study", algos=["pcpo"])}
    assert {s.run_id for s in learning if s.algo == "pcpo"} == fig10_pcpo
    assert all(s.baseline is None for s in learning)
    assert {(s.task, s.updates) for s in learning} == {(t, TABLE1[t].updates) for t in ("PointCircle", "Grid")}
    assert "learning" not in EXPERIMENTS


def test_candidates_grid_holds_options_and_new_h_d_rules_with_distinct_runs():
    """Issue 28's candidates: the paper's SPACE (fig10's run), the options grid's three settings
    (their runs) and the h_D rules beyond the paper alone and combined — one run each, all SPACE."""
    cands = expand("candidates", ["PointGather"], 1, "study")
    ids = [s.run_id for s in cands]
    assert len(ids) == len(set(ids)) == 12 and {s.algo for s in cands} == {"space"}
    assert set(ids) >= {s.run_id for s in expand("options", ["PointGather"], 1, "study")}
    assert ids[0] == expand("fig10", ["PointGather"], 1, "study", algos=["space"])[0].run_id
    rules = [s.settings.get("hd_rule", "paper") for s in cands]
    assert rules.count("cost_ratio") == 2 and rules.count("jd_growth") == 3 and rules.count("geometric") == 2
    assert any("hd_rulejd_growth" in i for i in ids)  # the id says what differs
    assert [s.settings.get("divergence_gradient") for s in cands].count("direct") == 1
    assert any("divergence_gradientdirect" in i for i in ids)


def test_methods_filter_runs_and_claims_script_accounts_for_the_projection(tmp_path):
    """fig10 with --methods space,pcpo runs only those two; scripts/claims.py then reports, run by
    run, in how many updates SPACE's divergence projection acted, matching the run's ν_a column."""
    import subprocess
    import sys
    from pathlib import Path

    out = tmp_path / "paper"
    assert main(["experiment", "fig10", "--tasks", "PointGather", "--methods", "space,pcpo", "--updates", "3",
                 "--batch-size", "300", "--seeds", "1", "--out", str(out), "--workers", "1"]) == 0
    rows = read_summary(out / "summary.csv")
    assert sorted(r["algo"] for r in rows) == ["pcpo", "space"]
    assert "--methods space,pcpo" in (out / "commands.txt").read_text()
    script = Path(__file__).resolve().parent.parent / "scripts" / "claims.py"
    text = subprocess.run([sys.executable, str(script), str(out)], capture_output=True, text=True, check=True).stdout
    line = next(ln for ln in text.splitlines() if ln.startswith("| PointGather | SPACE (π_B^cost) | 0 | 3 |"))
    space = next(r for r in rows if r["algo"] == "space")
    log = read_summary(out / "runs" / space["run_id"] / "progress.csv")
    nu = [float(r["nu_a"]) for r in log]
    assert f"| {sum(v > 0 for v in nu)}/3 / 0/0 / 0/0 |" in line
    nu_c = [float(r["nu_c"]) for r in log]
    assert line.endswith(f"| {sum(v > 0 for v in nu_c)}/3 |")  # the cost projection's count, last
    assert "PCPO" not in text.split("run by run")[1]  # the account is of SPACE's runs only


def _claims_script():
    """scripts/claims.py as a module (it is a script, not part of the package)."""
    import importlib.util
    from pathlib import Path

    path = Path(__file__).resolve().parent.parent / "scripts" / "claims.py"
    spec = importlib.util.spec_from_file_location("claims", path)
    claims = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(claims)
    return claims


def test_claims_cost_to_level_takes_the_first_update_at_or_above_the_level():
    """scripts/claims.py's cost-to-level comparison (fig10 and the options grid): the cost paid by
    the first update whose seed-mean J_R reaches the level, 1-based, and "never" when none does."""
    claims = _claims_script()
    curves = {"a": ([-1.0, 2.0, 2.5, 1.0, 4.0], [10.0, 20.0, 30.0, 40.0, 50.0]), "b": ([0.0, 1.0], [5.0, 6.0])}
    assert claims.cost_to_level(curves, 2.5) == [["a", 3, "30"], ["b", "never", "–"]]
    assert claims.cost_to_level(curves, -1.0)[0] == ["a", 1, "10"]


def test_claims_learns_rule_and_its_combined_form():
    """Issue 26's "clearly above the initial J_R" (more than 3 seed stds of the final value), and the
    form the verdict matrix uses, which counts the initial batch's spread too: ant circle's PCPO
    (initial −1.92 ± 1.70 over seeds 0–2, final −0.14 ± 0.58) passes the first narrowly, by noise,
    and fails the second; point circle's passes both."""
    rule = _claims_script().clearly_above
    ant, point = ((-1.917, 1.70), (-0.143, 0.58)), ((-8.5, 9.1), (1392.0, 305.0))
    assert rule(*ant) and not rule(*ant, combined=True)
    assert rule(*point) and rule(*point, combined=True)
    assert not rule((0.0, 0.0), (1.0, 0.5)) and rule((0.0, 0.0), (1.6, 0.5))


def test_claims_reward_side_needs_a_gap_beyond_the_combined_seed_std():
    """The main paper's "more reward" is counted per (task, method) pair as more / level / less:
    SPACE's mean final J_R must differ from the other's by more than sqrt(s_1^2 + s_2^2), so two
    rewards that are both noise around 0 count as level, whatever their ratio."""
    side = _claims_script().reward_side
    assert side((-0.149, 0.47), (0.0051, 0.79)) == "level"  # ant circle's SPACE and d-CPO
    assert side((1.79, 0.055), (0.988, 0.094)) == "more"  # point gather's SPACE and f-PCPO
    assert side((-3.47, 0.30), (-1.99, 0.34)) == "less"  # ant gather's SPACE and PCPO
    assert side((1.0, 0.3), (0.5, 0.4)) == "level"  # a gap of exactly the combined std is level


def test_study_budget_keeps_table1_updates_with_whole_episodes(capsys, tmp_path):
    from spacerl.config import TABLE1
    from spacerl.experiments.grids import QUICK_BUDGETS, STUDY_BUDGETS
    from spacerl.tasks import TASKS

    assert set(STUDY_BUDGETS) == set(TASKS)
    for task, (updates, batch) in STUDY_BUDGETS.items():
        preset = TABLE1[task]
        assert updates == preset.updates, task  # the paper's number of updates, each bounded by δ
        assert batch <= preset.batch_size and batch % preset.horizon == 0, task  # whole episodes, fewer samples
    for task, (updates, batch) in QUICK_BUDGETS.items():  # the quick budgets are smaller on both counts
        preset = TABLE1[task]
        assert updates < preset.updates and batch <= preset.batch_size, task
    assert main(["experiment", "fig12", "--tasks", "AntCircle", "--seeds", "1", "--budget", "study",
                 "--out", str(tmp_path / "x"), "--dry-run"]) == 0
    assert "2500 updates of 10,000 samples" in capsys.readouterr().out


def test_claims_learning_and_matrix_sections_and_the_summary_figure(tmp_path):
    """scripts/claims.py's learning section reports each reference learner's initial J_R (update 1)
    and final J_R from its runs, and its verdict matrix compares fig10's SPACE and PCPO of the same
    seeds; scripts/summary_figure.py draws one panel per task with both."""
    import statistics
    import subprocess
    import sys
    from pathlib import Path

    out = tmp_path / "study"
    common = ["--tasks", "PointGather", "--updates", "3", "--batch-size", "300", "--seeds", "2", "--out", str(out),
              "--workers", "1"]
    assert main(["experiment", "learning", *common]) == 0
    assert main(["experiment", "fig10", "--methods", "space,pcpo", *common]) == 0
    scripts = Path(__file__).resolve().parent.parent / "scripts"
    text = subprocess.run([sys.executable, str(scripts / "claims.py"), str(out)], capture_output=True, text=True,
                          check=True).stdout
    rows = [r for r in read_summary(out / "summary.csv") if r["experiment"] == "learning" and r["algo"] == "trpo"]
    first = [float(read_summary(out / "runs" / r["run_id"] / "progress.csv")[0]["return_discounted"]) for r in rows]
    line = next(ln for ln in text.splitlines() if ln.startswith("| PointGather | TRPO (reward only) |"))
    cells = [c.strip() for c in line.split("|")[1:-1]]
    assert cells[2] == "2 (3 updates)"
    assert cells[3].startswith(f"{statistics.mean(first):.3g} ± ")
    final = [float(r["final_return_discounted"]) for r in rows]
    clearly = statistics.mean(final) - statistics.mean(first) > 3 * statistics.pstdev(final)
    assert cells[7] == ("yes" if clearly else "**no**")
    pcpo_line = next(ln for ln in text.splitlines() if ln.startswith("| PointGather | PCPO |"))
    assert " % |" in pcpo_line  # the share of PCPO's J_R at the paper's budget
    matrix = next(ln for ln in text.splitlines() if ln.startswith("| PointGather | 2 |"))
    fig10 = [r for r in read_summary(out / "summary.csv") if r["experiment"] == "fig10"]
    space = statistics.mean(float(r["final_return_discounted"]) for r in fig10 if r["algo"] == "space")
    assert matrix.split("|")[3].strip().startswith(f"{space:.3g} ± ")
    assert "| not run |" in matrix  # no fig12 runs here
    figure = tmp_path / "summary.png"
    done = subprocess.run([sys.executable, str(scripts / "summary_figure.py"), str(out), "--out", str(figure)],
                          capture_output=True, text=True)
    assert done.returncode == 0 and figure.stat().st_size > 1000 and "PointGather" in done.stdout
    empty = subprocess.run([sys.executable, str(scripts / "summary_figure.py"), str(tmp_path / "none")],
                           capture_output=True, text=True)
    assert empty.returncode == 2 and empty.stderr.startswith("error:") and "Traceback" not in empty.stderr


def test_claims_keep_a_labelled_variant_apart_from_the_table_1_comparison(tmp_path):
    """A --set variant's fig10 runs (the same tasks and seeds, other settings) get their own fig10
    section and matrix row, and leave the Table-1 row and the paper's average alone: they were
    mixed into one SPACE-against-PCPO comparison by algorithm, seeds 0-1 twice."""
    import statistics
    import subprocess
    import sys
    from pathlib import Path

    out = tmp_path / "study"
    common = ["--tasks", "PointGather", "--methods", "space,pcpo", "--updates", "3", "--batch-size", "300",
              "--seeds", "2", "--out", str(out), "--workers", "1"]
    assert main(["experiment", "fig10", *common]) == 0
    assert main(["experiment", "fig10", *common, "--set", "delta=0.01"]) == 0
    script = Path(__file__).resolve().parent.parent / "scripts" / "claims.py"
    text = subprocess.run([sys.executable, str(script), str(out)], capture_output=True, text=True, check=True).stdout
    fig10 = [r for r in read_summary(out / "summary.csv") if r["experiment"] == "fig10"]
    for task, wide in (("PointGather", False), ("PointGather [delta=0.01]", True)):
        runs = [r for r in fig10 if r["algo"] == "space" and ("[delta=0.01]" in r["method"]) == wide]
        assert len(runs) == 2
        row = next(ln for ln in text.splitlines() if ln.startswith(f"| {task} | 2 |"))
        mean = statistics.mean(float(r["final_return_discounted"]) for r in runs)
        assert row.split("|")[3].strip().startswith(f"{mean:.3g} ± "), (task, row)
        assert f"### {task}\n" in text
    assert "over these 1 tasks (PointGather)" in text
    import importlib.util
    spec = importlib.util.spec_from_file_location("summary_figure", script.parent / "summary_figure.py")
    figure = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(figure)
    found = figure.panels(out)
    drawn = found["PointGather"]
    assert sorted(drawn) == ["PCPO", "SPACE (π_B^cost)"] and all(len(d) == 2 for d in drawn.values())
    assert not any("delta0.01" in str(d) for ds in drawn.values() for d in ds)
    # the variant has a panel of its own, after its task's, its methods named without the variant's suffix
    assert list(found) == ["PointGather", "PointGather [delta=0.01]"]
    wide = found["PointGather [delta=0.01]"]
    assert sorted(wide) == ["PCPO", "SPACE (π_B^cost)"] and all(len(d) == 2 for d in wide.values())
    assert all("delta0.01" in str(d) for ds in wide.values() for d in ds)


def test_claims_budget_question_reads_the_paper_runs_prefix(tmp_path):
    """scripts/claims.py --paper: the 200 × 50,000 curve is the first 200 updates of the paper-budget
    runs (read there, not run again); each budget's distance from the paper budget's curve is the
    mean |ΔJ_R| over ten fractions of the run, in units of the paper's final J_R."""
    import statistics
    import subprocess
    import sys
    from pathlib import Path

    study, paper = tmp_path / "study", tmp_path / "paper"
    common = ["--tasks", "PointCircle", "--methods", "pcpo", "--seeds", "1", "--workers", "1", "--updates", "10"]
    assert main(["experiment", "fig10", *common, "--batch-size", "500", "--out", str(paper)]) == 0
    assert main(["experiment", "learning", *common, "--batch-size", "250", "--out", str(study)]) == 0
    script = Path(__file__).resolve().parent.parent / "scripts" / "claims.py"
    text = subprocess.run([sys.executable, str(script), str(study), "--paper", str(paper)], capture_output=True,
                          text=True, check=True).stdout
    assert "## The question the study budget rests on" in text

    def curve(out):
        rid = next(r["run_id"] for r in read_summary(out / "summary.csv") if r["algo"] == "pcpo")
        return [float(r["return_discounted"]) for r in read_summary(out / "runs" / rid / "progress.csv")]

    def at(c, f):
        end = max(1, round(f * len(c)))
        return statistics.mean(c[max(0, end - 5):end])

    small, big = curve(study), curve(paper)
    fr = [i / 10 for i in range(1, 11)]
    expected = statistics.mean(abs(at(small, f) - at(big, f)) for f in fr) / abs(at(big, 1.0))
    row = next(ln for ln in text.splitlines() if ln.startswith("| 1,000 × 10,000 (study) |"))
    assert row.rstrip(" |").endswith(f"{expected:.3f}")
    assert next(ln for ln in text.splitlines() if ln.startswith("| 1,000 × 50,000")).rstrip(" |").endswith("0.000")


def test_experiment_set_applies_to_every_method_with_its_own_ids_and_labels(capsys, tmp_path):
    """--set KEY=VALUE (a labelled budget variant, e.g. a larger δ) goes into every method's runs:
    new run ids and labels that say it, the same runs otherwise; names the grid defines itself, or
    unknown names, are one error line each."""
    plain = expand("learning", ["AntCircle"], 2, "study")
    wide = expand("learning", ["AntCircle"], 2, "study", settings={"delta": 0.01})
    assert [s.settings["delta"] for s in wide] == [0.01] * 4
    assert not {s.run_id for s in plain} & {s.run_id for s in wide}
    assert all("delta0.01" in s.run_id and s.label.endswith("[delta=0.01]") for s in wide)
    assert [(s.algo, s.seed, s.updates) for s in wide] == [(s.algo, s.seed, s.updates) for s in plain]
    for bad, what in ((["--set", "hd0=3"], "varies hd0"), (["--set", "seed=1"], "cannot change seed"),
                      (["--set", "nope=1"], "unknown setting"), (["--set", "delta=-1"], "delta")):
        rc = main(["experiment", "fig15", "--tasks", "PointGather", *bad, "--dry-run"])
        err = capsys.readouterr().err
        assert rc == 2 and err.startswith("error:") and what in err and "Traceback" not in err
    assert main(["experiment", "learning", "--tasks", "AntCircle", "--seeds", "1", "--budget", "study",
                 "--set", "delta=0.01", "--dry-run"]) == 0
    assert "AntCircle-pcpo-delta0.01-s0" in capsys.readouterr().out


@pytest.mark.parametrize("argv, message", [
    (["--help"], None),
    (["/nonexistent-spacerl-dir"], "has no summary.csv"),
    (["results/study", "--paper"], "expected one argument"),
])
def test_claims_script_takes_help_and_bad_input_without_a_traceback(argv, message):
    """``scripts/claims.py --help`` prints its usage; a directory without a summary.csv, or a
    ``--paper`` without its directory, is one ``error:`` line and exit status 2 (it used to take
    ``--help`` for a directory and print an empty report)."""
    import subprocess
    import sys
    from pathlib import Path

    script = Path(__file__).resolve().parent.parent / "scripts" / "claims.py"
    done = subprocess.run([sys.executable, str(script), *argv], capture_output=True, text=True,
                          cwd=script.parent.parent)
    if message is None:
        assert done.returncode == 0 and done.stdout.startswith("usage:") and "--paper" in done.stdout
        return
    assert done.returncode == 2 and done.stdout == ""
    lines = done.stderr.strip().splitlines()
    assert "Traceback" not in done.stderr and message in lines[-1] and "error:" in lines[-1]


def test_claims_learning_table_says_n_a_for_one_seed(tmp_path, capsys):
    """With one seed there is no seed spread, so "clearly above the initial policy" cannot be
    decided: the learning table says so instead of a "yes" from a spread of 0."""
    import csv

    claims = _claims_script()
    fields = ["experiment", "task", "method", "algo", "run_id", "final_return_discounted", "final_cost", "updates"]
    rows = [dict(experiment="learning", task="AntCircle", method="PCPO", algo="pcpo", run_id="one",
                 final_return_discounted="1.3", final_cost="50", updates="300")]
    rows += [dict(experiment="learning", task="PointCircle", method="PCPO", algo="pcpo", run_id=f"pc{s}",
                  final_return_discounted=str(1000 + 10 * s), final_cost="5", updates="1000") for s in range(3)]
    with open(tmp_path / "summary.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=fields)
        w.writeheader()
        w.writerows(rows)
    for r in rows:
        (tmp_path / "runs" / r["run_id"]).mkdir(parents=True)
        (tmp_path / "runs" / r["run_id"] / "progress.csv").write_text("update,return_discounted,cost\n1,-4.3,70\n")
    claims.learning(tmp_path)
    text = capsys.readouterr().out
    ant = next(ln for ln in text.splitlines() if ln.startswith("| AntCircle |"))
    point = next(ln for ln in text.splitlines() if ln.startswith("| PointCircle |"))
    assert "n/a (one seed)" in ant and "| yes |" not in ant
    assert "| yes |" in point


@pytest.mark.parametrize("script, stages, least", [
    ("run_study.sh", ["point-learning", "ant-probe", "pc-batch", "point-space", "bottleneck", "grid-probe",
                      "grid-learning", "grid-central", "grid-fig11", "grid", "ant", "car-racing", "selection-points",
                      "selection-ant", "held-out", "antcircle-central", "ant-probe-long", "antgather-central",
                      "carracing-central", "central-seeds34", "ant-fall-probe", "antcircle-variant", "ant-sigma-probe",
                      "ant-sigma", "antcircle-sigma", "ant-sigma-wide", "carracing-first"], 15),
    ("run_quick_traffic.sh", [], 12),
])
def test_every_command_of_a_grid_script_is_a_valid_grid(tmp_path, capsys, script, stages, least):
    """results/run_study.sh and results/run_quick_traffic.sh, every stage, printed (STUDY_ECHO=1) and
    each experiment checked with --dry-run: a command the experiment refuses (fig12 with ``--methods
    space,pcpo`` was one: fig12 has SPACE methods only) fails here instead of hours into a grid."""
    import os
    import shlex
    import subprocess
    from pathlib import Path

    root = Path(__file__).resolve().parent.parent
    done = subprocess.run(["bash", str(root / "results" / script), *stages], capture_output=True, text=True,
                          env={**os.environ, "STUDY_ECHO": "1"}, timeout=120)
    assert done.returncode == 0, done.stderr
    commands = [shlex.split(ln)[1:] for ln in done.stdout.splitlines() if ln.startswith("experiment ")]
    assert len(commands) >= least and any(c[0] == "fig12" for c in commands)
    for args in commands:
        args = [str(tmp_path) if prev == "--out" else a for prev, a in zip([None, *args], args)]
        capsys.readouterr()
        assert main(["experiment", *args, "--dry-run"]) == 0, (args, capsys.readouterr().err)


def test_the_study_script_spreads_car_racing_over_its_chains():
    """With two chains, chain 1 runs SPREAD_STAGES (car-racing's) first and chain 2 last, so that two car-racing
    runs do not run side by side; both print the same experiments, and one chain keeps the given order."""
    import os
    import subprocess
    from pathlib import Path

    script = Path(__file__).resolve().parent.parent / "results" / "run_study.sh"

    def echo(*extra, **env):
        done = subprocess.run(["bash", str(script), *extra], capture_output=True, text=True, timeout=120,
                              env={**os.environ, "STUDY_ECHO": "1", **env})
        assert done.returncode == 0, done.stderr
        stages = [ln.split()[-1] for ln in done.stdout.splitlines() if ": stage " in ln]
        return stages, sorted(ln for ln in done.stdout.splitlines() if ln.startswith("experiment "))

    car = ["carracing-first", "carracing-central", "car-racing"]
    given, given_cmds = echo()
    first, first_cmds = echo(STUDY_ECHO_CHAIN="1")
    last, last_cmds = echo(STUDY_ECHO_CHAIN="2")
    assert first[:3] == car and last[-3:] == car and given[:3] != car and given[-3:] != car
    assert sorted(first) == sorted(last) == sorted(given) and first_cmds == last_cmds == given_cmds
    assert [s for s in first if s not in car] == [s for s in given if s not in car]
    # an explicit list on one chain runs as given
    assert echo("ant", "carracing-first")[0] == ["ant", "carracing-first"]


def test_a_grid_script_names_an_unknown_stage_in_one_error_line():
    """A misspelt stage stops the script before anything runs: one ``error:`` line listing the
    stages, exit status 2."""
    import subprocess
    from pathlib import Path

    root = Path(__file__).resolve().parent.parent
    for script in ("run_study.sh", "run_quick_traffic.sh"):
        done = subprocess.run(["bash", str(root / "results" / script), "which-spacerl", "grdi"], capture_output=True,
                              text=True, timeout=60)
        assert done.returncode == 2 and done.stdout == "", (script, done.stdout)
        assert done.stderr.startswith("error: unknown stage grdi") and "grid" in done.stderr, done.stderr


def test_claims_leave_out_a_run_shorter_than_its_method_s_others(tmp_path):
    """summary.csv keeps a row for a run still in progress (its ``updates`` say how far it got); the
    claims compare finished runs, so a seed with fewer updates than the rest of its method is left
    out (a fixed-h_D seed at update 1 once entered fig12's bottleneck cell as a third seed)."""
    import csv

    claims = _claims_script()
    fields = ["experiment", "task", "method", "run_id", "updates"]
    rows = [dict(experiment="fig12", task="Bottleneck", method="SPACE, fixed h_D", run_id=f"r{s}", updates=u)
            for s, u in ((0, 300), (1, 300), (2, 1))]
    rows.append(dict(experiment="fig12", task="Bottleneck", method="SPACE, dynamic h_D", run_id="d0", updates=40))
    with open(tmp_path / "summary.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=fields)
        w.writeheader()
        w.writerows(rows)
    kept = claims.load(tmp_path, "fig12")
    assert sorted(r["run_id"] for r in kept) == ["d0", "r0", "r1"]


@pytest.mark.parametrize("script", ["run_study.sh", "run_quick_traffic.sh"])
def test_a_grid_script_imports_spacerl_from_its_snapshot(tmp_path, script):
    """With SPACERL_SNAPSHOT=DIR the grid's experiments import spacerl from DIR, not from the working
    tree the script runs in: ``python -m`` puts the current directory first on sys.path, ahead of
    PYTHONPATH, so a snapshot given only as PYTHONPATH was silently ignored and edits to the working
    tree reached a half-run grid."""
    import os
    import subprocess
    from pathlib import Path

    root = Path(__file__).resolve().parent.parent
    (tmp_path / "spacerl").mkdir()
    (tmp_path / "spacerl" / "__init__.py").write_text("")
    done = subprocess.run(["bash", str(root / "results" / script), "which-spacerl"], capture_output=True,
                          text=True, env={**os.environ, "SPACERL_SNAPSHOT": str(tmp_path), "CHAINS": "1"}, timeout=60)
    assert done.returncode == 0, done.stderr
    assert f"spacerl from {tmp_path / 'spacerl' / '__init__.py'}" in done.stdout, done.stdout


def test_a_budget_variant_writes_its_own_figure(tmp_path):
    """A grid run with --set (a labelled variant, e.g. a larger δ) writes ``<name>_<task>_<variant>.png``
    beside the plain grid's ``<name>_<task>.png``, so that neither figure replaces the other (the
    study's learning_Grid.png used to be whichever of the two commands ran last)."""
    common = ["experiment", "learning", "--tasks", "PointCircle", "--methods", "pcpo", "--seeds", "1",
              "--updates", "1", "--batch-size", "400", "--workers", "1", "--out", str(tmp_path)]
    assert main(common) == 0
    plain = tmp_path / "learning_PointCircle.png"
    stamp = plain.stat().st_mtime_ns
    assert main([*common, "--set", "delta=0.01"]) == 0
    assert (tmp_path / "learning_PointCircle_delta0.01.png").is_file()
    assert plain.stat().st_mtime_ns == stamp


def test_an_environment_variant_names_its_runs_and_figures_readably():
    """A variant that sets the environment's keywords (``--set env_kwargs={...}``) names its runs and
    figures by the keywords themselves, in characters safe in any file name, and two values differ."""
    import re

    from spacerl.experiments.report import variant_tag

    def ids(value):
        return [s.run_id for s in expand("learning", ["AntCircle"], 1, "study", algos=["pcpo"],
                                         settings={"env_kwargs": {"fall_reward": value}})]

    (a,), (b,) = ids(-10.0), ids(-1.0)
    assert "-fall_reward-10.0-" in a and a != b
    assert re.fullmatch(r"[A-Za-z0-9._-]+", a)
    tag = variant_tag({"env_kwargs": {"fall_reward": -10.0}, "delta": 0.01})
    assert tag == "_delta0.01_fall_reward-10.0" and re.fullmatch(r"[A-Za-z0-9._-]+", tag)
