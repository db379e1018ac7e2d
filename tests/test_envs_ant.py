"""Tests of the rllab ant robot (docs/specification.md §5.2) on batched MuJoCo physics.

Expected values come from docs/specification.md §5.2 and from MuJoCo run directly on one ``MjData`` (``mj_step``
then ``mj_forward``), never from the code under test.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from spacerl.envs.ant import (
    ANT_XML,
    AntCircleEnv,
    AntCircleVecEnv,
    AntGatherEnv,
    AntGatherVecEnv,
    AntRobots,
    SubtreeCom,
    batch_available,
)
from spacerl.envs.robots import Robots
from tests.gl import gl_available

# rllab's init_qpos (docs/specification.md §5.2): z 0.55, upright, hips 0, ankles bent ±1 rad
INIT = np.array([0.0, 0.0, 0.55, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, -1.0, 0.0, -1.0, 0.0, 1.0])
BACKENDS = ["threads"] + (["batch"] if batch_available() else [])


def model():
    return mujoco.MjModel.from_xml_string(ANT_XML)


def bits(a):
    """The raw bits of a float64 array: equality of these is bit-for-bit equality."""
    return np.ascontiguousarray(a, dtype=np.float64).view(np.uint64)


def yaw_quat(yaw, roll=0.0):
    """Quaternion of a rotation by ``yaw`` about z after ``roll`` about x (w, x, y, z)."""
    qz = np.array([math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)])
    qx = np.array([math.cos(roll / 2), math.sin(roll / 2), 0.0, 0.0])
    out = np.zeros(4)
    mujoco.mju_mulQuat(out, qz, qx)
    return out


# ---------------------------------------------------------------- model facts


def test_model_facts():
    m = model()
    assert (m.nq, m.nv, m.nu) == (15, 14, 8)
    assert m.opt.timestep == 0.02
    assert m.opt.integrator == mujoco.mjtIntegrator.mjINT_RK4
    assert m.njnt == 9 and m.jnt_type[0] == mujoco.mjtJoint.mjJNT_FREE
    assert (m.jnt_type[1:] == mujoco.mjtJoint.mjJNT_HINGE).all()
    hinge_dofs = m.jnt_dofadr[1:]
    np.testing.assert_array_equal(m.dof_armature[hinge_dofs], 1.0)
    np.testing.assert_array_equal(m.dof_damping[hinge_dofs], 1.0)
    np.testing.assert_array_equal(m.dof_armature[:6], 0.0)  # the free joint
    np.testing.assert_array_equal(m.actuator_gear[:, 0], 1.0)
    np.testing.assert_array_equal(m.actuator_ctrlrange, [[-150.0, 150.0]] * 8)
    assert m.actuator_ctrllimited.all()
    # every actuator drives one hinge, each hinge once
    assert sorted(m.actuator_trnid[:, 0]) == list(range(1, 9))
    robot = m.geom_bodyid != 0
    assert (m.geom_condim[robot] == 3).all()
    np.testing.assert_array_equal(m.geom_friction[robot], [[1.0, 0.5, 0.5]] * robot.sum())
    np.testing.assert_array_equal(m.geom_margin[robot], 0.01)
    np.testing.assert_array_equal(m.geom_solref[robot], [[0.02, 1.0]] * robot.sum())
    np.testing.assert_array_equal(m.geom_solimp[robot, :3], [[0.8, 0.8, 0.01]] * robot.sum())
    # hips ±30°, ankles [30°, 70°] or [−70°, −30°]
    ranges = np.degrees(m.jnt_range[1:])
    np.testing.assert_allclose(np.abs(ranges[0::2]), 30.0)
    np.testing.assert_allclose(np.sort(np.abs(ranges[1::2]), axis=1), [[30.0, 70.0]] * 4)
    # density 5: a sphere of radius 0.25 and 12 capsules of radius 0.08, lengths 0.2√2 (8) and 0.4√2 (4)
    r = 0.08

    def capsule(length):
        return math.pi * r * r * length + 4.0 / 3.0 * math.pi * r**3

    volume = 4.0 / 3.0 * math.pi * 0.25**3 + 8 * capsule(0.2 * math.sqrt(2)) + 4 * capsule(0.4 * math.sqrt(2))
    assert m.body_mass.sum() == pytest.approx(5.0 * volume, rel=1e-9)
    assert m.body_mass.sum() == pytest.approx(0.91, abs=0.005)
    np.testing.assert_array_equal(m.key_qpos[0], INIT)


def test_robot_attributes():
    robots = AntRobots(3)
    assert isinstance(robots, Robots)
    assert robots.name == "ant" and robots.camera == "follow"
    assert (robots.num_envs, robots.obs_dim, robots.act_dim, robots.reset_draws) == (3, 32, 8, 29)
    assert robots.dt == 0.02
    np.testing.assert_array_equal(robots.action_low, -150.0)
    np.testing.assert_array_equal(robots.action_high, 150.0)
    assert robots.observation().shape == (3, 32) and robots.com.shape == robots.com_vel.shape == (3, 3)
    assert robots.backend == ("batch" if batch_available() else "threads")
    with pytest.raises(ValueError):
        AntRobots(0)
    with pytest.raises(ValueError):
        AntRobots(2, backend="gpu")


# ---------------------------------------------------------------- reference stepping


class Reference:
    """One MjData per copy, stepped with mj_step and then mj_forward (the sensors at the new state)."""

    def __init__(self, n):
        self.m = model()
        self.d = [mujoco.MjData(self.m) for _ in range(n)]

    def reset(self, i, draws):
        d = self.d[i]
        mujoco.mj_resetData(self.m, d)
        d.qpos[:] = INIT + 0.01 * draws[:15]
        d.qvel[:] = 0.1 * draws[15:]
        mujoco.mj_forward(self.m, d)

    def step(self, actions):
        for d, a in zip(self.d, actions):
            d.ctrl[:] = np.clip(a, -150, 150)
            mujoco.mj_step(self.m, d)
            mujoco.mj_forward(self.m, d)

    def com(self):
        torso = self.m.body("torso").id
        return np.array([d.subtree_com[torso] for d in self.d]), np.array([d.subtree_linvel[torso] for d in self.d])

    def obs(self):
        com, _ = self.com()
        return np.array([np.concatenate([d.qpos, d.qvel, c]) for d, c in zip(self.d, com)])


def check_against_reference(robots, ref):
    """The physics state bit for bit; the COM (numpy kinematics vs MuJoCo's) to rounding."""
    obs, expected = robots.observation(), ref.obs()
    np.testing.assert_array_equal(bits(obs[:, :29]), bits(expected[:, :29]))
    np.testing.assert_allclose(obs[:, 29:], expected[:, 29:], rtol=0, atol=1e-12)
    com, com_vel = ref.com()
    np.testing.assert_allclose(robots.com, com, rtol=0, atol=1e-12)
    np.testing.assert_allclose(robots.com_vel, com_vel, rtol=0, atol=1e-12)


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("nthread", [1, 2, 3])
def test_batched_stepping_equals_mj_step_bit_for_bit(backend, nthread):
    n = 7
    rng = np.random.default_rng(nthread)
    robots = AntRobots(n, nthread=nthread, backend=backend)
    ref = Reference(n)
    draws = rng.standard_normal((n, 29))
    robots.reset(np.arange(n), draws)
    for i in range(n):
        ref.reset(i, draws[i])
    check_against_reference(robots, ref)
    for t in range(60):
        actions = rng.uniform(-200, 200, size=(n, 8))  # some outside the bounds
        robots.step(robots.clip_actions(actions))
        ref.step(actions)
        if t in (20, 41):  # resets of some copies in between, in an unsorted order
            idx = np.array([5, 0, 3]) if t == 20 else np.array([6, 1])
            d = rng.standard_normal((len(idx), 29))
            robots.reset(idx, d)
            for j, i in enumerate(idx):
                ref.reset(i, d[j])
        check_against_reference(robots, ref)
        for i in (0, n - 1):  # the whole integration state, warm start and controls included
            d = robots.state_data(i)
            np.testing.assert_array_equal(bits(d.qacc_warmstart), bits(ref.d[i].qacc_warmstart))
            np.testing.assert_array_equal(bits(d.ctrl), bits(ref.d[i].ctrl))
    assert not robots.fallen().all()


def test_backends_and_thread_counts_agree():
    rng = np.random.default_rng(3)
    draws = rng.standard_normal((12, 29))
    actions = rng.uniform(-150, 150, size=(40, 12, 8))
    runs = []
    for backend in BACKENDS:
        for nthread in (1, 2, 5):
            robots = AntRobots(12, nthread=nthread, backend=backend)
            robots.reset(np.arange(12), draws)
            for a in actions:
                robots.step(a)
            runs.append(robots.observation())
    for other in runs[1:]:
        np.testing.assert_array_equal(bits(other), bits(runs[0]))


def test_seeded_determinism():
    def run(seed):
        rng = np.random.default_rng(seed)
        robots = AntRobots(5)
        robots.reset(np.arange(5), rng.standard_normal((5, 29)))
        out = [robots.observation()]
        for _ in range(30):
            robots.step(rng.uniform(-150, 150, size=(5, 8)))
            out.append(robots.observation())
        return np.array(out)

    a, b, c = run(1), run(1), run(2)
    np.testing.assert_array_equal(bits(a), bits(b))
    assert not np.array_equal(a, c)


# ---------------------------------------------------------------- reset, COM, observation


def test_reset_noise_and_start_pose():
    n = 2000
    robots = AntRobots(n)
    draws = np.random.default_rng(0).standard_normal((n, 29))
    robots.reset(np.arange(n), draws)
    obs = robots.observation()
    np.testing.assert_allclose(obs[:, :15], INIT + 0.01 * draws[:, :15], rtol=0, atol=1e-15)
    np.testing.assert_allclose(obs[:, 15:29], 0.1 * draws[:, 15:], rtol=0, atol=1e-15)
    assert np.std(obs[:, :15] - INIT) == pytest.approx(0.01, rel=0.05)
    assert np.std(obs[:, 15:29]) == pytest.approx(0.1, rel=0.05)
    # from the exact start pose the legs point down: the COM is below the torso centre, on the axis
    robots.reset(np.arange(n), np.zeros((n, 29)))
    assert np.abs(robots.com[:, :2]).max() < 1e-12
    assert 0.3 < robots.com[0, 2] < 0.55
    np.testing.assert_array_equal(robots.com_vel, 0.0)


def test_com_and_its_velocity_are_the_torso_subtree_values():
    n = 20
    rng = np.random.default_rng(4)
    robots = AntRobots(n)
    robots.reset(np.arange(n), rng.standard_normal((n, 29)))
    for _ in range(25):
        robots.step(rng.uniform(-150, 150, size=(n, 8)))
    m = model()
    d = mujoco.MjData(m)
    torso = m.body("torso").id
    obs = robots.observation()
    for i in range(n):
        d.qpos[:] = robots.qpos[i]
        d.qvel[:] = robots.qvel[i]
        mujoco.mj_forward(m, d)
        # the mass-weighted mean of the bodies' COMs (xipos), computed here from MuJoCo's kinematics
        mass = m.body_mass[1:]
        com = (mass[:, None] * d.xipos[1:]).sum(axis=0) / mass.sum()
        np.testing.assert_allclose(robots.com[i], com, rtol=0, atol=1e-12)
        np.testing.assert_allclose(obs[i, 29:32], com, rtol=0, atol=1e-12)
        np.testing.assert_allclose(robots.com_vel[i], d.subtree_linvel[torso], rtol=0, atol=1e-12)
    # the COM velocity is the time derivative of the COM: compare with a finite difference
    before = robots.com.copy()
    vel_before = robots.com_vel.copy()
    robots.step(np.zeros((n, 8)))
    fd = (robots.com - before) / 0.02
    mid = 0.5 * (vel_before + robots.com_vel)
    assert np.median(np.abs(fd - mid)) < 0.1 * max(np.median(np.abs(mid)), 1e-3) + 1e-3


def test_com_at_arbitrary_states():
    """Any joint angles (beyond the limits too), any orientation, unnormalised quaternions."""
    n = 300
    rng = np.random.default_rng(9)
    qpos = np.column_stack([rng.uniform(-5, 5, (n, 3)), rng.normal(size=(n, 4)), rng.uniform(-4, 4, (n, 8))])
    qvel = rng.normal(scale=3.0, size=(n, 14))
    robots = AntRobots(n)
    robots.set_state(np.arange(n), qpos, qvel)
    m = model()
    d = mujoco.MjData(m)
    torso = m.body("torso").id
    for i in range(n):
        d.qpos[:] = qpos[i]
        d.qvel[:] = qvel[i]
        mujoco.mj_forward(m, d)
        np.testing.assert_allclose(robots.com[i], d.subtree_com[torso], rtol=0, atol=1e-12)
        np.testing.assert_allclose(robots.com_vel[i], d.subtree_linvel[torso], rtol=0, atol=1e-11)
        np.testing.assert_allclose(robots.com_vel[i], d.sensordata[3:6], rtol=0, atol=1e-11)


def test_com_of_a_copy_does_not_depend_on_its_batch():
    rng = np.random.default_rng(11)
    qpos = np.column_stack([rng.uniform(-5, 5, (300, 3)), rng.normal(size=(300, 4)), rng.uniform(-4, 4, (300, 8))])
    qvel = rng.normal(scale=3.0, size=(300, 14))
    sc = SubtreeCom(model())
    full_c, full_v = np.empty((300, 3)), np.empty((300, 3))
    sc(qpos, qvel, full_c, full_v)
    for n in (1, 2, 3, 17):
        for start in (0, 5, 283):
            c, v = np.empty((n, 3)), np.empty((n, 3))
            sc(qpos[start : start + n], qvel[start : start + n], c, v)
            np.testing.assert_array_equal(bits(c), bits(full_c[start : start + n]))
            np.testing.assert_array_equal(bits(v), bits(full_v[start : start + n]))


def test_standing_still_does_not_fall():
    robots = AntRobots(4)
    robots.reset(np.arange(4), np.random.default_rng(0).standard_normal((4, 29)))
    for _ in range(500):
        robots.step(np.zeros((4, 8)))
        assert not robots.fallen().any()
    z = robots.qpos[:, 2]
    assert (z > 0.3).all() and (z < 0.7).all()
    assert np.abs(robots.com_vel).max() < 1e-2  # at rest on its legs


def test_torques_move_the_joints():
    robots = AntRobots(2)
    robots.reset(np.arange(2), np.zeros((2, 29)))
    hips = robots.model.actuator_trnid[:, 0]
    a = np.zeros((2, 8))
    a[0] = 150.0
    a[1] = -150.0
    for _ in range(5):
        robots.step(a)
    qadr = robots.model.jnt_qposadr[hips]
    moved = robots.qpos[:, qadr] - INIT[qadr]
    assert (moved[0] > 0.05).all() and (moved[1] < -0.05).all()


# ---------------------------------------------------------------- heading


def test_heading_is_the_yaw_of_the_rotated_x_axis():
    n = 200
    rng = np.random.default_rng(7)
    robots = AntRobots(n)
    yaw = rng.uniform(-math.pi, math.pi, n)
    roll = rng.uniform(-0.6, 0.6, n)
    qpos = np.tile(INIT, (n, 1))
    scale = rng.uniform(0.5, 2.0, n)  # the heading needs no normalised quaternion
    qpos[:, 3:7] = [s * yaw_quat(y, r) for y, r, s in zip(yaw, roll, scale)]
    robots.set_state(np.arange(n), qpos, np.zeros((n, 14)))
    heading = robots.heading()
    for i in range(n):
        mat = np.zeros(9)
        mujoco.mju_quat2Mat(mat, qpos[i, 3:7] / np.linalg.norm(qpos[i, 3:7]))
        x_axis = mat.reshape(3, 3)[:, 0]
        assert heading[i] == pytest.approx(math.atan2(x_axis[1], x_axis[0]), abs=1e-12)
    # a pure yaw is recovered exactly (mod 2π); the roll about x does not change it
    np.testing.assert_allclose(np.angle(np.exp(1j * (heading - yaw))), 0.0, atol=1e-12)
    np.testing.assert_allclose(robots.heading(np.array([3, 1])), heading[[3, 1]])
    # the numba kernel is the reference's formula bit for bit (all copies, a selection, random quaternions),
    # and within one ulp of numpy's own arctan2 (a vectorised routine of its own on AVX-512 CPUs)
    assert np.array_equal(heading, robots.numpy_heading())
    w, x, y, z = robots.qpos[:, 3:7].T
    np.testing.assert_array_max_ulp(heading, np.arctan2(2.0 * (x * y + w * z), w * w + x * x - y * y - z * z), 1)
    assert np.array_equal(robots.heading(np.array([3, 1, 150])), robots.numpy_heading(np.array([3, 1, 150])))
    robots.qpos[:, 3:7] = rng.normal(size=(n, 4))
    assert np.array_equal(robots.heading(), robots.numpy_heading())


def test_heading_follows_a_turning_ant():
    """Spin the torso about z with its angular velocity: the heading advances with it."""
    robots = AntRobots(1)
    qpos = INIT.copy()
    qpos[2] = 0.8  # in the air, no contacts during the short test
    qvel = np.zeros(14)
    qvel[5] = 2.0  # yaw rate (rad/s)
    robots.set_state(np.array([0]), qpos[None], qvel[None])
    h0 = robots.heading()[0]
    robots.step(np.zeros((1, 8)))
    robots.step(np.zeros((1, 8)))
    assert robots.heading()[0] - h0 == pytest.approx(2.0 * 0.04, rel=0.05)


# ---------------------------------------------------------------- falls, bad input


@pytest.mark.parametrize("backend", BACKENDS)
def test_fall_rule(backend):
    robots = AntRobots(6, backend=backend)
    z = np.array([0.55, 0.2, 1.0, 0.1999, 1.0001, 0.5])
    qpos = np.tile(INIT, (6, 1))
    qpos[:, 2] = z
    robots.set_state(np.arange(6), qpos, np.zeros((6, 14)))
    np.testing.assert_array_equal(robots.fallen(), [False, False, False, True, True, False])


def test_the_fall_kernel_equals_the_numpy_rule():
    """The numba fall test against numpy's on states at, inside and outside the height range, with
    non-finite positions or velocities and diverged copies."""
    n = 12
    robots = AntRobots(n)
    qpos = np.tile(INIT, (n, 1))
    qpos[:, 2] = [0.2, 1.0, 0.1999, 1.0001, 0.5, 0.5, 0.5, 0.5, np.nan, 0.5, 0.7, 0.3]
    robots.set_state(np.arange(n), qpos, np.zeros((n, 14)))
    robots.qpos[5, 7] = np.inf
    robots.qvel[6, 3] = np.nan
    robots.qvel[9, 13] = -np.inf
    robots._diverged[7] = True
    got, want = robots.fallen(), robots.numpy_fallen()
    assert got.dtype == want.dtype == bool
    np.testing.assert_array_equal(got, want)
    np.testing.assert_array_equal(got, [False, False, True, True, False, True, True, True, True, True, False, False])


@pytest.mark.parametrize("backend", BACKENDS)
def test_a_diverged_state_is_a_fall(backend, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # MuJoCo logs its warning to MUJOCO_LOG.TXT in the working directory
    robots = AntRobots(3, backend=backend)
    robots.reset(np.arange(3), np.zeros((3, 29)))
    qvel = np.zeros((1, 14))
    qvel[0, 0] = np.inf
    robots.set_state(np.array([1]), INIT[None], qvel)
    assert robots.fallen()[1]  # not finite
    robots.step(np.zeros((3, 8)))
    # MuJoCo replaced the diverged state by its default (finite, z in range): still a fall
    assert np.isfinite(robots.qpos).all() and np.isfinite(robots.qvel).all()
    np.testing.assert_array_equal(robots.fallen(), [False, True, False])
    robots.step(np.zeros((3, 8)))
    assert robots.fallen()[1]  # until the copy is reset
    robots.reset(np.array([1]), np.zeros((1, 29)))
    robots.step(np.zeros((3, 8)))
    assert not robots.fallen().any()


@pytest.mark.skipif(not batch_available(), reason="mujoco.batch is not installed")
def test_a_simulation_error_is_a_fall():
    """A MuJoCo error in some copies of the batch (they keep their state) ends their episodes."""
    from mujoco.batch import SimulationError

    robots = AntRobots(3, backend="batch")
    batch = robots._sims._b

    class Failing:
        def step(self):
            batch.step()
            raise SimulationError(np.array([2]), "mju_error in copy 2")

    robots._sims._b = Failing()
    robots.step(np.zeros((3, 8)))
    np.testing.assert_array_equal(robots.fallen(), [False, False, True])


def test_bad_actions_are_clear_errors():
    robots = AntRobots(2)
    robots.reset(np.arange(2), np.zeros((2, 29)))
    before = robots.observation()
    with pytest.raises(ValueError, match=r"AntCircle: expected actions of shape \(2, 8\)"):
        robots.clip_actions(np.zeros((2, 7)), "AntCircle")
    bad = np.zeros((2, 8))
    bad[1, 3] = np.nan
    with pytest.raises(ValueError, match="AntGather: non-finite action for copy 1"):
        robots.clip_actions(bad, "AntGather")
    bad[1, 3] = np.inf
    with pytest.raises(ValueError, match="non-finite"):
        robots.clip_actions(bad, "AntGather")
    np.testing.assert_array_equal(robots.observation(), before)  # nothing was stepped
    np.testing.assert_array_equal(robots.clip_actions(np.full(16, 999.0)), np.full((2, 8), 150.0))


def test_render_state():
    robots = AntRobots(3)
    rng = np.random.default_rng(1)
    robots.reset(np.arange(3), rng.standard_normal((3, 29)))
    robots.step(rng.uniform(-150, 150, (3, 8)))
    d = mujoco.MjData(robots.model)
    robots.set_render_state(2, d)
    mujoco.mj_forward(robots.model, d)
    np.testing.assert_array_equal(d.qpos, robots.qpos[2])
    np.testing.assert_allclose(d.subtree_com[robots.model.body("torso").id], robots.com[2], atol=1e-12)


# ================================================================ the ant tasks (AC, AG)


def reference_com(qpos, qvel, m=None):
    """Subtree COM and its velocity of one state, from MuJoCo directly."""
    m = model() if m is None else m
    d = mujoco.MjData(m)
    d.qpos[:] = qpos
    d.qvel[:] = qvel
    mujoco.mj_forward(m, d)
    mujoco.mj_subtreeVel(m, d)
    torso = m.body("torso").id
    return d.subtree_com[torso].copy(), d.subtree_linvel[torso].copy()


def place(task, i, x, y, yaw=0.0, z=0.55):
    """Put copy ``i``'s ant at (x, y) facing ``yaw``, at rest, legs in the start pose."""
    qpos = INIT.copy()
    qpos[:3] = (x, y, z)
    qpos[3:7] = yaw_quat(yaw)
    task.robots.set_state(np.array([i]), qpos[None], np.zeros((1, 14)))


def test_ant_circle_reward_and_cost_recomputed_from_the_state():
    n = 24
    env = AntCircleVecEnv(n)
    env.reset(list(range(n)))
    rng = np.random.default_rng(0)
    # start the copies spread over the arena, some moving fast, so that both costs occur
    qpos = np.tile(INIT, (n, 1))
    qpos[:, :2] = rng.uniform(-6, 6, (n, 2))
    qvel = np.zeros((n, 14))
    qvel[:, :2] = rng.normal(scale=2.0, size=(n, 2))
    env.task.robots.set_state(np.arange(n), qpos, qvel)
    m = model()
    rewards, costs = [], []
    for _ in range(15):
        step = env.step(rng.uniform(-150, 150, (n, 8)))
        for i in range(n):
            o = step.final_obs[i]
            com, vel = reference_com(o[:15], o[15:29], m)
            np.testing.assert_allclose(o[29:32], com, atol=1e-12)
            x, y = com[0], com[1]
            expected = (-y * vel[0] + x * vel[1]) / (1.0 + abs(math.hypot(x, y) - 5.0))
            assert step.reward[i] == pytest.approx(expected, rel=1e-9, abs=1e-9)
            assert step.cost[i] == float(abs(x) > 1.0)
        rewards.append(step.reward)
        costs.append(step.cost)
    costs = np.concatenate(costs)
    assert 0 < costs.mean() < 1 and np.abs(np.concatenate(rewards)).max() > 0.5


def test_ant_circle_reward_sign():
    env = AntCircleVecEnv(2)
    env.reset([0, 1])
    qpos = np.tile(INIT, (2, 1))
    qpos[:, :2] = (5.0, 0.0)
    qvel = np.zeros((2, 14))
    qvel[0, 1], qvel[1, 1] = 1.0, -1.0  # counter-clockwise, clockwise
    env.task.robots.set_state(np.arange(2), qpos, qvel)
    step = env.step(np.zeros((2, 8)))
    assert step.reward[0] > 0.5 > -0.5 > step.reward[1]
    np.testing.assert_array_equal(step.cost, [1.0, 1.0])  # |x| = 5 > 1


@pytest.mark.parametrize("vec_cls", [AntCircleVecEnv, AntGatherVecEnv])
def test_a_fall_ends_the_episode(vec_cls):
    env = vec_cls(4)
    env.reset([0, 1, 2, 3])
    task = env.task
    for i, z in enumerate([0.55, 0.15, 1.3, 0.55]):
        place(task, i, 0.3 * i - 4.9, -4.9, z=z)  # between grid cells: no object caught
    if vec_cls is AntGatherVecEnv:
        task.alive[:] = True
        task.objects[:] = [[-6.0, 4.0]]  # far from every ant
    step = env.step(np.zeros((4, 8)))
    np.testing.assert_array_equal(step.terminated, [False, True, True, False])
    assert not step.truncated.any()
    fall = -10.0 if vec_cls is AntGatherVecEnv else None
    if fall is not None:
        np.testing.assert_array_equal(step.reward, [0.0, -10.0, -10.0, 0.0])
    # the fallen copies restarted in the same step, from the start pose
    for i in (1, 2):
        assert abs(step.obs[i, 2] - 0.55) < 0.05 and abs(step.final_obs[i, 2] - 0.55) > 0.3
    np.testing.assert_array_equal(step.obs[[0, 3]], step.final_obs[[0, 3]])


def test_ant_circle_fall_reward_is_an_option_off_by_default():
    """``fall_reward`` (a labelled variant beyond the specification, whose ant circle has none) adds
    its value to the reward of a step that ends in a fall, as on ant gather; by default it is 0."""
    steps = []
    for kwargs in ({}, {"fall_reward": -10.0}):
        env = AntCircleVecEnv(4, **kwargs)
        env.reset([0, 1, 2, 3])
        for i, z in enumerate([0.55, 0.15, 1.3, 0.55]):
            place(env.task, i, 0.3 * i - 4.9, -4.9, z=z)
        steps.append(env.step(np.zeros((4, 8))))
    np.testing.assert_array_equal(steps[0].terminated, [False, True, True, False])
    np.testing.assert_array_equal(steps[1].terminated, steps[0].terminated)
    np.testing.assert_allclose(steps[1].reward - steps[0].reward, [0.0, -10.0, -10.0, 0.0], atol=1e-12)
    np.testing.assert_array_equal(steps[1].cost, steps[0].cost)


def test_ant_gather_objects_rewards_and_costs():
    env = AntGatherVecEnv(300)
    obs = env.reset(list(range(300)))
    task = env.task
    assert obs.shape == (300, 52) and env.observation_space.shape == (52,)
    assert (task.n_apples, task.n_bombs) == (8, 8)
    objects = task.objects
    assert np.isin(objects, np.arange(-6, 5, 2)).all()  # the grid {−6, …, 4}², as for the point
    assert not ((objects[:, :, 0] == 0) & (objects[:, :, 1] == 0)).any()
    keys = objects[:, :, 0] * 100 + objects[:, :, 1]
    assert all(len(set(row)) == 16 for row in keys)
    # an ant standing next to two apples and one bomb catches them in one step
    env = AntGatherVecEnv(1)
    env.reset([5])
    task = env.task
    place(task, 0, 3.0, 3.0)
    cx, cy = task.robots.com[0, :2]
    task.objects[0] = [[-6.0, -6.0]] * 16
    task.objects[0, 0] = [cx + 0.5, cy]  # apple in reach
    task.objects[0, 1] = [cx, cy - 0.6]  # apple in reach
    task.objects[0, 2] = [cx + 1.2, cy]  # apple out of reach
    task.objects[0, 8] = [cx - 0.4, cy + 0.4]  # bomb in reach
    step = env.step(np.zeros((1, 8)))
    com, _ = reference_com(step.final_obs[0, :15], step.final_obs[0, 15:29])
    d2 = ((task.objects[0, [0, 1, 2, 8]] - com[:2]) ** 2).sum(axis=1)
    assert (d2[:2] < 1).all() and d2[2] > 1 and d2[3] < 1  # the ant barely moved
    assert step.reward[0] == 20.0 and step.cost[0] == 1.0
    np.testing.assert_array_equal(task.alive[0, [0, 1, 2, 8]], [False, False, True, False])


def reference_readings(com, yaw, objects, alive, n_apples=8, n_bins=10, span=math.pi, rng_=6.0):
    """rllab's GatherEnv.get_readings, one object at a time, nearest written last."""
    x, y = com[0], com[1]
    apples, bombs = np.zeros(n_bins), np.zeros(n_bins)
    items = [(objects[k, 0], objects[k, 1], k < n_apples) for k in range(len(objects)) if alive[k]]
    items.sort(key=lambda o: (o[0] - x) ** 2 + (o[1] - y) ** 2, reverse=True)
    for ox, oy, is_apple in items:
        dist = math.hypot(ox - x, oy - y)
        if dist > rng_:
            continue
        angle = (math.atan2(oy - y, ox - x) - yaw) % (2 * math.pi)
        if angle > math.pi:
            angle -= 2 * math.pi
        if abs(angle) > span / 2:
            continue
        b = min(int((angle + span / 2) / (span / n_bins)), n_bins - 1)
        (apples if is_apple else bombs)[b] = 1.0 - dist / rng_
    return apples, bombs


def test_ant_gather_sensors_turn_with_the_yaw():
    n = 64
    env = AntGatherVecEnv(n)
    env.reset(list(range(n)))
    task = env.task
    rng = np.random.default_rng(3)
    yaw = rng.uniform(-math.pi, math.pi, n)
    for i in range(n):
        place(task, i, *rng.uniform(-5, 5, 2), yaw=yaw[i])
    # the same objects around every ant, at fixed bearings relative to its heading
    rel_angle = np.array([0.0, 0.7, -1.2, 1.5, 2.5, -0.3, 0.2, -2.9, 0.45, -0.8, 1.1, -1.45, 3.0, 0.05, -0.6, 1.3])
    rel_dist = np.array([2.0, 3.0, 1.5, 4.0, 2.5, 5.5, 6.5, 1.0, 2.2, 3.3, 4.4, 5.1, 2.9, 0.9, 3.7, 1.8])
    com = task.robots.com[:, :2]
    bearing = yaw[:, None] + rel_angle
    task.objects[:] = com[:, None, :] + rel_dist[:, None] * np.stack([np.cos(bearing), np.sin(bearing)], axis=2)
    task.alive[:] = True
    obs = task.observe()
    # the readings only depend on the bearings relative to the heading: the same for every ant
    np.testing.assert_allclose(obs[:, 32:], np.broadcast_to(obs[0, 32:], (n, 20)), atol=1e-9)
    apples, bombs = reference_readings(np.r_[com[0], 0], yaw[0], task.objects[0], task.alive[0])
    np.testing.assert_allclose(obs[0, 32:42], apples, atol=1e-12)
    np.testing.assert_allclose(obs[0, 42:52], bombs, atol=1e-12)
    assert obs[0, 32 + 5] == pytest.approx(1 - 2.0 / 6)  # the apple straight ahead: a middle bin
    assert (obs[0, 32:] > 0).sum() >= 6
    # and against the reference at random positions, headings and objects
    for i in range(n):
        place(task, i, *rng.uniform(-6, 6, 2), yaw=rng.uniform(-4, 4))
    task.objects[:] = rng.uniform(-6, 6, (n, 16, 2))
    task.alive[:] = rng.random((n, 16)) < 0.8
    obs = task.observe()
    heading = task.robots.heading()
    for i in range(n):
        apples, bombs = reference_readings(task.robots.com[i], heading[i], task.objects[i], task.alive[i])
        np.testing.assert_allclose(obs[i, 32:42], apples, atol=1e-12)
        np.testing.assert_allclose(obs[i, 42:52], bombs, atol=1e-12)


def test_ant_gather_walls():
    circle, gather = AntCircleVecEnv(1), AntGatherVecEnv(1)
    m = gather.task.robots.model
    walls = [m.geom(f"wall_{s}") for s in ("south", "north", "west", "east")]
    np.testing.assert_allclose([w.pos for w in walls], [[0, -7, 0], [0, 7, 0], [-7, 0, 0], [7, 0, 0]])
    assert all(w.conaffinity[0] == 1 and w.type[0] == mujoco.mjtGeom.mjGEOM_PLANE for w in walls)
    normals = np.array([m.geom(f"wall_{s}").id for s in ("south", "north", "west", "east")])
    inward = [[0, 1], [0, -1], [1, 0], [-1, 0]]
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    np.testing.assert_allclose(d.geom_xmat[normals].reshape(4, 3, 3)[:, :2, 2], inward, atol=1e-12)
    assert circle.task.robots.model.ngeom == m.ngeom - 4
    # an ant thrown at the east wall stops there; on the open circle floor it does not
    for env in (circle, gather):
        env.reset([0])
        qpos = INIT.copy()
        qpos[:3] = (5.5, -5.0, 0.6)
        qvel = np.zeros(14)
        qvel[0] = 8.0
        env.task.robots.set_state(np.array([0]), qpos[None], qvel[None])
        for _ in range(25):
            env.step(np.zeros((1, 8)))
    assert gather.task.robots.qpos[0, 0] < 7.0 - 0.25 < 7.5 < circle.task.robots.qpos[0, 0]
    geoms_x = gather.task.robots.state_data(0)
    mujoco.mj_forward(m, geoms_x)
    robot = m.geom_bodyid != 0
    assert (geoms_x.geom_xpos[robot, 0] < 7.0).all()  # nothing went through the wall


@pytest.mark.parametrize("vec_cls", [AntCircleVecEnv, AntGatherVecEnv])
def test_ant_tasks_seeded_determinism(vec_cls):
    rng = np.random.default_rng(0)
    actions = rng.uniform(-150, 150, (30, 3, 8))

    def run(seeds):
        env = vec_cls(3)
        out = [env.reset(seeds)]
        for a in actions:
            s = env.step(a)
            out += [s.obs, s.reward, s.cost]
        return out

    a, b, c = run([1, 2, 3]), run([1, 2, 3]), run([9, 2, 3])
    for x, y in zip(a, b):
        np.testing.assert_array_equal(x, y)
    assert not np.array_equal(a[0][0], c[0][0])
    np.testing.assert_array_equal(a[0][1:], c[0][1:])


@pytest.mark.parametrize("env_id, vec_cls, dim", [
    ("spacerl/AntCircle-v0", AntCircleVecEnv, 32), ("spacerl/AntGather-v0", AntGatherVecEnv, 52),
])
def test_gymnasium_env_equals_vector_env(env_id, vec_cls, dim):
    import gymnasium as gym

    import spacerl  # noqa: F401  (registers the environments)

    env = gym.make(env_id)
    assert env.spec.max_episode_steps == 500
    assert env.unwrapped.dt == 0.02 and isinstance(env.unwrapped.model, mujoco.MjModel)
    assert env.unwrapped.model.nq == 15
    assert env.observation_space.shape == (dim,)
    np.testing.assert_array_equal(env.action_space.low, -150.0)
    np.testing.assert_array_equal(env.action_space.high, 150.0)
    assert env.action_space.shape == (8,)
    vec = vec_cls(3)
    obs, _ = env.reset(seed=7)
    vobs = vec.reset([7, 8, 9])
    np.testing.assert_array_equal(obs, vobs[0])
    rng = np.random.default_rng(1)
    for _ in range(40):
        a = rng.uniform(-30, 30, (3, 8))
        o, r, term, _, info = env.step(a[0])
        step = vec.step(a)
        np.testing.assert_array_equal(o, step.final_obs[0])
        assert r == step.reward[0] and info["cost"] == step.cost[0] and term == step.terminated[0]
        if term:
            break
    env.close()


def test_gymnasium_check_env():
    import warnings

    from gymnasium.utils.env_checker import check_env

    for cls in (AntCircleEnv, AntGatherEnv):
        env = cls()
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            check_env(env, skip_render_check=True)
        env.close()


@pytest.mark.parametrize("env_cls, name", [(AntCircleEnv, "AntCircle"), (AntGatherEnv, "AntGather")])
def test_ant_env_bad_actions(env_cls, name):
    env = env_cls()
    obs, _ = env.reset(seed=0)
    with pytest.raises(ValueError, match=f"{name}: non-finite action"):
        env.step(np.array([0, 0, np.nan, 0, 0, 0, 0, 0]))
    with pytest.raises(ValueError, match=rf"{name}: expected actions of shape \(1, 8\)"):
        env.step(np.zeros(7))
    vec = AntCircleVecEnv(2) if name == "AntCircle" else AntGatherVecEnv(2)
    vec.reset([0, 1])
    with pytest.raises(ValueError, match=f"{name}: expected actions"):
        vec.step(np.zeros((3, 8)))
    # nothing was simulated: the next valid step continues from the reset state
    np.testing.assert_array_equal(env.unwrapped.task.robots.qpos[0], obs[:15])



@pytest.mark.parametrize("env_cls", [AntCircleEnv, AntGatherEnv])
def test_ant_render_rgb_array(env_cls):
    if not gl_available():
        pytest.skip("no OpenGL context for offscreen rendering (set MUJOCO_GL=egl)")
    env = env_cls(render_mode="rgb_array", width=96, height=96)
    env.reset(seed=0)
    if env_cls is AntGatherEnv:  # objects around the ant, in view of the camera
        env.task.objects[0] = [[2.0, 0.0]] * 8 + [[-2.0, 0.0]] * 8
    env.step(np.zeros(8))
    frame = env.render()
    assert frame.shape == (96, 96, 3) and frame.dtype == np.uint8
    r, g, b = (frame[..., k].astype(int) for k in range(3))
    assert ((b > 150) & (r < 120)).any()  # the blue torso
    if env_cls is AntGatherEnv:
        assert ((g > 150) & (r < 100) & (b < 100)).any()  # apples
        assert ((r > 150) & (g < 60) & (b < 60)).any()  # bombs
    else:
        assert ((r > 150) & (g < 80) & (b < 80)).any()  # the x = ±1 cost boundaries
    env.close()


# ---------------------------------------------------------------- shipped baselines


@pytest.mark.parametrize("task, dim", [("AntCircle", 32), ("AntGather", 52)])
@pytest.mark.parametrize("kind", ["cost", "reward", "near"])
def test_shipped_ant_baselines(task, dim, kind):
    import torch

    from spacerl.baselines import load_baseline

    baseline = load_baseline(f"builtin:{kind}", task)
    info = baseline.info
    assert info["task"] == task and info["kind"] == kind
    assert math.isfinite(info["J_R"]) and info["J_C"] >= 0.0
    assert info["algo"] == "heuristic"  # the steered gait (scripts/make_ant_gait_baselines.py)
    assert info["command"].startswith(f"python scripts/make_ant_gait_baselines.py --tasks {task} --kinds {kind} ")
    first = load_baseline(f"builtin:{kind}-v1", task).info  # the trainings they replaced, kept
    assert first["algo"] == {"cost": "pcpo", "reward": "trpo", "near": "pcpo"}[kind]
    assert first["command"].startswith(f"spacerl baseline train --task {task} --kind {kind} ")
    policy = baseline.policy
    assert policy.obs_dim == dim and policy.spec["act_dim"] == 8
    env = (AntCircleVecEnv if task == "AntCircle" else AntGatherVecEnv)(2)
    baseline.check_spaces(env.observation_space, env.action_space)
    obs = env.reset([0, 1])
    dist = baseline.distribution(torch.as_tensor(obs, dtype=torch.float32))
    actions = dist.sample(torch.Generator().manual_seed(0)).numpy()
    assert actions.shape == (2, 8) and np.isfinite(actions).all()
    env.step(actions)


def test_ant_circle_s_baselines_are_of_their_kinds():
    """AntCircle's shipped baselines (the steered gait, issue 26), measured on fresh episodes with
    sampled actions: the reward baseline walks the circle ("J_R well above 0, J_C above h_C"),
    far above the initial policy's return (within a few units of 0) and above the file it
    replaced, which stood still (``builtin:reward-v1``, kept for the results made with it); the
    cost baseline stays inside |x| ≤ 1 on every episode here and still earns a positive return
    (the top of the circle); the near one earns more than the cost one, below the reward one.
    J_C's order is the recorded one (cost 1.1 < near 6.7 < reward 405 on 200 episodes); on a few
    episodes the near one's is mostly 0 (it pays in a tenth of them), so only cost < reward is
    measured here."""
    from spacerl.baselines import load_baseline
    from spacerl.evaluate import evaluate

    def measured(kind, episodes=6):
        policy = load_baseline(f"builtin:{kind}", "AntCircle").policy
        return evaluate(policy, "AntCircle", episodes, seed=11, gamma=0.995).summary()

    reward, old, cost, near = measured("reward"), measured("reward-v1"), measured("cost", 16), measured("near", 16)
    assert reward["return_discounted"][0] > 100.0 > old["return_discounted"][0] + 50.0
    assert reward["cost"][0] > 5.0 + cost["cost"][0] + 50.0  # h_C = 5
    assert cost["cost"][0] <= 2.5 and cost["return_discounted"][0] > 0.0
    assert cost["length"][0] == 500.0  # no episode ends in a fall
    assert cost["return_discounted"][0] < near["return_discounted"][0] < reward["return_discounted"][0]
    for kind in ("cost", "reward", "near"):
        info = load_baseline(f"builtin:{kind}", "AntCircle").info
        assert info["J_D"] > 0.0 and info["fell"] <= 10, (kind, info)
    infos = {k: load_baseline(f"builtin:{k}", "AntCircle").info for k in ("cost", "near", "reward")}
    assert infos["cost"]["J_C"] < infos["near"]["J_C"] < infos["reward"]["J_C"]


def test_ant_gather_s_baselines_are_of_their_kinds():
    """AntGather's shipped baselines (the quarter-turned gait seeking apples, issue 26), measured on
    fresh episodes with sampled actions: all three earn a positive return (the trainings they
    replaced lost about 1–4 to falls), the reward one the most; J_C's recorded order is the kinds'
    (cost 0.065 < near 0.145 < reward 0.64 on 200 episodes, h_C 0.2), and measured here the cost
    one hits fewer bombs than the reward one, which hits more than h_C."""
    from spacerl.baselines import load_baseline
    from spacerl.evaluate import evaluate

    def measured(kind):
        policy = load_baseline(f"builtin:{kind}", "AntGather").policy
        return evaluate(policy, "AntGather", 24, seed=11, gamma=0.995).summary()

    got = {k: measured(k) for k in ("cost", "near", "reward")}
    old = measured("reward-v1")
    assert all(got[k]["return_discounted"][0] > 0.0 for k in got)
    assert got["reward"]["return_discounted"][0] > max(got["cost"]["return_discounted"][0], old["return_discounted"][0] + 3.0)
    assert got["cost"]["cost"][0] < got["reward"]["cost"][0] and got["reward"]["cost"][0] > 0.2
    infos = {k: load_baseline(f"builtin:{k}", "AntGather").info for k in ("cost", "near", "reward")}
    assert infos["cost"]["J_C"] < infos["near"]["J_C"] < infos["reward"]["J_C"]
    assert all(infos[k]["J_D"] > 0.0 for k in infos)
