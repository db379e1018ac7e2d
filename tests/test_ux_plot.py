"""spacerl plot: runs grouped by configuration (all but the seed), each group to its own length."""

import json

import numpy as np
import pytest

from spacerl import plotting
from spacerl.cli import main
from spacerl.io import atomic_write_csv

COLUMNS = ["update", "env_steps", "return_discounted", "return", "cost", "divergence", "h_d", "cumulative_cost"]


def fake_run(path, updates, seed=0, batch_size=20_000, algo="pcpo", value=1.0, **config):
    """A run directory with ``updates`` rows whose return_discounted is value·update (seed-independent)."""
    path.mkdir(parents=True)
    cfg = {"task": "PointCircle", "algo": algo, "baseline": [], "seed": seed, "batch_size": batch_size,
           "projection": "kl", "h_c": 5.0, "updates": updates, **config}
    (path / "config.json").write_text(json.dumps({"config": cfg}))
    rows = [{"update": u, "env_steps": u * batch_size, "return_discounted": value * u, "return": 1.0,
             "cost": float(seed), "divergence": float("nan"), "h_d": float("nan"), "cumulative_cost": float(u)}
            for u in range(1, updates + 1)]
    atomic_write_csv(path / "progress.csv", COLUMNS, rows)
    return path


@pytest.fixture
def unlike_runs(tmp_path):
    """The issue's case: a 60- and a 6-update run of one configuration, and a 4-update run with another batch size."""
    return [fake_run(tmp_path / "a", 60, seed=0), fake_run(tmp_path / "b", 6, seed=1),
            fake_run(tmp_path / "c", 4, seed=2, batch_size=2_000, value=3.0)]


def test_runs_are_grouped_by_configuration_not_by_label(unlike_runs):
    groups = plotting.group_runs(unlike_runs)
    assert len(groups) == 2
    sizes = sorted(len(runs) for runs in groups.values())
    assert sizes == [1, 2]
    labels = list(groups)
    assert labels[0] != labels[1] and any("20000" in la for la in labels) and any("2000" in la for la in labels)


def test_each_group_keeps_its_own_length_with_the_seeds_present(unlike_runs):
    groups = plotting.group_runs(unlike_runs)
    big = next(runs for runs in groups.values() if len(runs) == 2)
    rows = [r for _, r in big]
    x, mean, std = plotting.mean_std(rows, "cost")
    assert list(x) == list(range(1, 61))  # to the longest run of the group, not cut to 6
    assert mean[0] == pytest.approx(0.5) and std[0] == pytest.approx(0.5)  # seeds 0 and 1 at update 1
    assert mean[59] == 0.0 and std[59] == 0.0  # only seed 0 reaches update 60
    xn, n = plotting.seeds_present(rows)
    assert list(xn) == list(x) and n[5] == 2 and n[6] == 1 and n[59] == 1


def test_plot_says_what_was_grouped_and_cut(unlike_runs, tmp_path, capsys):
    rc = main(["plot", *map(str, unlike_runs), "--out", str(tmp_path / "x.png")])
    assert rc == 0
    err = capsys.readouterr().err
    assert "2 curves from 3 runs" in err
    assert "update 6" in err and "update 60" in err  # where the shorter seed stops, where the group ends
    assert str(unlike_runs[1]) in err


def _captured_figure(monkeypatch):
    figs = []

    def keep(fig, out):
        figs.append(fig)
        return out

    monkeypatch.setattr(plotting, "_save", keep)
    return figs


def test_update_axes_have_integer_ticks_and_math_legends(unlike_runs, tmp_path, monkeypatch):
    figs = _captured_figure(monkeypatch)
    space = fake_run(tmp_path / "s", 3, algo="space", hd0=5.0, dynamic_hd=False, baseline=["builtin:cost"])
    plotting.plot_learning_curves([unlike_runs[2], space], tmp_path / "x.png")
    fig = figs[0]
    fig.canvas.draw()
    for ax in fig.axes:
        if not ax.axison:  # the legend's panel
            continue
        lo, hi = ax.get_xlim()
        ticks = [t for t in ax.get_xticks() if lo <= t <= hi]
        assert ticks and all(float(t).is_integer() for t in ticks), ticks
    texts = [t.get_text() for t in fig.axes[5].get_legend().get_texts()]
    assert any("$h_D^0$" in t for t in texts), texts
    assert not any("h_D" in t.replace("$h_D^0$", "").replace("$h_D$", "") for t in texts), texts
    assert any("$h_C$" in t for t in texts), texts
    assert "$J_C$" in fig.axes[0].get_ylabel()


def test_learning_curves_show_the_entropy_and_the_kl_of_each_update(tmp_path, monkeypatch):
    """Two panels below the paper's three: the policy's entropy, and the KL of each update on a
    log scale; runs written before those columns existed are still plotted."""
    figs = _captured_figure(monkeypatch)
    new = fake_run(tmp_path / "new", 5)
    rows = [{"update": u, "env_steps": u, "return_discounted": u, "return": 1.0, "cost": 0.0, "divergence": 1.0,
             "h_d": 1.0, "cumulative_cost": u, "entropy": 3.0 - 0.1 * u, "kl": 10.0 ** -u} for u in range(1, 6)]
    atomic_write_csv(new / "progress.csv", [*COLUMNS, "entropy", "kl"], rows)
    old = fake_run(tmp_path / "old", 5, value=2.0, batch_size=1_000)
    plotting.plot_learning_curves([new, old], tmp_path / "x.png")
    entropy_ax, kl_ax = figs[0].axes[3], figs[0].axes[4]
    assert "entropy" in entropy_ax.get_ylabel() and "KL" in kl_ax.get_ylabel()
    assert len(entropy_ax.lines) == 1 and np.allclose(entropy_ax.lines[0].get_ydata(), [2.9, 2.8, 2.7, 2.6, 2.5])
    assert kl_ax.get_yscale() == "log" and np.allclose(kl_ax.lines[0].get_ydata(), 10.0 ** -np.arange(1, 6))
    assert len(figs[0].axes[1].lines) == 2  # the old run is in the reward panel


def test_mapping_labels_are_kept(unlike_runs, tmp_path):
    groups = plotting.group_runs({unlike_runs[0]: "mine", unlike_runs[1]: "mine"})
    assert list(groups) == ["mine"] and len(groups["mine"]) == 2
    assert np.isfinite(plotting.mean_std([r for _, r in groups["mine"]], "return_discounted")[1]).all()


def test_a_figure_without_a_baseline_says_so_in_the_divergence_panel(tmp_path, monkeypatch):
    """TRPO and PCPO have no J_D: the panel says why it is empty instead of showing bare axes."""
    figs = _captured_figure(monkeypatch)
    runs = [fake_run(tmp_path / name, 4, algo=algo) for name, algo in (("t", "trpo"), ("p", "pcpo"))]
    plotting.plot_learning_curves(runs, tmp_path / "x.png")
    jd = figs[0].axes[2]
    assert not jd.lines
    assert any("no divergence" in t.get_text() for t in jd.texts), [t.get_text() for t in jd.texts]


def test_the_summary_figure_of_one_task_keeps_its_title_inside(tmp_path, monkeypatch):
    """The one-page summary (issue 27) with a single panel: its long title used to run off both
    edges of the figure; it is wrapped to the figure's width."""
    figs = _captured_figure(monkeypatch)
    runs = {"SPACE": [fake_run(tmp_path / "s", 4, algo="space")], "PCPO": [fake_run(tmp_path / "p", 4, algo="pcpo")]}
    title = "SPACE against PCPO: J_R against cumulative cost (results/study, a long directory name)"
    plotting.plot_cost_reward_panels({"Bottleneck": runs}, tmp_path / "x.png", title=title)
    fig = figs[0]
    fig.canvas.draw()
    box, figure_box = fig._suptitle.get_window_extent(), fig.bbox
    assert figure_box.x0 <= box.x0 and box.x1 <= figure_box.x1, (box, figure_box)
    assert fig._suptitle.get_text().replace("\n", " ") == title


def test_learning_curves_show_episode_lengths_when_the_runs_log_them(tmp_path, monkeypatch):
    """A sixth panel with the mean episode length (a run that ends its episodes early, such as an ant
    that falls, shows it there), the legend then below the panels; runs without the column keep the
    legend's panel."""
    figs = _captured_figure(monkeypatch)
    new = fake_run(tmp_path / "new", 4)
    rows = [{"update": u, "env_steps": u, "return_discounted": u, "return": 1.0, "cost": 0.0, "divergence": 1.0,
             "h_d": 1.0, "cumulative_cost": u, "entropy": 3.0, "kl": 0.1, "episode_length": 500.0 - 100 * u}
            for u in range(1, 5)]
    atomic_write_csv(new / "progress.csv", [*COLUMNS, "entropy", "kl", "episode_length"], rows)
    plotting.plot_learning_curves([new], tmp_path / "x.png")
    ax = figs[0].axes[5]
    assert ax.axison and "episode length" in ax.get_ylabel()
    assert np.allclose(ax.lines[0].get_ydata(), [400.0, 300.0, 200.0, 100.0])
    assert figs[0].legends and any("$h_C$" in t.get_text() for t in figs[0].legends[0].get_texts())
    plotting.plot_learning_curves([fake_run(tmp_path / "old", 4)], tmp_path / "y.png")
    assert not figs[1].axes[5].axison and figs[1].axes[5].get_legend() is not None
