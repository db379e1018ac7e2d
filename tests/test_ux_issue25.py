"""Issue 25 item 10 and friends: the smaller things a new user met in the second hour."""

from tests.cli_helpers import SMALL, run


def test_one_episode_is_singular(capsys, tmp_path):
    rc, _, err = run(capsys, "train", "--task", "PointCircle", "--algo", "trpo", "--updates", "1", *SMALL,
                     "--out", tmp_path / "run")
    assert rc == 0, err
    rc, out, err = run(capsys, "eval", tmp_path / "run", "--episodes", "1")
    assert rc == 0, err
    assert ", 1 episode:" in out and "1 episodes" not in out, out
