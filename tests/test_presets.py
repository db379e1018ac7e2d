"""Named SPACE configurations (spacerl.presets; issue 28): what each sets per task, that the
candidates grid takes its settings from them, and --preset on train, experiment and the API."""

import json
import math

import pytest
from cli_helpers import SMALL, one_error, run

from spacerl.algorithms import resolve_config
from spacerl.api import train_arguments
from spacerl.config import TrainConfig
from spacerl.errors import SpaceRLError
from spacerl.experiments.grids import expand
from spacerl.presets import KNOBS, PRESETS, preset_settings

DEFAULTS = {k: TrainConfig.__dataclass_fields__[k].default for k in KNOBS}


def test_paper_is_every_knob_at_its_default_and_suits_every_algorithm():
    assert preset_settings("paper", "PointCircle") == DEFAULTS
    assert preset_settings("paper", "Grid", "pcpo") == DEFAULTS
    # the defaults are the paper's SPACE: resolving them changes nothing
    plain = resolve_config(TrainConfig(task="PointGather", algo="space", baseline=["builtin:cost"]))
    with_paper = resolve_config(TrainConfig(task="PointGather", algo="space", baseline=["builtin:cost"], **DEFAULTS))
    assert plain == with_paper


def test_each_part_takes_the_run_s_own_delta_and_log_std():
    assert preset_settings("kl_cap", "PointCircle")["max_divergence_kl"] == 1e-4  # Table 1's δ
    assert preset_settings("kl_cap", "CarRacing")["max_divergence_kl"] == 5e-4
    assert preset_settings("kl_cap", "PointCircle", settings={"delta": 0.01})["max_divergence_kl"] == 0.01
    assert math.isclose(preset_settings("sigma", "AntCircle")["baseline_log_std"], math.log(150.0))
    assert preset_settings("sigma", "AntCircle", settings={"init_log_std": -1.0})["baseline_log_std"] == -1.0
    both = preset_settings("jd_growth+kl_cap", "spacerl/PointGather-v0")  # an id works as the name does
    assert both == {**DEFAULTS, "hd_rule": "jd_growth", "max_divergence_kl": 1e-4}
    assert preset_settings("mean_kl", "Pendulum-v1")["divergence"] == "mean_kl"  # any environment
    for name, preset in PRESETS.items():  # every preset sets every knob, and only the knobs
        assert set(preset_settings(name, "PointCircle")) == set(KNOBS), name


def test_presets_beyond_the_paper_configure_space_only():
    with pytest.raises(SpaceRLError, match="configures SPACE"):
        preset_settings("jd_growth", "PointCircle", "pcpo")
    with pytest.raises(SpaceRLError, match="unknown preset 'nope'"):
        preset_settings("nope", "PointCircle")


def test_the_candidates_are_the_presets():
    """One home: each candidate of issue 28's selection runs with its preset's settings."""
    knobs = lambda settings: {k: settings.get(k, DEFAULTS[k]) for k in KNOBS}  # noqa: E731
    candidates = [knobs(s.settings) for s in expand("candidates", ["AntCircle"], 1, "study")]
    presets = [preset_settings(name, "AntCircle") for name in PRESETS]
    assert len(candidates) == len(presets) and all(c in presets for c in candidates)
    assert all(p in candidates for p in presets)


def test_experiment_preset_changes_space_only_and_paper_changes_nothing():
    plain = {s.algo: s for s in expand("fig10", ["PointCircle"], 1)}
    paper = {s.algo: s for s in expand("fig10", ["PointCircle"], 1, preset="paper")}
    assert {a: s.run_id for a, s in plain.items()} == {a: s.run_id for a, s in paper.items()}
    ours = {s.algo: s for s in expand("fig10", ["PointCircle"], 1, preset="jd_growth+kl_cap")}
    for algo in plain:
        assert (ours[algo].run_id == plain[algo].run_id) == (algo != "space"), algo
    assert ours["space"].label == "SPACE (π_B^cost) [preset jd_growth+kl_cap]"
    assert ours["space"].settings["hd_rule"] == "jd_growth"
    # the preset's SPACE is the candidate's run: the same id, so they share a run directory
    candidate = [s for s in expand("candidates", ["PointCircle"], 1) if s.label.startswith("SPACE, jd_growth + KL")]
    assert candidate[0].run_id == ours["space"].run_id
    with pytest.raises(SpaceRLError, match="varies"):
        expand("candidates", ["PointCircle"], 1, preset="jd_growth")
    with pytest.raises(SpaceRLError, match="--set cannot set it too"):
        expand("fig10", ["PointCircle"], 1, preset="kl_cap", settings={"max_divergence_kl": 0.5})


def test_train_preset_on_the_command_line(capsys, tmp_path):
    out = tmp_path / "run"
    rc, _, err = run(capsys, "train", "--task", "PointCircle", "--baseline", "builtin:cost", "--updates", "1",
                     *SMALL, "--preset", "geometric+kl_cap", "--set", "hd_growth=0.2", "--out", out)
    assert rc == 0, err
    cfg = json.loads((out / "config.json").read_text())["config"]
    assert cfg["hd_rule"] == "geometric" and cfg["max_divergence_kl"] == 1e-4 and cfg["hd_growth"] == 0.2
    # a resumed run keeps its own configuration
    line = one_error(*run(capsys, "train", "--resume", out, "--updates", "2", "--preset", "kl_cap")[::2])
    assert "own configuration" in line and "--preset" in line
    line = one_error(*run(capsys, "train", "--task", "PointCircle", "--algo", "pcpo", "--preset", "sigma",
                          "--out", tmp_path / "p")[::2])
    assert "configures SPACE" in line
    line = one_error(*run(capsys, "train", "--task", "PointCircle", "--preset", "nope", "--out", tmp_path / "q")[::2])
    assert "nope" in line


def test_replay_with_a_preset_takes_the_preset_not_the_replayed_knobs(tmp_path):
    cfg = resolve_config(TrainConfig(task="PointGather", algo="space", baseline=["builtin:cost"], hd_rule="jd_growth",
                                     baseline_log_std=0.0))
    d = tmp_path / "run"
    d.mkdir()
    (d / "config.json").write_text(json.dumps({"config": cfg.to_dict()}))
    got = train_arguments(d, preset="kl_cap")
    assert got["hd_rule"] == "paper" and got["baseline_log_std"] is None and got["max_divergence_kl"] == 1e-4
    assert train_arguments(d, preset="kl_cap", settings={"hd_rule": "geometric"})["hd_rule"] == "geometric"
    assert train_arguments(d)["hd_rule"] == "jd_growth"  # without a preset the replayed run's stay
