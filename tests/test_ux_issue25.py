"""Issue 25 item 10 and friends: the smaller things a new user met in the second hour."""

from tests.cli_helpers import SMALL, run


def test_one_episode_is_singular(capsys, tmp_path):
    rc, _, err = run(capsys, "train", "--task", "PointCircle", "--algo", "trpo", "--updates", "1", *SMALL,
                     "--out", tmp_path / "run")
    assert rc == 0, err
    rc, out, err = run(capsys, "eval", tmp_path / "run", "--episodes", "1")
    assert rc == 0, err
    assert ", 1 episode:" in out and "1 episodes" not in out, out


def test_bench_takes_the_tasks_own_baseline_by_default(capsys, monkeypatch):
    """Item 6: bench --task CarRacing failed on builtin:cost, which does not ship for car-racing."""
    import spacerl.bench

    seen = []
    monkeypatch.setattr(spacerl.bench, "run_benchmark", lambda task, algo, bs, up, baseline, out: seen.append(
        (task, algo, baseline)))
    for task, algo in (("CarRacing", "space"), ("PointCircle", "space"), ("CarRacing", "trpo")):
        rc, _, err = run(capsys, "bench", "--task", task, "--algo", algo)
        assert rc == 0, err
    rc, _, err = run(capsys, "bench", "--task", "CarRacing", "--baseline", "builtin:demo")
    assert seen == [("CarRacing", "space", "builtin:demo"), ("PointCircle", "space", "builtin:cost"),
                    ("CarRacing", "trpo", None), ("CarRacing", "space", "builtin:demo")]


def test_a_builtin_kind_that_does_not_ship_names_the_ones_that_do(capsys, tmp_path):
    from tests.cli_helpers import one_error

    # (car-racing ships every kind since issue 26, so its builtin:cost no longer serves here: it trained)
    rc, _, err = run(capsys, "train", "--task", "PointCircle", "--baseline", "builtin:demo", "--updates", "1",
                     "--out", tmp_path / "r")
    line = one_error(rc, err)
    assert "it ships for CarRacing" in line, line


def test_the_progress_bar_shows_the_update_it_counts(capsys, tmp_path):
    """Item 10: the bar's J values lagged one update behind its count."""
    import csv
    import re

    rc, out, err = run(capsys, "train", "--task", "PointCircle", "--algo", "trpo", "--updates", "2",
                       "--batch-size", "1000", "--out", tmp_path / "run")
    assert rc == 0, err
    with open(tmp_path / "run" / "progress.csv") as f:
        rows = list(csv.DictReader(f))
    lines = err.replace("\r", "\n").strip().splitlines()
    for k in (1, 2):
        bar = [ln for ln in lines if f" {k}/2 " in ln][0]  # as first drawn at that count
        j_r = re.search(r"J_R=([-\d.e+]+)", bar).group(1)
        assert j_r == f"{float(rows[k - 1]['return_discounted']):.3g}", (k, bar)


PENDULUM = '''
import gymnasium as gym

class PendulumCost(gym.Wrapper):
    def step(self, a):
        obs, r, term, trunc, info = self.env.step(a)
        return obs, r, term, trunc, {**info, "cost": float(abs(a[0]) > 1.0)}

def make_env():
    return PendulumCost(gym.make("Pendulum-v1"))
'''


def test_eval_of_a_custom_env_run_discounts_with_the_runs_gamma(tmp_path, capsys, monkeypatch):
    """Item 7: eval used γ = 1 for a custom environment, whatever the run's config said."""
    import importlib
    import re
    import sys

    import spacerl

    (tmp_path / "i25_pendulum_cost.py").write_text(PENDULUM)
    monkeypatch.chdir(tmp_path)
    monkeypatch.syspath_prepend(str(tmp_path))
    mod = importlib.import_module("i25_pendulum_cost")
    spacerl.train(mod.make_env, algo="pcpo", run_dir=tmp_path / "p", updates=1, batch_size=400, progress=False,
                  gamma=0.9)
    sys.modules.pop("i25_pendulum_cost")
    rc, out, err = run(capsys, "eval", tmp_path / "p", "--episodes", "2", "--task", "i25_pendulum_cost:make_env")
    assert rc == 0, err
    ret = float(re.search(r"return ([-\d.e+]+) ±", out).group(1))
    disc = float(re.search(r"discounted \(γ 0.9\) ([-\d.e+]+)", out).group(1))
    assert ret < 0 and ret < 5 * disc, out  # 200 steps of negative reward, discounted at 0.9: ~10× smaller


def test_baseline_info_rounds_its_numbers(capsys):
    import re

    rc, out, err = run(capsys, "baseline", "info", "builtin:cost", "--task", "PointCircle")
    assert rc == 0, err
    assert "J_R:" in out and "h_c: 5" in out
    assert not re.search(r"\d\.\d{5,}", out), out  # no 0.9010549372818508


def test_experiment_dry_run_needs_no_out_but_a_real_run_does(capsys):
    from tests.cli_helpers import one_error

    rc, out, err = run(capsys, "experiment", "fig10", "--tasks", "PointCircle", "--seeds", "1", "--dry-run")
    assert rc == 0, err
    assert out.strip().endswith("runs"), out
    rc, _, err = run(capsys, "experiment", "fig10", "--tasks", "PointCircle", "--seeds", "1")
    assert "--out" in one_error(rc, err)


def test_more_copies_than_the_batch_needs_is_said(capsys, tmp_path):
    rc, out, err = run(capsys, "train", "--task", "PointCircle", "--algo", "trpo", "--num-envs", "50", "--batch-size",
                       "400", "--updates", "1", "--no-progress", "--out", tmp_path / "run")
    assert rc == 0, err
    assert "num_envs 50 is more copies than a batch of 400 needs: 8 used" in out, out


def test_env_workers_on_a_one_process_per_copy_task_is_an_error(capsys, tmp_path):
    import pytest

    from tests.cli_helpers import one_error

    pytest.importorskip("libsumo")
    rc, _, err = run(capsys, "train", "--task", "Grid", "--algo", "trpo", "--env-workers", "2", *SMALL,
                     "--updates", "1", "--out", tmp_path / "run")
    line = one_error(rc, err)
    assert "--env-workers 2" in line and "does not apply" in line, line
    assert not (tmp_path / "run").exists()


def test_resuming_to_fewer_updates_than_done_prints_only_nothing_to_do(capsys, tmp_path):
    rc, _, err = run(capsys, "train", "--task", "PointCircle", "--algo", "trpo", "--updates", "2",
                     "--batch-size", "400", "--no-progress", "--out", tmp_path / "run")
    assert rc == 0, err
    rc, out, err = run(capsys, "train", "--resume", tmp_path / "run", "--updates", "1")
    assert rc == 0, err
    assert out.strip().startswith("nothing to do") and "update" not in err and "%" not in err, (out, err)


def test_plot_of_two_tasks_names_the_task_in_the_legend_and_in_each_h_c_line(capsys, tmp_path, monkeypatch):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    for task in ("PointCircle", "PointGather"):
        rc, _, err = run(capsys, "train", "--task", task, "--algo", "trpo", "--updates", "1", "--batch-size", "300",
                         "--no-progress", "--no-tensorboard", "--out", tmp_path / task)
        assert rc == 0, err
    seen = {}
    real_save = __import__("spacerl.plotting", fromlist=["_save"])._save

    def keep(fig, out):
        legends = [ax.get_legend() for ax in fig.axes if ax.get_legend()] + list(fig.legends)  # a panel's or the figure's
        seen["labels"] = [t.get_text() for legend in legends for t in legend.get_texts()]
        return real_save(fig, out)

    monkeypatch.setattr("spacerl.plotting._save", keep)
    rc, _, err = run(capsys, "plot", tmp_path / "PointCircle", tmp_path / "PointGather", "--out", tmp_path / "f.png")
    assert rc == 0, err
    labels = seen["labels"]
    assert any(lb.startswith("PointCircle: TRPO") for lb in labels), labels
    assert any(lb.startswith("PointGather: TRPO") for lb in labels), labels
    h_c = [lb for lb in labels if "h_C" in lb]
    assert h_c == ["$h_C$ = 0.5 (PointGather)", "$h_C$ = 5 (PointCircle)"], labels
    plt.close("all")
