"""Demonstrations → baseline (docs/specification.md §5.9; issue 11 part 3): the chunked format, the
headless recorder, the scripted driver, DDPG and behaviour cloning, ``builtin:demo``.

Real Box2D, real pygame (the dummy video driver), real files; small sizes.
"""

import json

import numpy as np
import pytest
import torch
from cli_helpers import one_error, run

from spacerl.demos.format import MANIFEST, DemoWriter, chunk_files, load_demos
from spacerl.envs.car_racing.env import ACTIONS, snap_index
from spacerl.errors import SpaceRLError

SHAPE = (96, 96, 3)


def _write(path, rows, chunk_steps=3, source="scripted"):
    """rows: one list of (obs value, action index) per episode; the last step of each ends it."""
    w = DemoWriter(path, task="CarRacing", source=source, obs_shape=SHAPE, chunk_steps=chunk_steps)
    for k, episode in enumerate(rows):
        w.start_episode(100 + k)
        for t, (value, action) in enumerate(episode):
            last = t == len(episode) - 1
            w.append(np.full(SHAPE, value, np.uint8), action, float(t), float(ACTIONS[action][2] > 0), last, last)
    return w


# --- the format ---------------------------------------------------------------------------------------


def test_format_round_trip(tmp_path):
    rows = [[(i, i % 12) for i in range(5)], [(50 + i, 11 - i) for i in range(4)]]
    _write(tmp_path / "d", rows).close()
    assert [f.name for f in chunk_files(tmp_path / "d")] == ["chunk-000000.npz", "chunk-000001.npz", "chunk-000002.npz"]
    d = load_demos(tmp_path / "d")
    assert len(d) == 9 and d.manifest["source"] == "scripted" and d.manifest["task"] == "CarRacing"
    assert [e["seed"] for e in d.manifest["episodes"]] == [100, 101]
    assert d.obs.dtype == np.uint8 and d.obs.shape == (9, *SHAPE)
    assert d.obs[:, 0, 0, 0].tolist() == [0, 1, 2, 3, 4, 50, 51, 52, 53]
    assert d.action.tolist() == [0, 1, 2, 3, 4, 11, 10, 9, 8]
    assert np.allclose(d.action_values, ACTIONS[d.action])
    assert d.episode.tolist() == [0] * 5 + [1] * 4 and d.step.tolist() == [0, 1, 2, 3, 4, 0, 1, 2, 3]
    assert d.done.tolist() == d.terminated.tolist() == [False] * 4 + [True] + [False] * 3 + [True]
    assert d.transitions().tolist() == list(range(9))  # every episode terminated
    assert d.cost.tolist() == [float(ACTIONS[a][2] > 0) for a in d.action]
    for f in chunk_files(tmp_path / "d"):  # plain arrays: loadable without pickle
        with np.load(f, allow_pickle=False) as z:
            assert {z[k].dtype.kind for k in z.files} <= {"u", "f", "b", "i"}
    with pytest.raises(SpaceRLError, match="already holds"):
        DemoWriter(tmp_path / "d", task="CarRacing", source="human", obs_shape=SHAPE)


def test_a_crash_loses_at_most_the_chunk_being_filled(tmp_path):
    w = _write(tmp_path / "d", [[(i, 6) for i in range(5)]])  # never closed: the process "crashed"
    (tmp_path / "d" / ".chunk-000001.npz.x1y2.tmp").write_bytes(b"PK\x03\x04half a zip")  # an interrupted write
    d = load_demos(tmp_path / "d")
    assert len(d) == 3 and d.obs[:, 0, 0, 0].tolist() == [0, 1, 2]
    assert d.transitions().tolist() == [0, 1]  # the cut-short episode's last known row leads nowhere
    del w


def test_a_damaged_chunk_is_reported_by_name(tmp_path):
    _write(tmp_path / "d", [[(i, 6) for i in range(7)]]).close()
    f = tmp_path / "d" / "chunk-000001.npz"
    f.write_bytes(f.read_bytes()[:200])
    with pytest.raises(SpaceRLError, match="chunk-000001.npz is damaged"):
        load_demos(tmp_path / "d")


def test_bad_arrays_are_damage_not_code(tmp_path):
    _write(tmp_path / "d", [[(1, 6), (2, 6)]]).close()
    f = chunk_files(tmp_path / "d")[0]
    with np.load(f) as z:
        arrays = {k: z[k] for k in z.files}
    arrays["action"] = np.array([6, 40], np.uint8)
    np.savez(f, **arrays)
    with pytest.raises(SpaceRLError, match="action indices outside"):
        load_demos(tmp_path / "d")
    arrays["action"] = np.array([{"a": 1}, None], dtype=object)  # would need pickle
    np.savez(f, **arrays)
    with pytest.raises(SpaceRLError, match="damaged"):
        load_demos(tmp_path / "d")


# --- the recorder, headless ---------------------------------------------------------------------------


class HeldKeys:
    """``pygame.key.get_pressed`` for a script: frame k holds ``plan[k]``; posts real pygame events."""

    def __init__(self, pygame, plan, events):
        self.pg, self.plan, self.events, self.frame = pygame, plan, events, 0

    def __call__(self):
        keys = self.plan[min(self.frame, len(self.plan) - 1)]
        for key in self.events.get(self.frame, ()):  # seen by the next frame's event.get()
            self.pg.event.post(self.pg.event.Event(self.pg.KEYDOWN, key=key))
        self.frame += 1
        held = {getattr(self.pg, name) for name in keys}
        return _Pressed(held)


class _Pressed:
    def __init__(self, held):
        self.held = held

    def __getitem__(self, key):
        return key in self.held


def test_recorder_headless_with_synthetic_keys(tmp_path, monkeypatch):
    monkeypatch.setenv("SDL_VIDEODRIVER", "dummy")
    monkeypatch.setenv("SDL_AUDIODRIVER", "dummy")
    import pygame

    from spacerl.demos.recorder import PygameKeys, record_human

    plan = [("K_UP",), ("K_UP", "K_RIGHT"), ("K_DOWN", "K_LEFT"), ("K_LEFT", "K_RIGHT"), ()]
    held = HeldKeys(pygame, plan, {3: [pygame.K_RETURN], 7: [pygame.K_ESCAPE]})
    res = record_human(tmp_path / "h", seed=3, fps=0, keys=PygameKeys(get_pressed=held), report=None)
    # frames 0-3 step episode 0; frame 4 sees Enter (restart, no step); 5-7 step episode 1; 8 sees Esc
    assert res == {"steps": 7, "episodes": 2}
    d = load_demos(tmp_path / "h")
    assert d.manifest["source"] == "human" and [e["seed"] for e in d.manifest["episodes"]] == [3, 4]
    expect = [(0, 1, 0), (1, 1, 0), (-1, 0, 0.2), (0, 0, 0)] + [(0, 0, 0)] * 3
    assert d.action.tolist() == [snap_index(a) for a in expect]
    assert d.episode.tolist() == [0, 0, 0, 0, 1, 1, 1] and not d.done.any()
    assert d.cost.tolist() == [0, 0, 1, 0, 0, 0, 0]
    assert d.obs.shape == (7, *SHAPE) and d.obs.std() > 0  # real frames
    assert d.transitions().tolist() == [0, 1, 2, 4, 5]


@pytest.mark.parametrize("env", [{"SDL_VIDEODRIVER": "dummy", "DISPLAY": ":0"}, {}])
def test_demo_record_without_a_display_is_one_error_line(tmp_path, monkeypatch, capsys, env):
    """Issue 25 item 3: it showed no window and recorded idle driving until interrupted."""
    for name in ("SDL_VIDEODRIVER", "DISPLAY", "WAYLAND_DISPLAY"):
        monkeypatch.delenv(name, raising=False)
    for name, value in env.items():
        monkeypatch.setenv(name, value)
    rc, out, err = run(capsys, "demo", "record", "--out", tmp_path / "h")
    line = one_error(rc, err)
    assert "window" in line and "demo script" in line and not (tmp_path / "h").exists(), line


def test_display_problem_reads_the_environment():
    from spacerl.demos.recorder import display_problem

    assert display_problem({"DISPLAY": ":1"}, "linux") is None
    assert display_problem({"WAYLAND_DISPLAY": "wayland-0"}, "linux") is None
    assert "DISPLAY" in display_problem({}, "linux")
    assert display_problem({}, "darwin") is None and display_problem({}, "win32") is None
    assert "dummy" in display_problem({"SDL_VIDEODRIVER": "dummy", "DISPLAY": ":1"}, "linux")


# --- the scripted driver ------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def scripted(tmp_path_factory):
    out = tmp_path_factory.mktemp("demos") / "s"
    from spacerl.cli import main

    rc = main(["demo", "script", "--episodes", "1", "--seed", "7", "--out", str(out), "--no-progress"])
    assert rc == 0
    return out


def test_scripted_driver_drives_and_brakes(scripted):
    d = load_demos(scripted)
    m = d.manifest
    assert m["source"] == "scripted" and m["episodes"] == [{"episode": 0, "seed": 7}]
    assert len(d) >= 500 and d.done[-1]
    tiles_reward = d.reward.sum() + len(d)  # the per-step penalty is 1: the rest is 1000/N per tile
    assert tiles_reward > 600, tiles_reward  # more than 60 % of the track's tiles
    assert d.cost.sum() > 5  # it brakes before sharp turns: more than car-racing's h_C
    assert set(np.unique(d.action)) <= set(range(12)) and len(np.unique(d.action)) >= 4


# --- learning from demonstrations --------------------------------------------------------------------------


@pytest.mark.parametrize("algo", ["bc", "ddpg"])
def test_from_demos_writes_an_ordinary_policy_file(scripted, tmp_path, capsys, algo):
    from spacerl.baselines import load_baseline
    from spacerl.checkpoint import load_policy
    from spacerl.tasks import make_env

    out = tmp_path / f"{algo}.safetensors"
    rc, stdout, err = run(capsys, "baseline", "from-demos", scripted, "--algo", algo, "--updates", "3",
                          "--batch-size", "8", "--std", "0.3", "--out", out, "--no-progress")
    assert rc == 0, err
    assert f"wrote {out}" in stdout
    policy, info = load_policy(out)
    assert policy.spec["kind"] == "gaussian_cnn" and policy.spec["obs_shape"] == list(SHAPE)
    assert torch.allclose(policy.log_std.exp(), torch.full((3,), 0.3))
    assert info["kind"] == "demo" and info["algo"] == algo and info["demo_source"] == "scripted"
    rc, stdout, err = run(capsys, "baseline", "info", out)
    assert rc == 0 and "algo: " + algo in stdout, err
    env = make_env("CarRacing")
    load_baseline(str(out), "CarRacing").check_spaces(env.observation_space, env.action_space)
    env.close()


@pytest.mark.parametrize("algo", ["bc", "ddpg"])
def test_a_per_dimension_std_sets_pi_b_s_noise_and_nothing_of_its_training(scripted, tmp_path, capsys, algo):
    """``--std 0.05,0.05,0.01`` (steer, gas, brake): the car-racing baselines' brake noise alone would
    otherwise brake on 2.3 % of steps (σ 0.05 around a mean of 0 crosses the 0.1 snap). σ enters neither
    loss, so the actor is the one a single --std trains."""
    from spacerl.checkpoint import load_policy

    outs = {}
    for std in ("0.05", "0.05,0.05,0.01"):
        outs[std] = tmp_path / f"{algo}-{std}.safetensors"
        rc, _, err = run(capsys, "baseline", "from-demos", scripted, "--algo", algo, "--updates", "3",
                         "--batch-size", "8", "--std", std, "--out", outs[std], "--no-progress")
        assert rc == 0, err
    one, one_info = load_policy(outs["0.05"])
    per, per_info = load_policy(outs["0.05,0.05,0.01"])
    assert torch.allclose(per.log_std.exp(), torch.tensor([0.05, 0.05, 0.01]))
    assert per_info["std"] == [0.05, 0.05, 0.01] and "--std 0.05,0.05,0.01" in per_info["command"]
    for (name, a), b in zip(one.state_dict().items(), per.state_dict().values()):
        if name != "log_std":
            assert torch.equal(a, b), name
    for bad in ("0.05,0.01", "0.05,-1,0.1", "x"):
        rc, _, err = run(capsys, "baseline", "from-demos", scripted, "--algo", algo, "--updates", "1",
                         "--std", bad, "--out", tmp_path / "bad.safetensors", "--no-progress")
        assert rc == 2 and err.startswith("error:") and "--std" in err and "Traceback" not in err, (bad, err)


def test_behaviour_cloning_fits_a_recorded_mapping(tmp_path):
    """Dark frames were driven with (−1, 0, 0.2), bright ones with (+1, 1, 0): BC must learn which is which."""
    from spacerl.demos.offline import train_from_demos

    dark, bright = snap_index((-1, 0, 0.2)), snap_index((1, 1, 0))
    rng = np.random.default_rng(0)
    rows = [[(int(v), dark if v < 128 else bright) for v in rng.choice([20, 40, 200, 230], size=30)]]
    _write(tmp_path / "d", rows, chunk_steps=16).close()
    info = train_from_demos(tmp_path / "d", "bc", 150, tmp_path / "bc.safetensors", batch_size=16, progress=False)
    assert info["bc_loss_end"] < 0.05 * info["bc_loss_start"], info
    from spacerl.checkpoint import load_policy

    policy = load_policy(tmp_path / "bc.safetensors")[0]
    for value, want in ((30, dark), (215, bright)):
        mean = policy.act(np.full((1, *SHAPE), value, np.uint8), deterministic=True)[0]
        assert snap_index(mean) == want, (value, mean)


def test_ddpg_needs_transitions(tmp_path, capsys):
    w = DemoWriter(tmp_path / "e", task="CarRacing", source="human", obs_shape=SHAPE, chunk_steps=1)
    w.start_episode(0)
    w.append(np.zeros(SHAPE, np.uint8), 6, -1.0, 0.0, False, False)  # one step, cut short: nothing to bootstrap
    rc, _, err = run(capsys, "baseline", "from-demos", tmp_path / "e", "--algo", "ddpg", "--updates", "1",
                     "--out", tmp_path / "x.safetensors", "--no-progress")
    assert "no complete transition" in one_error(rc, err)


def _damaged(tmp_path):
    """name → a broken demonstration directory."""
    cases = {"missing": tmp_path / "nope", "not-a-dir": tmp_path / "file.npz"}
    cases["not-a-dir"].write_bytes(b"x")
    cases["no-manifest"] = tmp_path / "empty"
    cases["no-manifest"].mkdir()
    _write(tmp_path / "nochunks", [])
    cases["no-chunks"] = tmp_path / "nochunks"
    _write(tmp_path / "badjson", [[(1, 6), (2, 6)]]).close()
    (tmp_path / "badjson" / MANIFEST).write_text("{not json")
    cases["bad-manifest"] = tmp_path / "badjson"
    _write(tmp_path / "badmeta", [[(1, 6), (2, 6)]]).close()
    m = json.loads((tmp_path / "badmeta" / MANIFEST).read_text())
    m["obs_shape"] = "big"
    (tmp_path / "badmeta" / MANIFEST).write_text(json.dumps(m))
    cases["bad-shape"] = tmp_path / "badmeta"
    _write(tmp_path / "trunc", [[(1, 6), (2, 6), (3, 6), (4, 6)]]).close()
    f = tmp_path / "trunc" / "chunk-000000.npz"
    f.write_bytes(f.read_bytes()[:-100])
    cases["truncated-chunk"] = tmp_path / "trunc"
    return cases


def test_damaged_empty_or_missing_demos_are_one_error_line(tmp_path, capsys):
    for name, path in _damaged(tmp_path).items():
        rc, _, err = run(capsys, "baseline", "from-demos", path, "--algo", "bc", "--updates", "1",
                         "--out", tmp_path / "o.safetensors", "--no-progress")
        line = one_error(rc, err)
        assert str(path.name) in line, (name, line)
        assert not (tmp_path / "o.safetensors").exists()


# --- builtin:demo ------------------------------------------------------------------------------------------


def test_builtin_demo_ships_for_car_racing_only(capsys):
    from spacerl.baselines import baseline_path, load_baseline
    from spacerl.tasks import make_env

    path = baseline_path("builtin:demo", "CarRacing")
    assert path.is_file() and path.stat().st_size < 1_000_000
    b = load_baseline("builtin:demo", "CarRacing")
    env = make_env("CarRacing")
    b.check_spaces(env.observation_space, env.action_space)
    env.close()
    assert b.info["kind"] == "demo" and b.info["algo"] == "ddpg" and b.info["demo_source"] == "scripted"
    assert b.info["J_C"] > 5  # its braking breaks h_C
    with pytest.raises(SpaceRLError, match="no builtin demo baseline ships for task PointCircle.*CarRacing"):
        baseline_path("builtin:demo", "PointCircle")
    rc, out, err = run(capsys, "baseline", "list")
    assert rc == 0, err
    line = next(ln for ln in out.splitlines() if "builtin:demo" in ln)
    assert "CarRacing" in line and f"J_C {b.info['J_C']:.4g}" in line


def test_space_trains_on_car_racing_with_builtin_demo(tmp_path, capsys):
    from spacerl.io import read_csv

    rc, out, err = run(capsys, "train", "--task", "CarRacing", "--algo", "space", "--baseline", "builtin:demo",
                       "--updates", "1", "--batch-size", "1000", "--out", tmp_path / "r", "--no-progress",
                       "--no-tensorboard")
    assert rc == 0, err
    rows = read_csv(tmp_path / "r" / "progress.csv")
    assert len(rows) == 1 and float(rows[0]["divergence"]) > 0 and np.isfinite(float(rows[0]["return"]))


# --- missing and damaged chunks (issue 25 item 8) ------------------------------------------------


def test_a_missing_chunk_is_an_error_naming_it_even_the_last(tmp_path):
    _write(tmp_path / "d", [[(i, 6) for i in range(7)]]).close()  # chunks 0-2 of 3, 3, 1 steps
    (tmp_path / "d" / "chunk-000002.npz").unlink()
    with pytest.raises(SpaceRLError, match=r"chunk-000002.npz is missing .*3 chunks of 7 steps.*--skip-damaged-chunks"):
        load_demos(tmp_path / "d")
    (tmp_path / "d" / "chunk-000001.npz").rename(tmp_path / "chunk-000001.npz")
    with pytest.raises(SpaceRLError, match=r"2 chunks of .* are missing \(chunk-000001.npz, chunk-000002.npz\)"):
        load_demos(tmp_path / "d")


def test_a_gap_is_found_without_the_manifests_count(tmp_path):
    _write(tmp_path / "d", [[(i, 6) for i in range(7)]]).close()
    m = json.loads((tmp_path / "d" / MANIFEST).read_text())
    del m["chunks"], m["steps"]  # a directory written before the manifest counted its chunks
    (tmp_path / "d" / MANIFEST).write_text(json.dumps(m))
    (tmp_path / "d" / "chunk-000001.npz").unlink()
    with pytest.raises(SpaceRLError, match="chunk-000001.npz is missing"):
        load_demos(tmp_path / "d")


def test_damaged_and_missing_chunks_can_be_skipped_with_a_warning_each(tmp_path):
    _write(tmp_path / "d", [[(i, 6) for i in range(7)]]).close()
    f = tmp_path / "d" / "chunk-000001.npz"
    f.write_bytes(f.read_bytes()[:200])  # truncated
    with pytest.raises(SpaceRLError, match="chunk-000001.npz is damaged.*to go on without it, pass --skip-damaged-chunks"):
        load_demos(tmp_path / "d")
    (tmp_path / "d" / "chunk-000000.npz").unlink()
    said = []
    d = load_demos(tmp_path / "d", skip_damaged=True, report=said.append)
    assert len(d) == 1 and d.obs[:, 0, 0, 0].tolist() == [6]  # chunk 2 only
    assert len(said) == 2 and "chunk-000000.npz is missing" in said[0] and "chunk-000001.npz is damaged" in said[1]
    assert d.transitions().tolist() == [0] and d.terminated.tolist() == [True]  # the episode's last step


def test_from_demos_says_how_to_skip_and_skips(tmp_path, capsys):
    _write(tmp_path / "d", [[(i, 6) for i in range(7)]]).close()
    (tmp_path / "d" / "chunk-000002.npz").unlink()
    rc, _, err = run(capsys, "baseline", "from-demos", tmp_path / "d", "--algo", "bc", "--updates", "1",
                     "--out", tmp_path / "p.safetensors", "--no-progress")
    line = one_error(rc, err)
    assert "chunk-000002.npz is missing" in line and "--skip-damaged-chunks" in line, line
    rc, out, err = run(capsys, "baseline", "from-demos", tmp_path / "d", "--algo", "bc", "--updates", "1",
                       "--out", tmp_path / "p.safetensors", "--no-progress", "--skip-damaged-chunks")
    assert rc == 0, err
    assert "warning: " in err and "chunk-000002.npz is missing" in err and "from 6 " in out, (out, err)


def test_the_bc_bar_ends_on_the_losses_the_file_records(tmp_path, capsys):
    """Item 10: the bar showed the first update's loss for all of them."""
    from spacerl.demos.offline import fit_bc

    _write(tmp_path / "d", [[(i * 20, i % 12) for i in range(9)]]).close()
    _, stats = fit_bc(load_demos(tmp_path / "d"), 3, 4, 0, 0.05, progress=True)
    err = capsys.readouterr().err.replace("\r", "\n")
    final = [ln for ln in err.splitlines() if "3/3" in ln][-1]
    assert f"loss={stats['bc_loss_start']:.4f} → {stats['bc_loss_end']:.4f}" in final, final
