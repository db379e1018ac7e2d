"""spacerl train as a new user meets it: required baselines, resume refusals, interrupts,
the samples per update, help texts, --list-settings, --config, --no-tensorboard, checks."""

import json
import shlex
import shutil

import pytest

from spacerl.cli import build_parser, main
from spacerl.io import read_csv
from tests.cli_helpers import SMALL, one_error, run


@pytest.fixture(scope="module")
def done_run(tmp_path_factory):
    d = tmp_path_factory.mktemp("ux") / "run"
    assert main(["train", "--task", "PointCircle", "--algo", "pcpo", "--updates", "2", "--out", str(d), *SMALL]) == 0
    return d


def help_of(*command):
    parser = build_parser()
    sub = parser
    for name in command:
        sub = next(a for a in sub._actions if a.dest in ("command", "baseline_command")).choices[name]
    return sub.format_help()


# --- item 2: the default algorithm needs --baseline --------------------------------------------


def test_missing_baseline_error_shows_the_command_that_works(tmp_path, capsys):
    out = tmp_path / "x"
    rc, _, err = run(capsys, "train", "--task", "PointCircle", "--out", out, *SMALL)
    line = one_error(rc, err)
    assert "--baseline builtin:cost" in line
    quoted = line.split('"')[1]  # the command in quotes runs
    assert quoted.startswith("spacerl train") and "--task PointCircle" in quoted and str(out) in quoted
    assert main([*shlex.split(quoted)[1:], "--updates", "1"]) == 0


def test_help_says_which_algorithms_need_a_baseline():
    text = " ".join(help_of("train").split())
    assert "need --baseline" in text and "pcpo, cpo, trpo do not" in text
    assert "default algorithm space" in text or "required by space" in text


# --- item 4: resume without a checkpoint -----------------------------------------------------------


def test_resume_without_checkpoint_is_refused(done_run, tmp_path, capsys):
    d = tmp_path / "copy"
    shutil.copytree(done_run, d)
    (d / "checkpoint.safetensors").unlink()
    (d / "checkpoint.prev.safetensors").unlink(missing_ok=True)
    before = (d / "progress.csv").read_text()
    rc, _, err = run(capsys, "train", "--resume", d, "--updates", "3", "--no-progress")
    line = one_error(rc, err)
    assert "checkpoint.safetensors is missing" in line and "2 row(s)" in line
    assert "--config" in line and "afresh" in line
    assert (d / "progress.csv").read_text() == before  # nothing rewritten


def test_corrupt_checkpoint_says_how_to_recover(done_run, tmp_path, capsys):
    d = tmp_path / "copy"
    shutil.copytree(done_run, d)
    prev = d / "checkpoint.prev.safetensors"
    assert prev.is_file()  # the checkpoint it replaced: the state after update 1
    ck = d / "checkpoint.safetensors"
    ck.write_bytes(ck.read_bytes()[:100])
    rc, _, err = run(capsys, "train", "--resume", d, "--updates", "3", "--no-progress")
    line = one_error(rc, err)
    assert "last good state (update 1)" in line and "afresh" in line
    cmd = line.split('"mv ')[1].split('"')[0]
    src, dst = shlex.split(cmd)
    shutil.move(src, dst)
    rc, _, err = run(capsys, "train", "--resume", d, "--updates", "3", "--no-progress")
    assert rc == 0, err
    assert [r["update"] for r in read_csv(d / "progress.csv")] == ["1", "2", "3"]


# --- item 5: the interrupt message -----------------------------------------------------------------


def test_interrupt_message_names_the_run_and_updates(tmp_path, capsys, monkeypatch):
    from spacerl.logger import RunLogger

    log = RunLogger.log

    def interrupt_at_2(self, row):
        log(self, row)
        if row["update"] == 2:
            raise KeyboardInterrupt

    monkeypatch.setattr(RunLogger, "log", interrupt_at_2)
    d = tmp_path / "my run"
    rc, _, err = run(capsys, "train", "--algo", "pcpo", "--updates", "3", "--out", d, *SMALL)
    assert rc == 130
    assert "DIR" not in err and f"--resume {shlex.quote(str(d))} --updates 3" in err, err
    assert "update 1" in err
    monkeypatch.setattr(RunLogger, "log", log)
    cmd = err.split("continue with: ")[1].strip()
    assert main([*shlex.split(cmd)[1:], "--no-progress"]) == 0
    assert len(read_csv(d / "progress.csv")) == 3


# --- item 7: the effective batch -------------------------------------------------------------------


@pytest.mark.parametrize("task,asked,got", [("PointCircle", 7, "50"), ("PointGather", 1000, "1,005")])
def test_effective_samples_per_update_are_printed(tmp_path, capsys, task, asked, got):
    rc, out, err = run(capsys, "train", "--task", task, "--algo", "pcpo", "--updates", "1", "--batch-size", asked,
                       "--out", tmp_path / "r", "--no-progress")
    assert rc == 0, err
    first = out.splitlines()[0]
    assert f"{got} samples per update" in first and f"batch size {asked:,} rounded up" in first, first
    assert sum("samples per update" in ln for ln in out.splitlines()) == 1


# --- item 8: help, --list-settings, --config, --no-tensorboard, --checkpoint-every -------------------


def parser_of(*command):
    sub = build_parser()
    for name in command:
        sub = next(a for a in sub._actions if a.dest in ("command", "baseline_command")).choices[name]
    return sub


def test_help_texts():
    for command in (("train",), ("baseline", "train"), ("baseline", "info"), ("bench",), ("eval",), ("plot",)):
        for action in parser_of(*command)._actions:
            if action.option_strings and action.dest != "help":
                assert action.help, (command, action.option_strings)
    train = " ".join(help_of("train").split())
    assert "(default PointCircle)" in train and "1000 for the MuJoCo tasks" in train
    for flag in ("--list-settings", "--config", "--no-tensorboard", "--checkpoint-every"):
        assert flag in train


def test_list_settings_prints_every_setting_with_type_and_default(capsys):
    import dataclasses

    from spacerl.config import TrainConfig

    rc, out, err = run(capsys, "train", "--list-settings", "--task", "PointGather")
    assert rc == 0, err
    lines = {ln.split()[0]: ln for ln in out.splitlines()[2:]}
    for f in dataclasses.fields(TrainConfig):
        if f.name in ("task", "algo", "baseline", "updates"):
            continue
        assert f.name in lines, f.name
        help_text = f.metadata.get("help", "")
        if help_text:
            assert help_text in lines[f.name]
    assert "float" in lines["delta"] and "0.0001 (Table 1, PointGather)" in lines["delta"]
    assert lines["critic_epochs"].split()[1:3] == ["int", "5"]
    assert "0.5 (Table 1, PointGather)" in lines["h_c"] and "--h-c" in lines["h_c"]


def test_config_replays_a_run_with_overrides(done_run, tmp_path, capsys):
    d = tmp_path / "replay"
    rc, _, err = run(capsys, "train", "--config", done_run / "config.json", "--seed", "3", "--out", d,
                       "--no-progress")
    assert rc == 0, err
    a = json.loads((done_run / "config.json").read_text())["config"]
    b = json.loads((d / "config.json").read_text())["config"]
    assert b["seed"] == 3 and len(read_csv(d / "progress.csv")) == a["updates"] == 2
    assert {k: v for k, v in a.items() if k != "seed"} == {k: v for k, v in b.items() if k != "seed"}


def test_no_tensorboard_and_checkpoint_every(tmp_path, capsys):
    d = tmp_path / "quiet"
    rc, _, err = run(capsys, "train", "--algo", "pcpo", "--updates", "3", "--checkpoint-every", "2",
                     "--no-tensorboard", "--out", d, *SMALL)
    assert rc == 0, err
    assert not (d / "tb").exists()
    assert json.loads((d / "config.json").read_text())["config"]["checkpoint_every"] == 2
    rc, _, err = run(capsys, "train", "--resume", d, "--updates", "4", "--no-progress")
    assert rc == 0, err
    assert not (d / "tb").exists()  # the resumed run keeps the choice


# --- item 9: checks --------------------------------------------------------------------------------


def test_negative_h_c_needs_the_user_to_insist(tmp_path, capsys):
    rc, _, err = run(capsys, "train", "--algo", "pcpo", "--h-c", "-5", "--out", tmp_path / "x", *SMALL)
    line = one_error(rc, err)
    assert "negative" in line and "--allow-negative-h-c" in line
    rc, _, err = run(capsys, "train", "--algo", "pcpo", "--h-c", "-5", "--allow-negative-h-c", "--updates", "1",
                     "--out", tmp_path / "y", *SMALL)
    assert rc == 0, err
    assert json.loads((tmp_path / "y" / "config.json").read_text())["config"]["h_c"] == -5


def test_negative_h_c_in_the_python_api(tmp_path):
    import spacerl
    from spacerl.errors import SpaceRLError

    with pytest.raises(SpaceRLError, match="allow_negative_h_c"):
        spacerl.train("PointCircle", algo="pcpo", run_dir=tmp_path / "x", updates=1, batch_size=500, h_c=-1.0,
                      progress=False)


def test_cut_progress_file_says_which_rows_are_missing(done_run, tmp_path, capsys):
    d = tmp_path / "copy"
    shutil.copytree(done_run, d)
    rc, _, err = run(capsys, "train", "--resume", d, "--updates", "4", "--no-progress")
    assert rc == 0, err
    text = (d / "progress.csv").read_text().splitlines()
    (d / "progress.csv").write_text("\n".join(text[:2]) + "\n")  # header and update 1
    rc, _, err = run(capsys, "train", "--resume", d, "--updates", "5", "--no-progress")
    line = one_error(rc, err)
    assert "updates 2–4" in line and "checkpoint is at update 4" in line and "--config" in line, line
