"""scripts/first_step.py: a run's first update again, with the quadratic model's KL of its step."""

import csv
import importlib.util
from pathlib import Path

import pytest

import spacerl

ROOT = Path(__file__).resolve().parent.parent


def _script():
    spec = importlib.util.spec_from_file_location("first_step", ROOT / "scripts" / "first_step.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_first_step_reproduces_the_run_s_first_update_and_splits_the_model_s_kl(tmp_path):
    """The update it replays is the run's own (the same J_D, KL and entropy as progress.csv's first
    row), and the quadratic model's KL is given for the whole SPACE step and for each correction
    alone (each finite and positive: the reward step alone moves by δ)."""
    _, run_dir = spacerl.train("PointCircle", algo="space", baseline="builtin:cost", updates=1, batch_size=1000,
                               seed=3, run_dir=tmp_path / "run", progress=False, tensorboard=False)
    first = next(csv.DictReader(open(Path(run_dir) / "progress.csv")))
    out = _script().first_step(Path(run_dir))
    assert out["measured_kl"] == pytest.approx(float(first["kl"]), rel=1e-6)
    assert out["entropy"] == pytest.approx(float(first["entropy"]), rel=1e-6)
    assert out["J_D"] == pytest.approx(float(first["divergence"]), rel=1e-6)
    for key in ("model_kl", "model_kl_divergence_only", "model_kl_cost_only"):
        assert 0 < out[key] < float("inf"), key


def test_first_step_refuses_a_directory_that_is_not_a_run(tmp_path, capsys):
    assert _script().main([str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error:") and "config.json" in err and "Traceback" not in err
