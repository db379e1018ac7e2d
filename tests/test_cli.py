"""The command line: outputs of train/plot/eval/baseline, and clear one-line errors for bad input."""

import json
import os
import pickle
import subprocess
import sys

import pytest
import torch
from safetensors.torch import save_file

from spacerl.cli import main
from spacerl.io import read_csv
from tests.cli_helpers import SMALL, run


def assert_clean_error(rc, err, *words):
    assert rc == 2, err
    assert "Traceback" not in err
    lines = [ln for ln in err.strip().splitlines() if ln]
    assert len(lines) == 1 and lines[0].startswith("error:"), err
    for w in words:
        assert w in lines[0], (w, lines[0])


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    """A short PCPO run on PointCircle made through the CLI."""
    d = tmp_path_factory.mktemp("cli") / "run"
    assert main(["train", "--task", "PointCircle", "--algo", "pcpo", "--updates", "2", "--out", str(d), *SMALL]) == 0
    return d


def test_train_outputs(trained, capsys):
    rows = read_csv(trained / "progress.csv")
    assert [r["update"] for r in rows] == ["1", "2"]
    cfg = json.loads((trained / "config.json").read_text())
    assert cfg["config"]["algo"] == "pcpo" and cfg["config"]["batch_size"] == 1000
    assert cfg["config"]["delta"] == 1e-4 and cfg["config"]["lam_c"] == 1.0  # Table 1 preset for PC


def test_space_with_options_and_resume(tmp_path, trained, capsys):
    d = tmp_path / "s"
    rc, out, err = run(capsys, "train", "--task", "PointCircle", "--algo", "space", "--baseline",
                       trained / "policy.safetensors", "--projection", "l2", "--fixed-hd", "--hd0", "2.5",
                       "--order", "sequential", "--updates", "2", "--out", d, *SMALL)
    assert rc == 0, err
    assert "J_R" in out and "J_C" in out
    cfg = json.loads((d / "config.json").read_text())["config"]
    assert cfg["projection"] == "l2" and cfg["dynamic_hd"] is False and cfg["hd0"] == 2.5
    assert cfg["space_order"] == "sequential"
    rows = read_csv(d / "progress.csv")
    assert all(float(r["h_d"]) == 2.5 for r in rows)  # fixed h_D
    rc, out, err = run(capsys, "train", "--resume", d, "--updates", "3", "--no-progress")
    assert rc == 0, err
    assert len(read_csv(d / "progress.csv")) == 3


def test_plot_and_eval(trained, tmp_path, capsys):
    png = tmp_path / "curves.png"
    rc, out, err = run(capsys, "plot", trained, "--out", png)
    assert rc == 0, err
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    png10 = tmp_path / "fig10.png"
    assert run(capsys, "plot", trained, "--out", png10, "--vs-cumulative-cost")[0] == 0 and png10.stat().st_size > 0
    gif = tmp_path / "ep.gif"
    rc, out, err = run(capsys, "eval", trained, "--episodes", "5", "--video", gif)
    assert rc == 0, err
    assert "return" in out and "cost" in out
    assert gif.read_bytes()[:6] == b"GIF89a"


def test_baseline_train_and_info(tmp_path, capsys):
    out = tmp_path / "b.safetensors"
    rc, o, err = run(capsys, "baseline", "train", "--task", "PointGather", "--kind", "near", "--updates", "1",
                     "--batch-size", "600", "--eval-episodes", "20", "--out", out, "--no-progress")
    assert rc == 0, err
    assert out.is_file() and "J_C" in o
    rc, o, err = run(capsys, "baseline", "info", out)
    assert rc == 0 and "kind: near" in o and "J_R" in o


# --- bad input -----------------------------------------------------------------------------


def test_unknown_task_and_algorithm(tmp_path, capsys):
    rc, _, err = run(capsys, "train", "--task", "PointSquare", "--out", tmp_path / "x", *SMALL)
    assert_clean_error(rc, err, "unknown task", "PointCircle")
    rc, _, err = run(capsys, "train", "--task", "PointCircle", "--algo", "ppo", "--out", tmp_path / "x")
    assert_clean_error(rc, err, "ppo")


@pytest.mark.parametrize("args,word", [
    (["--updates", "-3"], "positive integer"),
    (["--updates", "ten"], "positive integer"),
    (["--batch-size", "0"], "positive integer"),
    (["--hd0", "nan"], "finite"),
    (["--h-c", "abc"], "number"),
    (["--seed", "1.5"], "integer"),
    (["--set", "delta=-1"], "delta"),
    (["--set", "gamma=2"], "gamma"),
    (["--set", "no_such_setting=1"], "no_such_setting"),
])
def test_invalid_numbers(tmp_path, capsys, args, word):
    rc, _, err = run(capsys, "train", "--task", "PointCircle", "--algo", "pcpo", "--out", tmp_path / "x", *args)
    assert_clean_error(rc, err, word)


def test_space_without_baseline(tmp_path, capsys):
    rc, _, err = run(capsys, "train", "--task", "PointCircle", "--algo", "space", "--out", tmp_path / "x", *SMALL)
    assert_clean_error(rc, err, "baseline")


def test_missing_and_corrupt_baseline_files(tmp_path, capsys):
    rc, _, err = run(capsys, "train", "--algo", "space", "--baseline", tmp_path / "nope.safetensors",
                     "--out", tmp_path / "x", *SMALL)
    assert_clean_error(rc, err, "not found")
    junk = tmp_path / "junk.safetensors"
    junk.write_bytes(os.urandom(300))
    rc, _, err = run(capsys, "train", "--algo", "space", "--baseline", junk, "--out", tmp_path / "y", *SMALL)
    assert_clean_error(rc, err, "junk.safetensors")
    plain = tmp_path / "plain.safetensors"  # a valid safetensors file that is not a spacerl policy
    save_file({"w": torch.zeros(3)}, plain)
    rc, _, err = run(capsys, "train", "--algo", "space", "--baseline", plain, "--out", tmp_path / "z", *SMALL)
    assert_clean_error(rc, err, "not a spacerl")


def test_baseline_shape_mismatch_names_both_shapes(tmp_path, capsys):
    d = tmp_path / "gather"
    assert main(["train", "--task", "PointGather", "--algo", "pcpo", "--updates", "1", "--out", str(d), *SMALL]) == 0
    rc, _, err = run(capsys, "train", "--task", "PointCircle", "--algo", "space", "--baseline",
                     d / "policy.safetensors", "--out", tmp_path / "x", *SMALL)
    assert_clean_error(rc, err, "(29,)", "(9,)")


class _Payload:
    def __reduce__(self):
        return (os.system, (f"touch {self.marker}",))


def test_files_crafted_to_run_code_are_refused(tmp_path, capsys):
    marker = tmp_path / "PWNED"
    _Payload.marker = marker
    evil_pickle = tmp_path / "evil.safetensors"
    evil_pickle.write_bytes(pickle.dumps(_Payload()))
    evil_torch = tmp_path / "evil.pt"
    torch.save({"policy": _Payload()}, evil_torch)
    for f in (evil_pickle, evil_torch):
        rc, _, err = run(capsys, "train", "--algo", "space", "--baseline", f, "--out", tmp_path / f.stem, *SMALL)
        assert_clean_error(rc, err)
        rc, _, err = run(capsys, "eval", f, "--task", "PointCircle")
        assert_clean_error(rc, err)
    assert not marker.exists()
    # a safetensors file whose header names a Python callable as the policy kind
    spec = {"kind": "os.system", "obs_dim": 9}
    meta = {"spacerl": json.dumps({"format": "spacerl-policy/1", "policy_spec": spec, "info": {}})}
    forged = tmp_path / "forged.safetensors"
    save_file({"policy.x": torch.zeros(1)}, forged, metadata=meta)
    rc, _, err = run(capsys, "eval", forged, "--task", "PointCircle")
    assert_clean_error(rc, err, "unknown policy kind")


def test_corrupt_checkpoint_and_config_on_resume(trained, tmp_path, capsys):
    import shutil

    d = tmp_path / "copy"
    shutil.copytree(trained, d)
    ck = d / "checkpoint.safetensors"
    ck.write_bytes(ck.read_bytes()[: len(ck.read_bytes()) // 2])
    rc, _, err = run(capsys, "train", "--resume", d, "--updates", "3", "--no-progress")
    assert_clean_error(rc, err, "checkpoint.safetensors")
    (d / "config.json").write_text("{not json")
    rc, _, err = run(capsys, "train", "--resume", d, "--updates", "3", "--no-progress")
    assert_clean_error(rc, err, "malformed config")
    (d / "config.json").write_text(json.dumps({"config": {"algo": "pcpo", "gamma": "high"}}))
    rc, _, err = run(capsys, "train", "--resume", d, "--updates", "3", "--no-progress")
    assert_clean_error(rc, err, "gamma")
    rc, _, err = run(capsys, "train", "--resume", tmp_path / "nothing", "--updates", "3")
    assert_clean_error(rc, err, "not a spacerl run directory")


def test_existing_run_directory_is_not_overwritten(trained, capsys):
    rc, _, err = run(capsys, "train", "--task", "PointCircle", "--algo", "pcpo", "--out", trained, *SMALL)
    assert_clean_error(rc, err, "already holds a run")


def test_resume_rejects_other_options(trained, capsys):
    rc, _, err = run(capsys, "train", "--resume", trained, "--algo", "cpo", "--updates", "3")
    assert_clean_error(rc, err, "--resume")


def test_plot_and_eval_bad_input(tmp_path, capsys):
    rc, _, err = run(capsys, "plot", tmp_path, "--out", tmp_path / "x.png")
    assert_clean_error(rc, err, "progress.csv")
    rc, _, err = run(capsys, "eval", tmp_path / "missing")
    assert_clean_error(rc, err)


def test_console_script_error_has_no_traceback(tmp_path):
    out = subprocess.run([sys.executable, "-m", "spacerl.cli", "train", "--task", "Nope", "--out", str(tmp_path / "x")],
                         capture_output=True, text=True, check=False)
    assert out.returncode == 2 and "Traceback" not in out.stderr and out.stderr.startswith("error:")


@pytest.mark.parametrize("args,word", [
    (["--set", "baseline=3"], "--baseline"),
    (["--set", "updates=3"], "--updates"),
    (["--set", "task=PointGather"], "--task"),
    (["--seed", "-1"], "seed"),
    (["--seed", "99999999999999999999999"], "seed"),
    (["--set", "init_log_std=800"], "init_log_std"),
    (["--set", "policy_hidden=[0]"], "policy_hidden"),
])
def test_more_invalid_settings(tmp_path, capsys, args, word):
    rc, _, err = run(capsys, "train", "--task", "PointCircle", "--algo", "pcpo", "--out", tmp_path / "x", *args)
    assert_clean_error(rc, err, word)


def test_output_paths_in_the_way(tmp_path, trained, capsys):
    afile = tmp_path / "afile"
    afile.write_text("x")
    rc, _, err = run(capsys, "train", "--task", "PointCircle", "--algo", "pcpo", "--out", afile, *SMALL)
    assert_clean_error(rc, err, "not a directory")
    rc, _, err = run(capsys, "plot", trained, "--out", afile / "x.png")
    assert_clean_error(rc, err)
    rc, _, err = run(capsys, "eval", trained, "--episodes", "2", "--video", afile / "v.gif")
    assert_clean_error(rc, err)
    rc, _, err = run(capsys, "experiment", "fig12", "--out", afile, "--dry-run")
    assert_clean_error(rc, err, "not a directory")


def test_gymnasium_env_without_cost(tmp_path, capsys):
    rc, _, err = run(capsys, "train", "--task", "CartPole-v1", "--algo", "trpo", "--baseline", "none",
                     "--out", tmp_path / "c", *SMALL)
    assert_clean_error(rc, err, "cost")


def test_crafted_policy_sizes_and_checkpoint_state(tmp_path, trained, capsys):
    import shutil

    for spec in ({"kind": "gaussian_mlp", "obs_dim": -1, "act_dim": 2, "hidden": [4]},
                 {"kind": "gaussian_mlp", "obs_dim": 9, "act_dim": 2, "hidden": [10**9]}):
        meta = {"spacerl": json.dumps({"format": "spacerl-policy/1", "policy_spec": spec, "info": {}})}
        f = tmp_path / "crafted.safetensors"
        save_file({"policy.x": torch.zeros(1)}, f, metadata=meta)
        rc, _, err = run(capsys, "eval", f, "--task", "PointCircle")
        assert_clean_error(rc, err, "invalid")
    # a checkpoint whose training state was tampered with
    from safetensors import safe_open

    d = tmp_path / "copy"
    shutil.copytree(trained, d)
    ck = d / "checkpoint.safetensors"
    with safe_open(ck, "pt") as f:
        meta = json.loads(f.metadata()["spacerl"])
        tensors = {k: f.get_tensor(k) for k in f.keys()}  # noqa: SIM118 (safe_open is not iterable)
    meta["state"]["update"] = "2"
    save_file(tensors, ck, metadata={"spacerl": json.dumps(meta)})
    rc, _, err = run(capsys, "train", "--resume", d, "--updates", "3", "--no-progress")
    assert_clean_error(rc, err, "corrupt training state")


def test_plot_of_a_damaged_progress_file(tmp_path, trained, capsys):
    import shutil

    d = tmp_path / "copy"
    shutil.copytree(trained, d)
    (d / "progress.csv").write_text("update,return\n1,2\n")
    rc, _, err = run(capsys, "plot", d, "--out", tmp_path / "x.png")
    assert_clean_error(rc, err, "lacks the column")
    (d / "progress.csv").write_bytes(b"\xff\xfe\x00garbage")
    rc, _, err = run(capsys, "plot", d, "--out", tmp_path / "x.png")
    assert_clean_error(rc, err)


def test_a_closed_stdout_stops_the_command_quietly():
    """``spacerl baseline list | head -3``: once the reader has gone, the command stops without an
    ``error: [Errno 32] Broken pipe`` line (it printed one), with the shell's status for SIGPIPE."""
    import subprocess
    import sys

    proc = subprocess.Popen([sys.executable, "-m", "spacerl.cli", "baseline", "list"], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE)
    proc.stdout.close()  # the reader goes away before the command writes
    _, err = proc.communicate(timeout=120)
    assert b"error" not in err.lower(), err
    assert proc.returncode == 141
