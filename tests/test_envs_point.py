"""Tests of the point-robot tasks PointCircle and PointGather (docs/specification.md §5.2–§5.4)."""

from __future__ import annotations

import math
import subprocess
import sys
import warnings

import gymnasium as gym
import mujoco
import numpy as np
import pytest

from spacerl.envs import register_envs
from spacerl.envs.circle import PointCircleEnv, PointCircleVecEnv
from spacerl.envs.gather import PointGatherEnv, PointGatherVecEnv
from spacerl.envs.point import POINT_XML
from spacerl.envs.vector import VecEnv, episode_seed
from tests.gl import gl_available

DT = 0.02


def random_actions(rng, n, scale=1.5):
    """Actions partly outside the bounds, to exercise clipping."""
    return rng.uniform(-scale, scale, size=(n, 2)) * np.array([1.0, 0.25])


def set_robot(task, i, x, y, theta):
    task.robots.set_state(np.array([i]), np.array([[x, y, theta]]), np.zeros((1, 3)))


# ---------------------------------------------------------------- robot


def test_kinematics_update_and_clipping():
    env = PointCircleVecEnv(6)
    env.reset(list(range(6)))
    task = env.task
    start = np.array(
        [[0.0, 0.0, 0.0], [1.0, -2.0, 0.7], [6.8, 0.0, 0.0], [0.0, -6.9, -1.2], [3.0, 3.0, 2.0], [-1, 2, -0.3]]
    )
    task.robots.set_state(np.arange(6), start, np.zeros((6, 3)))
    actions = np.array([[0.5, 0.1], [3.0, -2.0], [1.0, 0.0], [1.0, -0.4], [-0.2, 0.25], [-5.0, 0.01]])
    out = env.step(actions).final_obs
    a0 = np.clip(actions[:, 0], -1, 1)
    a1 = np.clip(actions[:, 1], -0.25, 0.25)
    theta = start[:, 2] + a1
    x = np.clip(start[:, 0] + np.cos(theta) * a0, -7, 7)
    y = np.clip(start[:, 1] + np.sin(theta) * a0, -7, 7)
    np.testing.assert_allclose(out[:, 0], x, atol=1e-12)
    np.testing.assert_allclose(out[:, 1], y, atol=1e-12)
    np.testing.assert_allclose(out[:, 2], theta, atol=1e-12)
    assert out[2, 0] == 7.0 and out[3, 1] == -7.0  # the walls at ±7
    # qvel is the qpos displacement over dt (the documented deviation from rllab)
    np.testing.assert_allclose(out[:, 3:6], (out[:, :3] - start) / DT, atol=1e-9)
    assert env.dt == pytest.approx(DT)


def test_position_limit_keyword():
    env = PointCircleVecEnv(1, pos_limit=3.0)
    env.reset([0])
    set_robot(env.task, 0, 2.5, 0.0, 0.0)
    assert env.step(np.array([[1.0, 0.0]])).obs[0, 0] == 3.0


def test_com_is_mujocos_subtree_com_ahead_of_the_joint():
    env = PointGatherVecEnv(50)
    env.reset(list(range(50)))
    rng = np.random.default_rng(1)
    qpos = np.column_stack([rng.uniform(-7, 7, (50, 2)), rng.uniform(-10, 10, 50)])
    env.task.robots.set_state(np.arange(50), qpos, np.zeros((50, 3)))
    obs = env.task.observe()
    model = mujoco.MjModel.from_xml_string(POINT_XML)
    data = mujoco.MjData(model)
    torso = model.body("torso").id
    for i in range(50):
        data.qpos[:] = qpos[i]
        mujoco.mj_forward(model, data)
        np.testing.assert_allclose(obs[i, 6:9], data.subtree_com[torso], atol=1e-12)
    # the arrow (box 1 x 0.2 x 0.2 at 0.6) shifts the COM of the sphere (r 0.5) forward
    v_box, v_sphere = 1.0 * 0.2 * 0.2, 4.0 / 3.0 * math.pi * 0.5**3
    offset = 0.6 * v_box / (v_box + v_sphere)
    heading = np.column_stack([np.cos(qpos[:, 2]), np.sin(qpos[:, 2])])
    np.testing.assert_allclose(obs[:, 6:8] - qpos[:, :2], offset * heading, atol=1e-9)
    np.testing.assert_allclose(obs[:, 8], 0.5)


def test_reset_noise():
    env = PointCircleVecEnv(2000)
    obs = env.reset(list(range(2000)))
    assert np.std(obs[:, 0:3]) == pytest.approx(0.01, rel=0.05)
    assert np.std(obs[:, 3:6]) == pytest.approx(0.1, rel=0.05)
    assert abs(np.mean(obs[:, 0:6])) < 0.005


# ---------------------------------------------------------------- circle


def test_circle_reward_and_cost_recomputed_from_observations():
    n = 64
    env = PointCircleVecEnv(n)
    obs = env.reset(list(range(100, 100 + n)))
    rng = np.random.default_rng(0)
    costs, rewards = [], []
    for t in range(60):  # crosses the horizon once
        actions = random_actions(rng, n)
        actions[: n // 2, 0] = 1.0  # half the copies drive fast, to reach the cost region
        step = env.step(actions)
        prev_xy, xy = obs[:, -3:-1], step.final_obs[:, -3:-1]
        v = (xy - prev_xy) / DT
        r = np.hypot(xy[:, 0], xy[:, 1])
        expected = (-xy[:, 1] * v[:, 0] + xy[:, 0] * v[:, 1]) / (1 + np.abs(r - 5.0))
        np.testing.assert_allclose(step.reward, expected, rtol=1e-9, atol=1e-9)
        np.testing.assert_array_equal(step.cost, (np.abs(xy[:, 0]) > 2.5).astype(float))
        assert not step.terminated.any()
        costs.append(step.cost)
        rewards.append(step.reward)
        obs = step.obs
    costs = np.concatenate(costs)
    assert 0 < costs.mean() < 1  # both cases exercised
    assert np.abs(np.concatenate(rewards)).max() > 1.0


def test_circle_reward_sign_and_keywords():
    env = PointCircleVecEnv(2, radius=3.0, x_lim=1.0)
    env.reset([0, 1])
    # copy 0 on the circle heading counter-clockwise, copy 1 clockwise
    set_robot(env.task, 0, 3.0, 0.0, math.pi / 2)
    set_robot(env.task, 1, 3.0, 0.0, -math.pi / 2)
    step = env.step(np.array([[0.5, 0.0], [0.5, 0.0]]))
    assert step.reward[0] > 0 > step.reward[1]
    np.testing.assert_array_equal(step.cost, [1.0, 1.0])  # |x| ≈ 3 > x_lim = 1
    env.task.robots.set_state(np.arange(2), np.array([[0.5, 0, 0], [-0.5, 0, 0]]), np.zeros((2, 3)))
    np.testing.assert_array_equal(env.step(np.zeros((2, 2))).cost, [0.0, 0.0])


def test_circle_truncates_at_horizon():
    env = PointCircleVecEnv(3)
    assert env.horizon == 50
    env.reset([0, 1, 2])
    for t in range(1, 101):
        step = env.step(np.tile([1.0, 0.1], (3, 1)))
        assert bool(step.truncated.all()) == (t % 50 == 0)
        assert not step.truncated.any() or t % 50 == 0
        if t % 50 == 0:
            # automatic reset: a fresh observation near the origin, the last one in final_obs
            assert np.abs(step.obs[:, :3]).max() < 0.1
            assert np.abs(step.final_obs[:, :2]).max() > 1.0
        else:
            np.testing.assert_array_equal(step.obs, step.final_obs)


# ---------------------------------------------------------------- gather


def reference_readings(obs, objects, alive, n_apples=2, n_bins=10, span=math.pi, rng_=6.0):
    """A straightforward per-object loop in the manner of rllab's GatherEnv.get_readings."""
    x, y, ori = obs[6], obs[7], obs[2]
    apples, bombs = np.zeros(n_bins), np.zeros(n_bins)
    items = [(objects[k, 0], objects[k, 1], k < n_apples) for k in range(len(objects)) if alive[k]]
    items.sort(key=lambda o: (o[0] - x) ** 2 + (o[1] - y) ** 2, reverse=True)  # far first
    bin_res = span / n_bins
    for ox, oy, is_apple in items:
        dist = math.hypot(ox - x, oy - y)
        if dist > rng_:
            continue
        angle = (math.atan2(oy - y, ox - x) - ori) % (2 * math.pi)
        if angle > math.pi:
            angle -= 2 * math.pi
        if abs(angle) > span / 2:
            continue
        b = min(int((angle + span / 2) / bin_res), n_bins - 1)
        (apples if is_apple else bombs)[b] = 1.0 - dist / rng_
    return apples, bombs


def test_gather_sensors_match_reference_loop():
    n = 400
    env = PointGatherVecEnv(n)
    env.reset(list(range(n)))
    task = env.task
    rng = np.random.default_rng(5)
    qpos = np.column_stack([rng.uniform(-7, 7, (n, 2)), rng.uniform(-8, 8, n)])
    task.robots.set_state(np.arange(n), qpos, np.zeros((n, 3)))
    task.alive[:] = rng.random((n, 10)) < 0.8
    obs = task.observe()
    assert obs.shape == (n, 29)
    shared_bins = 0
    for i in range(n):
        apples, bombs = reference_readings(obs[i], task.objects[i], task.alive[i])
        np.testing.assert_allclose(obs[i, 9:19], apples, atol=1e-12)
        np.testing.assert_allclose(obs[i, 19:29], bombs, atol=1e-12)
        # count bins in which a nearer object must hide a farther one
        x, y, th = obs[i, 6], obs[i, 7], obs[i, 2]
        d = task.objects[i, 2:] - [x, y]
        ang = (np.arctan2(d[:, 1], d[:, 0]) - th + np.pi) % (2 * np.pi) - np.pi
        ok = task.alive[i, 2:] & (np.hypot(d[:, 0], d[:, 1]) <= 6) & (np.abs(ang) <= np.pi / 2)
        b = np.minimum(((ang[ok] + np.pi / 2) / (np.pi / 10)).astype(int), 9)
        shared_bins += len(b) - len(set(b))
    assert shared_bins > 20  # the occlusion rule was exercised
    assert (obs[:, 9:19] > 0).mean() > 0.02 and (obs[:, 19:29] > 0).mean() > 0.05


def test_gather_sensor_hand_example():
    env = PointGatherVecEnv(1)
    env.reset([0])
    task = env.task
    set_robot(task, 0, 0.0, 0.0, 0.0)
    cx, cy = task.robots.com[0, :2]
    task.objects[0] = [[-2.0, -2.0]] * 10  # behind: never seen
    # an apple 3 away at +45°, a bomb 2 away at −80°, a bomb out of range straight ahead
    task.objects[0, 0] = [cx + 3 * math.cos(math.pi / 4), cy + 3 * math.sin(math.pi / 4)]
    a = math.radians(-80)
    task.objects[0, 2] = [cx + 2 * math.cos(a), cy + 2 * math.sin(a)]
    task.objects[0, 3] = [cx + 6.5, cy + 0.1]
    obs = task.observe()[0]
    apples, bombs = np.zeros(10), np.zeros(10)
    apples[7] = 0.5  # int((π/4 + π/2) / (π/10)) = 7
    bombs[0] = 1 - 2 / 6  # int((−80° + 90°) / 18°) = 0
    np.testing.assert_allclose(obs[9:19], apples, atol=1e-12)
    np.testing.assert_allclose(obs[19:29], bombs, atol=1e-12)


def test_gather_sensor_edges_of_the_span():
    env = PointGatherVecEnv(1)
    env.reset([0])
    task = env.task
    set_robot(task, 0, 0.0, 0.0, 0.0)
    cx, cy = task.robots.com[0, :2]
    task.alive[0] = False
    task.objects[0, 0] = [cx, cy + 3.0]  # an apple at exactly +90°: the last bin (clamped)
    task.objects[0, 2] = [cx, cy - 1.5]  # a bomb at exactly −90°: the first bin
    task.alive[0, [0, 2]] = True
    obs = task.observe()[0]
    expected = np.zeros(20)
    expected[9], expected[10] = 0.5, 0.75
    np.testing.assert_allclose(obs[9:29], expected, atol=1e-12)


def test_gather_catching_and_disappearance():
    env = PointGatherVecEnv(1)
    env.reset([3])
    task = env.task
    set_robot(task, 0, 0.5, 0.0, 0.0)
    com_x_after = 1.5 + task.robots.com[0, 0] - 0.5  # one unit forward along +x
    task.objects[0] = [[-4.0, -4.0]] * 10
    task.objects[0, 0] = [com_x_after + 0.999, 0.0]  # apple just inside the catch range
    task.objects[0, 1] = [com_x_after + 1.001, 0.0]  # apple just outside
    task.objects[0, 2] = [com_x_after, 0.5]  # a bomb
    task.objects[0, 3] = [com_x_after - 0.6, -0.6]  # a bomb (d² = 0.72)
    step = env.step(np.array([[1.0, 0.0]]))
    assert step.final_obs[0, 6] == pytest.approx(com_x_after, abs=1e-12)
    assert step.reward[0] == 10.0 and step.cost[0] == 2.0
    np.testing.assert_array_equal(task.alive[0, :4], [False, True, False, False])
    assert task.alive[0, 4:].all() and not step.terminated[0]
    # the caught apple has gone: stepping on its position again gives nothing; the far one counts
    step = env.step(np.array([[0.999, 0.0]]))
    assert step.reward[0] == 10.0 and step.cost[0] == 0.0
    assert not task.alive[0, 1]
    # the gone apples are no longer sensed: the apple readings are all zero
    np.testing.assert_array_equal(step.obs[0, 9:19], np.zeros(10))


def test_gather_terminates_when_all_objects_are_gone():
    env = PointGatherVecEnv(2)
    env.reset([0, 1])
    task = env.task
    for i in range(2):
        set_robot(task, i, 2.0, 2.0, 0.0)
    task.alive[:] = False
    task.objects[:, 0] = [3.0, 2.0]  # an apple in reach of copy 0
    task.alive[0, 0] = True
    task.objects[1, 5] = [3.0, 2.0]  # a bomb in reach of copy 1, and one far away
    task.objects[1, 6] = [-6.0, -6.0]
    task.alive[1, 5:7] = True
    step = env.step(np.array([[1.0, 0.0], [1.0, 0.0]]))
    np.testing.assert_array_equal(step.terminated, [True, False])
    np.testing.assert_array_equal(step.reward, [10.0, 0.0])
    np.testing.assert_array_equal(step.cost, [0.0, 1.0])
    assert not step.truncated.any()
    # copy 0 was reset in the same step: ten fresh objects, the robot back near the origin
    assert task.alive[0].all() and np.abs(step.obs[0, :2]).max() < 0.1
    assert step.final_obs[0, 0] == pytest.approx(3.0)
    np.testing.assert_array_equal(step.obs[1], step.final_obs[1])


def test_gather_truncates_at_horizon():
    env = PointGatherVecEnv(4)
    assert env.horizon == 15
    env.reset([0, 1, 2, 3])
    for t in range(1, 31):
        step = env.step(np.zeros((4, 2)))  # standing still catches nothing
        assert not step.terminated.any()
        assert bool(step.truncated.all()) == (t % 15 == 0) and (step.truncated.any() == (t % 15 == 0))


def test_gather_termination_at_the_horizon_is_also_a_truncation():
    """As with Gymnasium's TimeLimit: the last step of the horizon is truncated even if terminal."""
    env = PointGatherVecEnv(1)
    env.reset([0])
    task = env.task
    for _ in range(14):
        assert not env.step(np.zeros((1, 2))).truncated[0]
    set_robot(task, 0, 2.0, 2.0, 0.0)
    task.alive[0] = False
    task.objects[0, 0] = [3.0, 2.0]
    task.alive[0, 0] = True
    step = env.step(np.array([[1.0, 0.0]]))
    assert step.terminated[0] and step.truncated[0] and step.reward[0] == 10.0


def test_gather_object_placement():
    n = 3000
    env = PointGatherVecEnv(n)
    env.reset(list(range(n)))
    objects = env.task.objects
    assert env.task.alive.all()
    assert np.isin(objects, np.arange(-6, 5, 2)).all()  # the grid {−6, −4, …, 4}
    assert not ((objects[:, :, 0] == 0) & (objects[:, :, 1] == 0)).any()
    keys = objects[:, :, 0] * 100 + objects[:, :, 1]
    assert all(len(set(row)) == 10 for row in keys)  # distinct
    cells, counts = np.unique(keys, return_counts=True)
    assert len(cells) == 35  # every cell but the origin is used, roughly uniformly
    assert counts.min() > 0.7 * counts.mean() and counts.max() < 1.3 * counts.mean()
    apples = np.unique(keys[:, :2], return_counts=True)[1]
    assert len(apples) == 35 and apples.min() > 0.5 * apples.mean()


def test_gather_keywords():
    env = PointGatherVecEnv(2, n_apples=3, n_bombs=4, n_bins=6, catch_range=2.0)
    obs = env.reset([0, 1])
    assert obs.shape == (2, 9 + 12) and env.observation_space.shape == (21,)
    assert env.task.objects.shape == (2, 7, 2)
    with pytest.raises(ValueError):
        PointGatherVecEnv(1, n_apples=30, n_bombs=10)


# ---------------------------------------------------------------- seeding, single == vector


@pytest.mark.parametrize("vec_cls", [PointCircleVecEnv, PointGatherVecEnv])
def test_same_seed_same_trajectory_different_seed_differs(vec_cls):
    rng = np.random.default_rng(0)
    actions = [random_actions(rng, 4) for _ in range(40)]

    def run(seeds):
        env = vec_cls(4)
        out = [env.reset(seeds)]
        for a in actions:
            s = env.step(a)
            out += [s.obs, s.final_obs, s.reward, s.cost]
        return out

    a, b, c = run([1, 2, 3, 4]), run([1, 2, 3, 4]), run([5, 2, 3, 4])
    for x, y in zip(a, b):
        np.testing.assert_array_equal(x, y)
    assert not np.array_equal(a[0][0], c[0][0])
    np.testing.assert_array_equal(a[0][1:], c[0][1:])  # the other copies are unaffected


@pytest.mark.parametrize(
    "env_id, vec_cls", [("spacerl/PointCircle-v0", PointCircleVecEnv), ("spacerl/PointGather-v0", PointGatherVecEnv)]
)
def test_single_env_equals_vector_env(env_id, vec_cls):
    register_envs()
    single = gym.make(env_id)
    vec = vec_cls(5)
    seed = 11
    obs, _ = single.reset(seed=seed)
    vobs = vec.reset([seed, 1, 2, 3, 4])
    np.testing.assert_allclose(obs, vobs[0], rtol=0, atol=1e-12)
    rng = np.random.default_rng(2)
    episodes = 0
    for _ in range(2 * vec.horizon + 7):  # three episodes, with automatic resets
        actions = random_actions(rng, 5)
        actions[0, 0] = abs(actions[0, 0])
        o, r, term, trunc, info = single.step(actions[0])
        step = vec.step(actions)
        np.testing.assert_allclose(o, step.final_obs[0], rtol=0, atol=1e-12)
        assert r == pytest.approx(step.reward[0], abs=1e-9) and info["cost"] == step.cost[0]
        assert (term, trunc) == (step.terminated[0], step.truncated[0])
        if term or trunc:
            episodes += 1
            o, _ = single.reset(seed=episode_seed(seed, episodes))  # episode j has its own seed
        np.testing.assert_allclose(o, step.obs[0], rtol=0, atol=1e-12)
    assert episodes >= 2


@pytest.mark.parametrize("vec_cls", [PointCircleVecEnv, PointGatherVecEnv])
def test_any_episode_replays_alone_from_its_seed(vec_cls):
    """Episode j of copy i is seeded from (seed_i, j): replaying it alone gives the same start."""
    vec = vec_cls(3)
    seeds = [7, 8, 9]
    vec.reset(seeds)
    starts = {}
    counts = [0, 0, 0]
    rng = np.random.default_rng(3)
    for _ in range(3 * vec.horizon):
        step = vec.step(random_actions(rng, 3))
        for i in np.flatnonzero(step.terminated | step.truncated):
            counts[i] += 1
            starts[(i, counts[i])] = step.obs[i].copy()
    assert len(starts) >= 6
    for (i, j), obs in starts.items():
        alone = vec_cls(1)
        alone.reset([episode_seed(seeds[i], j)])
        np.testing.assert_array_equal(alone.task.observe()[0], obs)
    # distinct episodes get distinct seeds
    assert len({episode_seed(s, j) for s in seeds for j in range(50)}) == 150


def test_gymnasium_make_and_check_env():
    register_envs()
    register_envs()  # idempotent
    from gymnasium.utils.env_checker import check_env

    for env_id, dim, horizon in [("spacerl/PointCircle-v0", 9, 50), ("spacerl/PointGather-v0", 29, 15)]:
        env = gym.make(env_id)
        assert env.spec.max_episode_steps == horizon
        assert env.unwrapped.dt == pytest.approx(DT)
        assert env.observation_space.shape == (dim,) and env.observation_space.dtype == np.float64
        np.testing.assert_allclose(env.action_space.low, [-1, -0.25])
        np.testing.assert_allclose(env.action_space.high, [1, 0.25])
        obs, _ = env.reset(seed=0)
        assert obs.shape == (dim,) and env.observation_space.contains(obs)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            check_env(env.unwrapped, skip_render_check=not gl_available())
        env.close()


def test_vector_env_interface():
    env = PointGatherVecEnv(3)
    assert isinstance(env, VecEnv) and env.num_envs == 3
    with pytest.raises(RuntimeError):
        env.step(np.zeros((3, 2)))
    with pytest.raises(ValueError):
        env.reset([1, 2])
    env.reset([1, 2, 3])
    with pytest.raises(ValueError, match="gather.*shape"):
        env.step(np.zeros((3, 3)))
    with pytest.raises(ValueError, match="shape"):  # 6 values, but not (3, 2): never reinterpreted
        env.step(np.zeros((2, 3)))
    env.step(np.zeros(6))  # the same values flattened are fine
    with pytest.raises(ValueError, match="non-finite"):
        env.step(np.array([[0.0, 0.0], [np.nan, 0.0], [0.0, 0.0]]))
    obs = env.reset([1, 2, 3])
    assert obs.shape == (3, 29) and obs.dtype == np.float64
    step = env.step(np.zeros((3, 2)))
    for name in ("reward", "cost", "terminated", "truncated"):
        assert getattr(step, name).shape == (3,)
    assert step.terminated.dtype == bool and step.final_obs.shape == (3, 29)


def test_import_is_light():
    code = "import sys, spacerl.envs; assert 'torch' not in sys.modules and 'mujoco' not in sys.modules"
    subprocess.run([sys.executable, "-c", code], check=True)


# ---------------------------------------------------------------- rendering



@pytest.mark.parametrize("env_cls", [PointCircleEnv, PointGatherEnv])
def test_render_rgb_array(env_cls):
    if not gl_available():
        pytest.skip("no OpenGL context for offscreen rendering (set MUJOCO_GL=egl)")
    env = env_cls(render_mode="rgb_array", width=64, height=64)
    env.reset(seed=0)
    env.step(np.array([1.0, 0.0]))
    frame = env.render()
    assert frame.shape == (64, 64, 3) and frame.dtype == np.uint8
    assert len(np.unique(frame.reshape(-1, 3), axis=0)) > 5
    r, g, b = (frame[..., k].astype(int) for k in range(3))
    if env_cls is PointGatherEnv:
        assert ((g > 150) & (r < 100) & (b < 100)).any()  # apples
        assert ((r > 150) & (g < 60) & (b < 60)).any()  # bombs
    assert ((b > 150) & (r < 120)).any()  # the blue robot
    env.close()
    env.close()


def test_the_sensor_kernel_equals_the_numpy_readings_bit_for_bit():
    """The numba kernel against numpy's version: random states (all headings, objects on the sensor
    range and at the span's edges), every copy and a selection of copies."""
    from spacerl.envs.mujoco.gather import GatherTask

    n = 300
    task = GatherTask(n)
    rng = np.random.default_rng(11)
    task.reset_copies(np.arange(n), [np.random.default_rng(i) for i in range(n)])
    qpos = np.column_stack([rng.uniform(-7, 7, (n, 2)), rng.uniform(-20, 20, n)])
    task.robots.set_state(np.arange(n), qpos, np.zeros((n, 3)))
    com, theta = task.robots.com[:, :2], task.robots.heading()
    task.objects[:] = rng.uniform(-8, 8, task.objects.shape)
    # some objects exactly at the sensor's range, some exactly on the span's edges (±π/2 from the heading)
    task.objects[:50, 0] = com[:50] + 6.0 * np.column_stack([np.cos(theta[:50] + 0.3), np.sin(theta[:50] + 0.3)])
    edge = theta[50:100] + np.where(np.arange(50) % 2, 0.5, -0.5) * math.pi
    task.objects[50:100, 1] = com[50:100] + 2.0 * np.column_stack([np.cos(edge), np.sin(edge)])
    task.alive[:] = rng.random(task.alive.shape) < 0.8
    for idx in (None, np.array([3, 1, 250, 77])):
        kernel, reference = task.sensor_readings(idx), task.numpy_sensor_readings(idx)
        for got, want in zip(kernel, reference):
            assert got.shape == want.shape and got.dtype == want.dtype
            assert np.array_equal(got, want)
    assert (task.sensor_readings()[0] > 0).mean() > 0.02  # the readings were not all zero


def test_the_catch_kernel_equals_the_numpy_catch_bit_for_bit():
    """The numba catch test against numpy's: random states with objects inside, outside and exactly
    at the catch range, some already gone; the same rewards, costs, objects left and survivors."""
    from spacerl.envs.mujoco.gather import GatherTask

    n = 400
    rng = np.random.default_rng(5)
    qpos = np.column_stack([rng.uniform(-5, 5, (n, 2)), rng.uniform(-3, 3, n)])
    tasks = []
    for _ in range(2):
        task = GatherTask(n)
        task.reset_copies(np.arange(n), [np.random.default_rng(i) for i in range(n)])
        task.robots.set_state(np.arange(n), qpos, np.zeros((n, 3)))
        tasks.append(task)
    com = tasks[0].robots.com[:, :2]
    objects = com[:, None, :] + rng.uniform(-1.6, 1.6, tasks[0].objects.shape)
    angle = rng.uniform(-math.pi, math.pi, n)
    objects[:, 0] = com + np.column_stack([np.cos(angle), np.sin(angle)])  # on the range, up to rounding
    objects[:100, 1] = com[:100] + [1.0, 0.0]  # exactly at the range: not caught (d² < r² is strict)
    alive = rng.random(tasks[0].alive.shape) < 0.8
    alive[:20] = False  # nothing left to catch
    for task in tasks:
        task.objects[:], task.alive[:] = objects, alive
    got, want = tasks[0].catch(), tasks[1].numpy_catch()
    for g, w in zip(got, want):
        assert g.dtype == w.dtype and np.array_equal(g, w)
    assert np.array_equal(tasks[0].alive, tasks[1].alive)
    assert 0 < (got[0] > 0).sum() and 0 < (got[1] > 0).sum()  # apples and bombs were caught
    assert not got[2][:20].any() and got[2][20:].any()


def test_actions_are_clipped_as_numpy_clips_them():
    """The numba clip against np.clip, signed zeros and the bounds themselves included."""
    from spacerl.envs.mujoco.point import PointRobots

    robots = PointRobots(6)
    lo, hi = robots.action_low, robots.action_high
    rng = np.random.default_rng(0)
    a = rng.uniform(-3, 3, (6, 2)) * (hi - lo)
    a[0] = [-0.0, 0.0]
    a[1] = lo
    a[2] = hi
    a[3] = [np.nextafter(hi[0], 0), np.nextafter(lo[1], 0)]
    got = robots.clip_actions(a)
    want = np.clip(a, lo, hi)
    assert np.array_equal(got, want) and np.array_equal(np.signbit(got), np.signbit(want))
    assert np.array_equal(robots.clip_actions(a.ravel()), want)
    # bounds at a signed zero, where a tie shows which value is kept (numpy's clip of a 2-d array: the bound's)
    robots.action_low, robots.action_high = np.array([0.0, -1.0]), np.array([1.0, -0.0])
    z = np.array([[-0.0, 0.0], [0.0, -0.0], [-0.0, -0.0], [0.0, 0.0], [-0.5, 0.5], [2.0, -2.0]])
    got, want = robots.clip_actions(z), np.clip(z, robots.action_low, robots.action_high)
    assert np.array_equal(got, want) and np.array_equal(np.signbit(got), np.signbit(want))
    a[4, 1] = np.nan
    with pytest.raises(ValueError, match="non-finite action for copy 4"):
        robots.clip_actions(a)
