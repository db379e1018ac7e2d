"""--env-arg mistakes are one error line, exit 2, on every task (issue 25 items 4 and 5)."""

import pytest

from tests.cli_helpers import SMALL, one_error, run


@pytest.mark.parametrize("task", ["PointCircle", "PointGather", "AntCircle"])
def test_an_unknown_key_on_a_batched_task_names_the_key_and_the_known_ones(capsys, tmp_path, task):
    rc, _, err = run(capsys, "train", "--task", task, "--algo", "trpo", "--env-arg", "colour=red",
                     "--updates", "1", *SMALL, "--out", tmp_path / "run")
    line = one_error(rc, err)
    assert "'colour'" in line and "it takes:" in line and ("radius" in line or "n_apples" in line), line


@pytest.mark.parametrize("arg, says", [("renderer=nope", "renderer must be one of"),
                                       ("step_penalty=abc", "step_penalty='abc'")])
def test_a_bad_value_on_car_racing_is_one_line(capsys, tmp_path, arg, says):
    rc, _, err = run(capsys, "train", "--task", "CarRacing", "--algo", "trpo", "--env-arg", arg,
                     "--updates", "1", *SMALL, "--out", tmp_path / "run")
    line = one_error(rc, err)
    assert says in line and "CarRacing" in line, line


def test_a_bad_value_in_eval_is_one_line(capsys, tmp_path):
    rc, _, err = run(capsys, "train", "--task", "PointCircle", "--algo", "trpo", "--updates", "1", *SMALL,
                     "--out", tmp_path / "run")
    assert rc == 0, err
    rc, _, err = run(capsys, "eval", tmp_path / "run", "--episodes", "1", "--env-arg", "radius=abc")
    line = one_error(rc, err)
    assert "radius='abc'" in line, line


@pytest.mark.parametrize("args, says", [(["gui=maybe"], "gui must be true or false, got 'maybe'"),
                                        (["gui=true"], "needs a display")])
def test_sumo_gui_that_cannot_work_is_one_line_at_once(capsys, tmp_path, monkeypatch, args, says):
    pytest.importorskip("traci")
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    extra = [x for a in args for x in ("--env-arg", a)]
    rc, _, err = run(capsys, "train", "--task", "Grid", "--algo", "trpo", "--env-arg", "sumo=traci", *extra,
                     "--updates", "1", *SMALL, "--out", tmp_path / "run")
    line = one_error(rc, err)
    assert says in line, line
