"""The ant's kinematics in closed form: :class:`SubtreeCom`, the torso's subtree centre of mass
and its velocity for many states at once (a numba kernel), equal to MuJoCo's ``subtreecom`` and
``subtreelinvel`` to rounding (~1e-15); :mod:`spacerl.envs.mujoco.ant` says why.
"""

from __future__ import annotations

import math

import mujoco
import numba as nb
import numpy as np

__all__ = ["SubtreeCom"]

def _rotation_terms(axis: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Rodrigues: Rot(axis, θ)·v = t₀ + t₁ cos θ + t₂ sin θ; returns ``[t₀, t₁, t₂]``."""
    along = axis * np.dot(axis, v)
    return np.array([along, v - along, np.cross(axis, v)])


class SubtreeCom:
    """The torso's subtree centre of mass and its velocity, for many ant states at once.

    The ant's tree is a torso (free joint) with legs of a fixed body, a hinged body and a
    second hinged body; every body has the identity orientation in its parent and every
    joint sits at its body's origin (checked against the model). In the torso frame the
    centre of mass of the whole tree is then ``c₀ + Σ_legs B(θ, φ)·W``, with the basis
    ``B = (cos θ, sin θ, cos φ, sin φ, cos φ cos θ, cos φ sin θ, sin φ cos θ, sin φ sin θ)`` of
    each leg's hip θ and ankle φ and constant vectors ``W`` from the model (Rodrigues'
    formula applied twice); its time derivative has the same ``W``. The torso pose (position,
    quaternion normalised as MuJoCo does) and velocity (free-joint qvel: world linear, local
    angular) carry both to the world frame.
    """

    def __init__(self, model: mujoco.MjModel, root: str = "torso"):
        m = model
        torso = m.body(root).id
        if not (np.allclose(m.body_quat, [1.0, 0.0, 0.0, 0.0]) and np.allclose(m.jnt_pos, 0.0)):
            raise ValueError("SubtreeCom needs identity body orientations and joints at the body origins")
        children = {b: [c for c in range(1, m.nbody) if m.body_parentid[c] == b and c != b] for b in range(m.nbody)}
        mass = m.body_mass
        c0 = mass[torso] * m.body_ipos[torso]
        w, qadr, dadr = [], [[], []], [[], []]
        for b0 in children[torso]:
            chain = [b0]
            while children[chain[-1]]:
                if len(children[chain[-1]]) != 1:
                    raise ValueError("SubtreeCom: a leg must be a chain of bodies")
                chain.append(children[chain[-1]][0])
            if len(chain) != 3 or m.body_jntnum[b0] != 0 or any(m.body_jntnum[b] != 1 for b in chain[1:]):
                raise ValueError("SubtreeCom: a leg must be a fixed body, then two hinged bodies")
            b0, b1, b2 = chain
            j1, j2 = m.body_jntadr[b1], m.body_jntadr[b2]
            if m.jnt_type[j1] != mujoco.mjtJoint.mjJNT_HINGE or m.jnt_type[j2] != mujoco.mjtJoint.mjJNT_HINGE:
                raise ValueError("SubtreeCom: leg joints must be hinges")
            k1, k2 = m.jnt_axis[j1], m.jnt_axis[j2]
            o1 = m.body_pos[b0] + m.body_pos[b1]  # the hip, in the torso frame
            t_i1 = _rotation_terms(k1, m.body_ipos[b1])  # R₁·ipos₁
            t_p2 = _rotation_terms(k1, m.body_pos[b2])  # R₁·pos₂ (the ankle)
            # R₁·R₂·ipos₂ = Σ_ij g_i(φ) h_j(θ) f[i, j] with g, h = (1, cos, sin)
            f = np.array([_rotation_terms(k1, e) for e in _rotation_terms(k2, m.body_ipos[b2])])
            m0, m1, m2 = mass[b0], mass[b1], mass[b2]
            c0 = c0 + m0 * (m.body_pos[b0] + m.body_ipos[b0]) + (m1 + m2) * o1
            c0 = c0 + m1 * t_i1[0] + m2 * (t_p2[0] + f[0, 0])
            w.append([
                m1 * t_i1[1] + m2 * (t_p2[1] + f[0, 1]),  # cos θ
                m1 * t_i1[2] + m2 * (t_p2[2] + f[0, 2]),  # sin θ
                m2 * f[1, 0], m2 * f[2, 0],  # cos φ, sin φ
                m2 * f[1, 1], m2 * f[1, 2], m2 * f[2, 1], m2 * f[2, 2],  # cφcθ, cφsθ, sφcθ, sφsθ
            ])
            for k, j in enumerate((j1, j2)):
                qadr[k].append(m.jnt_qposadr[j])
                dadr[k].append(m.jnt_dofadr[j])
        total = mass[list(self._subtree(children, torso))].sum()
        self.nleg = len(w)
        self.c0 = c0 / total
        # rows ordered (basis function, leg) to match B.reshape(n, -1) below
        self.weights = np.array(w).transpose(1, 0, 2).reshape(8 * self.nleg, 3) / total
        self._columns = [np.ascontiguousarray(self.weights[:, k : k + 1]) for k in range(3)]
        self._weights_c = np.ascontiguousarray(self.weights)
        self.qadr = np.array(qadr[0] + qadr[1])  # hips, then ankles
        self.dadr = np.array(dadr[0] + dadr[1])

    @staticmethod
    def _subtree(children: dict, root: int):
        stack = [root]
        while stack:
            b = stack.pop()
            yield b
            stack.extend(children[b])

    def __call__(self, qpos: np.ndarray, qvel: np.ndarray, com: np.ndarray, com_vel: np.ndarray) -> None:
        """Write the subtree COM and its velocity of the states ``(qpos, qvel)`` into ``com``
        and ``com_vel`` (``(n, 3)`` each).

        One compiled loop over the copies (:func:`_subtree_com_kernel`): a few microseconds for
        the sampler's 20 copies, where the vectorised numpy form (:meth:`numpy_com`, the
        reference the tests compare it with) costs ~100 µs of per-call overhead at every step.
        """
        _subtree_com_kernel(np.ascontiguousarray(qpos, dtype=np.float64), np.ascontiguousarray(qvel, dtype=np.float64),
                            self.qadr, self.dadr, self._weights_c, self.c0, self.nleg, com, com_vel)

    def numpy_com(self, qpos: np.ndarray, qvel: np.ndarray, com: np.ndarray, com_vel: np.ndarray) -> None:
        """:meth:`__call__` in vectorised numpy (the reference implementation)."""
        n, nleg = len(qpos), self.nleg
        if n == 1:
            # numpy sums the 32 terms of one column pairwise but several columns in order: two
            # columns keep a copy's result independent of the batch it is computed in
            c, v = np.empty((2, 3)), np.empty((2, 3))
            self.numpy_com(np.repeat(qpos, 2, axis=0), np.repeat(qvel, 2, axis=0), c, v)
            com[0], com_vel[0] = c[0], v[0]
            return
        # components along the first axis, copies along the last (contiguous) one
        angle = qpos[:, self.qadr].T
        cos, sin = np.cos(angle), np.sin(angle)
        c1, c2, s1, s2 = cos[:nleg], cos[nleg:], sin[:nleg], sin[nleg:]
        basis = np.empty((8, nleg, n))
        basis[0], basis[1], basis[2], basis[3] = c1, s1, c2, s2
        cc, cs, sc, ss = basis[4], basis[5], basis[6], basis[7]
        np.multiply(c2, c1, out=cc)
        np.multiply(c2, s1, out=cs)
        np.multiply(s2, c1, out=sc)
        np.multiply(s2, s1, out=ss)
        rate = qvel[:, self.dadr].T
        dt, dp = rate[:nleg], rate[nleg:]  # θ', φ'
        deriv = np.empty((8, nleg, n))
        np.multiply(-s1, dt, out=deriv[0])
        np.multiply(c1, dt, out=deriv[1])
        np.multiply(-s2, dp, out=deriv[2])
        np.multiply(c2, dp, out=deriv[3])
        deriv[4] = -sc * dp - cs * dt
        deriv[5] = -ss * dp + cc * dt
        deriv[6] = cc * dp - ss * dt
        deriv[7] = cs * dp + sc * dt
        basis, deriv = basis.reshape(8 * nleg, n), deriv.reshape(8 * nleg, n)
        # elementwise products summed over the outer axis, not a matrix product, whose (BLAS)
        # rounding depends on n: a copy's result must not depend on its batch
        w, c0 = self._columns, self.c0
        local = [(basis * w[k]).sum(axis=0) + c0[k] for k in range(3)]  # torso frame
        local_vel = [(deriv * w[k]).sum(axis=0) for k in range(3)]
        qT, vT = qpos.T, qvel.T
        qw, qx, qy, qz = qT[3], qT[4], qT[5], qT[6]
        inv = 1.0 / np.sqrt(qw * qw + qx * qx + qy * qy + qz * qz)
        u = (qx * inv, qy * inv, qz * inv)
        qw = qw * inv
        wxc = _cross(vT[3:6], local)  # the free joint's angular velocity is in the torso frame
        moving = (wxc[0] + local_vel[0], wxc[1] + local_vel[1], wxc[2] + local_vel[2])
        for out, v, origin in ((com, local, qT), (com_vel, moving, vT)):
            # rotate by the unit quaternion (qw, u): v + qw·t + u × t with t = 2 u × v
            t = _cross(u, v)
            t = (2.0 * t[0], 2.0 * t[1], 2.0 * t[2])
            ut = _cross(u, t)
            for k in range(3):
                out[:, k] = origin[k] + v[k] + qw * t[k] + ut[k]


@nb.njit(cache=True, nogil=True)
def _subtree_com_kernel(qpos, qvel, qadr, dadr, weights, c0, nleg, com, com_vel):  # pragma: no cover - compiled
    """:meth:`SubtreeCom.numpy_com` as a loop over the copies: the same terms in the same order
    (each column's 8·nleg products summed row by row, then c₀; the quaternion rotation)."""
    basis = np.empty((8, nleg))
    deriv = np.empty((8, nleg))
    local = np.empty(3)
    lvel = np.empty(3)
    moving = np.empty(3)
    for i in range(qpos.shape[0]):
        for j in range(nleg):
            th, ph = qpos[i, qadr[j]], qpos[i, qadr[nleg + j]]
            dth, dph = qvel[i, dadr[j]], qvel[i, dadr[nleg + j]]
            c1, s1, c2, s2 = math.cos(th), math.sin(th), math.cos(ph), math.sin(ph)
            cc, cs, sc, ss = c2 * c1, c2 * s1, s2 * c1, s2 * s1
            basis[0, j], basis[1, j], basis[2, j], basis[3, j] = c1, s1, c2, s2
            basis[4, j], basis[5, j], basis[6, j], basis[7, j] = cc, cs, sc, ss
            deriv[0, j], deriv[1, j] = -s1 * dth, c1 * dth
            deriv[2, j], deriv[3, j] = -s2 * dph, c2 * dph
            deriv[4, j] = -sc * dph - cs * dth
            deriv[5, j] = -ss * dph + cc * dth
            deriv[6, j] = cc * dph - ss * dth
            deriv[7, j] = cs * dph + sc * dth
        for k in range(3):
            local[k] = 0.0
            lvel[k] = 0.0
        # rows of ``weights`` are ordered (basis function f, leg j): row f·nleg + j
        for f in range(8):
            for j in range(nleg):
                r = f * nleg + j
                for k in range(3):
                    local[k] += basis[f, j] * weights[r, k]
                    lvel[k] += deriv[f, j] * weights[r, k]
        for k in range(3):
            local[k] = local[k] + c0[k]
        qw, qx, qy, qz = qpos[i, 3], qpos[i, 4], qpos[i, 5], qpos[i, 6]
        inv = 1.0 / math.sqrt(qw * qw + qx * qx + qy * qy + qz * qz)
        ux, uy, uz = qx * inv, qy * inv, qz * inv
        qw = qw * inv
        wx, wy, wz = qvel[i, 3], qvel[i, 4], qvel[i, 5]
        moving[0] = (wy * local[2] - wz * local[1]) + lvel[0]
        moving[1] = (wz * local[0] - wx * local[2]) + lvel[1]
        moving[2] = (wx * local[1] - wy * local[0]) + lvel[2]
        for which in range(2):
            v = local if which == 0 else moving
            tx = 2.0 * (uy * v[2] - uz * v[1])
            ty = 2.0 * (uz * v[0] - ux * v[2])
            tz = 2.0 * (ux * v[1] - uy * v[0])
            utx = uy * tz - uz * ty
            uty = uz * tx - ux * tz
            utz = ux * ty - uy * tx
            if which == 0:
                com[i, 0] = qpos[i, 0] + v[0] + qw * tx + utx
                com[i, 1] = qpos[i, 1] + v[1] + qw * ty + uty
                com[i, 2] = qpos[i, 2] + v[2] + qw * tz + utz
            else:
                com_vel[i, 0] = qvel[i, 0] + v[0] + qw * tx + utx
                com_vel[i, 1] = qvel[i, 1] + v[1] + qw * ty + uty
                com_vel[i, 2] = qvel[i, 2] + v[2] + qw * tz + utz


def _cross(a, b):
    """Cross product of vectors given as three component arrays."""
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])
