"""Baselines by every name --baseline takes, eval of custom-environment runs, video checks
before the evaluation, the policy named in shape errors, bench tables with a header, the API summary."""

import textwrap

from spacerl.cli import main
from tests.cli_helpers import SMALL, one_error, run

# --- item 3: shipped baselines can be inspected ------------------------------------------------


def test_baseline_info_takes_builtin_names(capsys):
    rc, out, err = run(capsys, "baseline", "info", "builtin:cost", "--task", "PointCircle")
    assert rc == 0, err
    assert "kind: cost" in out and "task: PointCircle" in out and "J_C" in out
    rc, _, err = run(capsys, "baseline", "info", "builtin:cost")
    line = one_error(rc, err)
    assert "--task" in line and "PointCircle" in line and "PointGather" in line


def test_baseline_info_takes_a_run_directory(tmp_path, capsys):
    d = tmp_path / "r"
    assert main(["train", "--algo", "pcpo", "--updates", "1", "--out", str(d), *SMALL]) == 0
    capsys.readouterr()
    rc, out, err = run(capsys, "baseline", "info", d)
    assert rc == 0, err
    assert "policy.safetensors" in out and "task: PointCircle" in out


def test_baseline_list_shows_the_shipped_ones_with_their_numbers(capsys):
    from spacerl.baselines import builtin_path
    from spacerl.checkpoint import load_policy

    rc, out, err = run(capsys, "baseline", "list")
    assert rc == 0, err
    for task in ("PointCircle", "PointGather"):
        for kind in ("cost", "reward", "near"):
            line = next(ln for ln in out.splitlines() if task in ln and f"builtin:{kind}" in ln)
            info = load_policy(builtin_path(task, kind))[1]
            assert f"J_R {info['J_R']:.4g}" in line and f"J_C {info['J_C']:.4g}" in line, line


# --- item 10: baseline info shows the full --out path ------------------------------------------------


def test_baseline_command_records_the_full_out_path(tmp_path, capsys):
    out = tmp_path / "sub dir" / "b.safetensors"
    out.parent.mkdir()
    rc, _, err = run(capsys, "baseline", "train", "--task", "PointGather", "--kind", "cost", "--updates", "1",
                     "--batch-size", "300", "--eval-episodes", "5", "--out", out, "--no-progress")
    assert rc == 0, err
    rc, o, err = run(capsys, "baseline", "info", out)
    assert rc == 0, err
    import shlex

    command = next(ln for ln in o.splitlines() if "command:" in ln).split("command: ", 1)[1]
    assert shlex.split(command)[-1] == str(out)


def test_baseline_training_resumes_its_run_dir_and_refuses_another_kinds(tmp_path, capsys):
    import json

    run_dir, out = tmp_path / "run", tmp_path / "b.safetensors"
    args = ["baseline", "train", "--task", "PointGather", "--kind", "cost", "--batch-size", "300", "--eval-episodes", "5",
            "--run-dir", run_dir, "--out", out, "--no-progress"]
    assert run(capsys, *args, "--updates", "1")[0] == 0
    assert run(capsys, *args, "--updates", "3")[0] == 0  # resumed: two more updates, not three new ones
    rows = (run_dir / "progress.csv").read_text().splitlines()
    assert [r.split(",")[0] for r in rows[1:]] == ["1", "2", "3"]
    assert json.loads((run_dir / "config.json").read_text())["config"]["h_c"] == 0.0
    other = [a if a != "cost" else "reward" for a in args]
    rc, _, err = run(capsys, *other, "--updates", "4")
    assert "another training" in one_error(rc, err)


def test_baseline_training_takes_settings_records_them_and_refuses_its_own(tmp_path, capsys):
    """``baseline train --set KEY=VALUE`` trains with that setting (e.g. the ant's δ = 10⁻² variant,
    issue 26), records it in the file and its command, and resumes only the same settings; the
    settings the kind defines (algorithm, h_C) and unknown keys are one error line."""
    import json
    import shlex

    from spacerl.checkpoint import load_policy

    run_dir, out = tmp_path / "run", tmp_path / "b.safetensors"
    args = ["baseline", "train", "--task", "PointGather", "--kind", "reward", "--batch-size", "300", "--eval-episodes",
            "3", "--run-dir", run_dir, "--out", out, "--no-progress"]
    assert run(capsys, *args, "--updates", "1", "--set", "delta=0.02")[0] == 0
    assert json.loads((run_dir / "config.json").read_text())["config"]["delta"] == 0.02
    info = load_policy(out)[1]
    assert info["settings"] == {"delta": 0.02}
    assert "--set delta=0.02" in info["command"] and shlex.split(info["command"])[-1] == str(out)
    assert run(capsys, *args, "--updates", "2", "--set", "delta=0.02")[0] == 0  # the same training: resumed
    for other in (["--set", "delta=0.03"], []):  # other settings, or none: not this training
        rc, _, err = run(capsys, *args, "--updates", "3", *other)
        assert "another training" in one_error(rc, err)
    for bad, message in (("h_c=1", "the kind defines"), ("algo=pcpo", "the kind defines"), ("bogus=1", "unknown")):
        rc, _, err = run(capsys, *args, "--updates", "1", "--set", bad)
        assert message in one_error(rc, err)


# --- item 6: eval of a run on a Python factory -----------------------------------------------------


MODULE = '''
import gymnasium as gym

class PendulumCost(gym.Wrapper):
    def step(self, a):
        obs, r, term, trunc, info = self.env.step(a)
        return obs, r, term, trunc, {**info, "cost": float(abs(a[0]) > 1.0)}

def make_env():
    return PendulumCost(gym.make("Pendulum-v1"))
'''


def test_eval_takes_module_function_for_custom_env_runs(tmp_path, capsys, monkeypatch):
    import importlib
    import sys

    import spacerl

    (tmp_path / "ux_pendulum_cost.py").write_text(textwrap.dedent(MODULE))
    monkeypatch.chdir(tmp_path)
    monkeypatch.syspath_prepend(str(tmp_path))
    mod = importlib.import_module("ux_pendulum_cost")
    spacerl.train(mod.make_env, algo="pcpo", run_dir=tmp_path / "p", updates=1, batch_size=400, progress=False)
    sys.modules.pop("ux_pendulum_cost")
    rc, _, err = run(capsys, "eval", tmp_path / "p", "--episodes", "2")
    line = one_error(rc, err)
    assert "custom environment" in line and "MODULE:FUNCTION" in line
    rc, out, err = run(capsys, "eval", tmp_path / "p", "--episodes", "2", "--task", "ux_pendulum_cost:make_env")
    assert rc == 0, err
    assert "length 200" in out
    rc, _, err = run(capsys, "eval", tmp_path / "p", "--task", "no_such_module_x:make_env")
    assert "cannot import" in one_error(rc, err)


def test_api_prints_the_summary_unless_progress_is_off(tmp_path, capsys):
    import spacerl

    spacerl.train("PointCircle", algo="pcpo", run_dir=tmp_path / "a", updates=1, batch_size=500)
    out = capsys.readouterr().out
    assert "samples per update" in out and "J_R" in out and "J_C" in out and "s/update" in out
    spacerl.train("PointCircle", algo="pcpo", run_dir=tmp_path / "b", updates=1, batch_size=500, progress=False)
    assert capsys.readouterr().out == ""


# --- item 9: eval checks ---------------------------------------------------------------------------


def test_mp4_without_writer_fails_before_evaluating(tmp_path, capsys, monkeypatch):
    import sys

    import spacerl.evaluate as ev

    d = tmp_path / "r"
    assert main(["train", "--algo", "pcpo", "--updates", "1", "--out", str(d), *SMALL]) == 0
    capsys.readouterr()
    monkeypatch.setitem(sys.modules, "imageio", None)  # import imageio → ImportError
    monkeypatch.setitem(sys.modules, "imageio.v3", None)

    def no_evaluation(*a, **k):
        raise AssertionError("evaluated before checking the video writer")

    monkeypatch.setattr(ev, "evaluate", no_evaluation)
    rc, _, err = run(capsys, "eval", d, "--episodes", "2", "--video", tmp_path / "x.mp4")
    assert "imageio" in one_error(rc, err)
    rc, _, err = run(capsys, "eval", d, "--episodes", "2", "--video", tmp_path / "x.avi")
    assert ".gif" in one_error(rc, err)


def test_eval_of_a_policy_of_the_wrong_shape_says_policy(tmp_path, capsys):
    d = tmp_path / "gather"
    assert main(["train", "--task", "PointGather", "--algo", "pcpo", "--updates", "1", "--out", str(d), *SMALL]) == 0
    capsys.readouterr()
    rc, _, err = run(capsys, "eval", d / "policy.safetensors", "--task", "PointCircle", "--episodes", "2")
    line = one_error(rc, err)
    assert line.startswith("error: policy ") and "baseline" not in line and "(29,)" in line


# --- item 10: bench tables ---------------------------------------------------------------------------


def test_bench_out_writes_a_header_to_a_new_file(tmp_path, capsys):
    table = tmp_path / "bench.md"
    args = ["bench", "--task", "PointCircle", "--algo", "trpo", "--batch-size", "300", "--updates", "2", "--out", table]
    rc, _, err = run(capsys, *args)
    assert rc == 0, err
    lines = table.read_text().splitlines()
    assert lines[0].startswith("| task |") and set(lines[1]) <= set("|-: ") and lines[2].startswith("| PointCircle |")
    assert lines[0].count("|") == lines[2].count("|")
    rc, _, err = run(capsys, *args)
    assert rc == 0, err
    lines = table.read_text().splitlines()
    assert len(lines) == 4 and lines[3].startswith("| PointCircle |")
