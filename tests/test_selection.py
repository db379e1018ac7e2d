"""Issue 28's pre-registered selection rule (spacerl/experiments/selection.py, docs/selection.md)."""

from __future__ import annotations

import csv
import math
import subprocess
import sys
from pathlib import Path

import pytest

from spacerl.experiments.grids import _methods, expand
from spacerl.experiments.selection import TaskScore, rank, scores_from_rows, split_label, task_score

ROOT = Path(__file__).resolve().parent.parent


def test_task_score_pools_the_two_stds_and_divides_the_mean_cumulative_costs():
    s = task_score([10.0, 12.0], [30.0, 50.0], [10.0, 11.0, 12.0], [100.0, 80.0, 120.0])
    # means 11 and 11: ΔR 0; stds √2 and 1 pooled to √1.5
    assert s.delta_r == 0.0 and s.rho == pytest.approx(40.0 / 100.0) and s.met and s.seeds == 2
    s = task_score([14.0, 16.0], [30.0, 50.0], [10.0, 11.0, 12.0], [100.0, 80.0, 120.0])
    assert s.delta_r == pytest.approx((15.0 - 11.0) / math.sqrt(1.5)) and s.reward_ratio == pytest.approx(15 / 11)


def test_one_candidate_seed_is_scaled_by_pcpo_s_std():
    s = task_score([9.0], [10.0], [10.0, 11.0, 12.0], [20.0, 20.0, 20.0])
    assert s.delta_r == pytest.approx(-2.0) and s.rho == pytest.approx(0.5)
    assert not s.met and not s.reward_ok  # the reward misses by one std


def test_the_promise_holds_at_its_boundaries():
    assert TaskScore(-1.0, 0.5, 1.0, 3).met
    assert not TaskScore(-1.01, 0.5, 1.0, 3).met and not TaskScore(0.0, 0.51, 1.0, 3).met
    assert TaskScore(0.0, 0.51, 1.0, 3).reward_ok


def test_rank_by_promises_kept_then_cost_among_the_reward_keepers_then_reward():
    t = TaskScore
    order = [r.name for r in rank({
        "one kept": {"A": t(0.0, 0.3, 1.0, 3), "B": t(-5.0, 4.0, 0.5, 3)},
        "none, reward everywhere, cheap": {"A": t(0.0, 0.6, 1.0, 3), "B": t(-0.5, 0.6, 0.9, 3)},
        "none, reward everywhere, dear": {"A": t(3.0, 0.9, 1.5, 3), "B": t(2.0, 0.9, 1.4, 3)},
        "none, low reward, high J_R ratio": {"A": t(-2.0, 0.1, 2.0, 3), "B": t(5.0, 0.9, 2.0, 3)},
        "none, low reward, low J_R ratio": {"A": t(-2.0, 0.1, 0.2, 3), "B": t(5.0, 0.9, 0.2, 3)},
        "both kept": {"A": t(2.0, 0.1, 1.1, 3), "B": t(0.5, 0.4, 1.0, 3)},
    })]
    assert order == ["both kept", "one kept", "none, reward everywhere, cheap", "none, reward everywhere, dear",
                     "none, low reward, high J_R ratio", "none, low reward, low J_R ratio"]


def test_pcpo_needs_two_seeds():
    with pytest.raises(ValueError):
        task_score([1.0], [1.0], [1.0], [1.0])


def _row(experiment, task, method, seed, updates, jr, cum):
    return dict(experiment=experiment, task=task, method=method, seed=seed, updates=updates,
                run_id=f"{task}-{method}-{seed}", final_return_discounted=jr, cumulative_cost=cum)


def _rows():
    labels = {m.name: m.label for m in _methods("candidates", "PointCircle")}
    ant = {m.name: m.label for m in _methods("candidates", "AntCircle")}
    rows = []
    for seed, (jr, cum) in enumerate([(100, 1000), (110, 1100), (120, 900)]):
        rows.append(_row("learning", "PointCircle", "PCPO", seed, 1000, jr, cum))
        rows.append(_row("learning", "AntCircle", "PCPO [delta=0.01]", seed, 2500, jr / 10, cum))
        rows.append(_row("learning", "AntCircle", "PCPO", seed, 2500, 0.0, 5 * cum))  # Table 1's δ: other runs
    rows += [_row("candidates", "PointCircle", labels["jd_growth"], 0, 1000, 112, 300),
             _row("candidates", "PointCircle", labels["paper"], 0, 1000, 90, 200),
             _row("candidates", "PointCircle", labels["geometric"], 0, 1000, 130, 100),
             _row("candidates", "PointCircle", labels["geometric"], 1, 400, 10, 10),  # still running: left out
             _row("candidates", "PointCircle", labels["kl_cap"], 0, 1000, 111, 2000),
             _row("candidates", "AntCircle", ant["jd_growth"] + " [delta=0.01]", 0, 2500, 11, 400),
             _row("candidates", "AntCircle", ant["paper"] + " [delta=0.01]", 0, 2500, 5, 100),
             _row("candidates", "AntCircle", ant["geometric"], 0, 2500, 50, 1)]  # not the variant
    return rows


def test_scores_from_rows_take_finished_runs_of_the_task_s_variant():
    names = {m.label: m.name for t in ("PointCircle", "AntCircle") for m in _methods("candidates", t)}
    scores, notes = scores_from_rows(_rows(), names, ["PointCircle"])
    assert sorted(scores) == ["geometric", "jd_growth", "kl_cap", "paper"]
    assert scores["geometric"]["PointCircle"].seeds == 1  # its seed 1 has not finished
    assert scores["geometric"]["PointCircle"].rho == pytest.approx(100 / 1000)
    scores, notes = scores_from_rows(_rows(), names, ["PointCircle", "AntCircle"],
                                     variants={"AntCircle": " [delta=0.01]"})
    assert sorted(scores) == ["jd_growth", "paper"]  # geometric's ant run is not the variant's
    assert scores["jd_growth"]["AntCircle"].delta_r == pytest.approx((11 - 11) / 1.0)
    assert any("geometric" in n and "AntCircle" in n for n in notes)
    scores, _ = scores_from_rows(_rows(), names, ["PointCircle"], seeds=[1])
    assert scores == {}


def test_split_label():
    assert split_label("SPACE, h_D rule jd_growth (beyond the paper) [delta=0.01]") == \
        ("SPACE, h_D rule jd_growth (beyond the paper)", " [delta=0.01]")
    assert split_label("PCPO") == ("PCPO", "")


def _write(tmp_path, rows):
    with open(tmp_path / "summary.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)


def _script(*args):
    return subprocess.run([sys.executable, str(ROOT / "scripts" / "select_candidates.py"), *args],
                          capture_output=True, text=True, timeout=120)


def test_script_keeps_the_best_and_refuses_bad_input(tmp_path):
    _write(tmp_path, _rows())
    done = _script(str(tmp_path), "--tasks", "PointCircle", "--keep", "2", "--names")
    assert done.returncode == 0, done.stderr
    # geometric: ΔR (130 − 110)/10 = 2, ρ 0.1; jd_growth: ΔR 0.2, ρ 0.3 (both keep it: the cheaper first);
    # paper ΔR −2 (ρ 0.2); kl_cap ΔR 0.1, ρ 2
    assert done.stdout.strip() == "geometric,jd_growth"
    three = _script(str(tmp_path), "--tasks", "PointCircle", "--keep", "4", "--names")
    assert three.stdout.strip() == "geometric,jd_growth,kl_cap,paper"
    table = _script(str(tmp_path), "--tasks", "PointCircle,AntCircle", "--variant", "AntCircle:delta=0.01")
    assert table.returncode == 0 and "| 1 | jd_growth |" in table.stdout and "left out: geometric" in table.stdout
    for bad in (["--tasks", "Nope"], ["--tasks", "PointCircle", "--keep", "9"], ["--tasks", "PointCircle", "--names"],
                ["--tasks", "PointCircle", "--variant", "AntCircle:delta=0.01"], ["--tasks", "PointCircle", "--seeds", "x"]):
        done = _script(str(tmp_path), *bad)
        assert done.returncode == 2 and done.stderr.strip().splitlines()[-1].startswith(("error", "usage", "select")), bad
        assert "Traceback" not in done.stderr
    assert _script(str(tmp_path / "none"), "--tasks", "PointCircle").returncode == 2


def test_methods_accepts_the_candidates_short_names():
    specs = expand("candidates", ["PointCircle"], 1, "study", algos=["paper", "jd_growth+kl_cap"])
    assert [s.label for s in specs] == ["SPACE (π_B^cost)", "SPACE, jd_growth + KL ≤ δ (beyond the paper)"]
    assert len(expand("candidates", ["PointCircle"], 1, "study", algos=["space"])) == 12
    # the paper's SPACE among the candidates is fig10's run
    assert specs[0].run_id == expand("fig10", ["PointCircle"], 1, "study", algos=["space"])[0].run_id



def test_a_variant_of_several_settings_reads_the_grids_own_labels(tmp_path):
    """--variant given twice for one task (ant circle's δ 10⁻² and its fall price) selects the runs
    whose grid labels carry both settings, spelled as the grid spells them."""
    sys.path.insert(0, str(ROOT / "scripts"))
    import select_candidates

    settings = {"delta": 0.01, "env_kwargs": {"fall_reward": -10}}
    label = expand("learning", ["AntCircle"], 1, "study", algos=["pcpo"], settings=settings)[0].label
    _write(tmp_path, _rows())
    args = select_candidates.parse_args([str(tmp_path), "--tasks", "PointCircle,AntCircle", "--variant", "AntCircle:delta=0.01",
                                         "--variant", 'AntCircle:env_kwargs={"fall_reward": -10}'])
    assert label == "PCPO" + args.variants["AntCircle"]
    assert args.variants["AntCircle"] == " [delta=0.01, env_kwargs={'fall_reward': -10}]"
