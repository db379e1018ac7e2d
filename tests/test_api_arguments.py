"""spacerl.api.train_arguments: the merge of a replayed run, settings and arguments that
``spacerl train --config ... --set ... --seed ...`` performs, for Python users too."""

import json

import pytest

from spacerl.algorithms import resolve_config
from spacerl.api import train_arguments
from spacerl.config import TrainConfig
from spacerl.errors import SpaceRLError


@pytest.fixture
def replayed(tmp_path):
    """A run directory whose config.json records a pcpo run on PointGather (no training needed)."""
    cfg = resolve_config(TrainConfig(task="PointGather", algo="pcpo", baseline=["builtin:cost"], seed=7, updates=9,
                                     delta=3e-4, cg_iters=12, env_kwargs={"a": 1, "b": 2}))
    d = tmp_path / "run"
    d.mkdir()
    (d / "config.json").write_text(json.dumps({"config": cfg.to_dict()}))
    return d


def test_no_replay_gives_the_defaults_and_the_settings():
    got = train_arguments(settings={"delta": 2e-4})
    assert got == {"env": "PointCircle", "algo": "space", "baseline": None, "updates": None, "delta": 2e-4}


def test_replay_then_settings_then_arguments(replayed):
    got = train_arguments(replayed / "config.json", algo="trpo", settings={"seed": 3, "cg_iters": 4},
                          env_kwargs={"b": 5, "c": 6})
    assert got["env"] == "PointGather" and got["updates"] == 9 and got["baseline"] == ["builtin:cost"]
    assert got["algo"] == "trpo"  # an argument beats the replayed run
    assert got["seed"] == 3 and got["cg_iters"] == 4  # settings beat the replayed run
    assert got["delta"] == 3e-4 and got["hd0"] == 3.0  # the rest is the replayed run's, resolved
    assert got["env_kwargs"] == {"a": 1, "b": 5, "c": 6}  # merged key by key, the given ones on top
    assert "task" not in got  # it is the env argument
    assert set(got) - {"env", "algo", "baseline", "updates"} <= set(TrainConfig.__dataclass_fields__)
    same = train_arguments(replayed, task="PointCircle", baseline=[], updates=2)  # the directory works too
    assert (same["env"], same["baseline"], same["updates"], same["seed"]) == ("PointCircle", [], 2, 7)


def test_env_kwargs_of_settings_are_merged_with_the_given_ones():
    got = train_arguments(settings={"env_kwargs": {"x": 1, "y": 2}}, env_kwargs={"y": 3})
    assert got["env_kwargs"] == {"x": 1, "y": 3}


@pytest.mark.parametrize("settings,message", [
    ({"deltaa": 1e-4}, "unknown setting(s) deltaa"),
    ({"task": "Grid"}, "task is an argument, not a setting"),
    ({"updates": 3, "algo": "pcpo"}, "algo, updates are arguments"),
])
def test_bad_keys_raise(settings, message):
    with pytest.raises(SpaceRLError, match=message.replace("(", r"\(").replace(")", r"\)")):
        train_arguments(settings=settings)


def test_bad_keys_raise_with_a_replayed_run_too(replayed):
    with pytest.raises(SpaceRLError, match="unknown setting"):
        train_arguments(replayed, settings={"nope": 1})


def test_what_cannot_be_replayed(tmp_path, replayed):
    other = tmp_path / "notes.json"
    other.write_text("{}")
    with pytest.raises(SpaceRLError, match="config.json or its run directory"):
        train_arguments(other)
    with pytest.raises(SpaceRLError, match="no such file or run directory"):
        train_arguments(tmp_path / "missing")
    data = json.loads((replayed / "config.json").read_text())
    data["config"]["baseline"] = [str(tmp_path / "moved.safetensors")]
    (replayed / "config.json").write_text(json.dumps(data))
    with pytest.raises(SpaceRLError, match="is not a file here"):
        train_arguments(replayed)
    assert train_arguments(replayed, baseline=["builtin:near"])["baseline"] == ["builtin:near"]
    data["config"]["task"] = "custom"
    (replayed / "config.json").write_text(json.dumps(data))
    with pytest.raises(SpaceRLError, match="custom environment"):
        train_arguments(replayed)
