"""Tests of the rllab ant robot (SPEC §5, "Point and ant robots") on batched MuJoCo physics.

Expected values come from SPEC §5 and from MuJoCo run directly on one ``MjData`` (``mj_step``
then ``mj_forward``), never from the code under test.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from spacerl.envs.ant import ANT_XML, AntRobots, batch_available
from spacerl.envs.robots import Robots

# rllab's init_qpos (SPEC §5): z 0.55, upright, hips 0, ankles bent ±1 rad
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
    capsule = lambda length: math.pi * r * r * length + 4.0 / 3.0 * math.pi * r**3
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
