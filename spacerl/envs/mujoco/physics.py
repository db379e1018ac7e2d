"""Batched MuJoCo physics: ``nsim`` copies of one model stepped in one call.

:class:`_BatchSims` steps them with :class:`mujoco.batch.Batch` (mujoco ≥ 4.0.1) when the
installed mujoco has it (:func:`batch_available`), :class:`_ThreadedSims` with threads that
each loop ``mj_step`` over a slice of per-copy ``MjData`` (mujoco releases the GIL). Both give,
bit for bit, the state (qpos, qvel, warm start) that one ``MjData`` stepped with ``mj_step``
has; both report, per copy, whether MuJoCo replaced a diverged state by the model's default
(a warning counter it raises). Nothing here is specific to a robot.
"""

from __future__ import annotations

import itertools
import os
from concurrent.futures import ThreadPoolExecutor

import mujoco
import numpy as np

__all__ = ["batch_available", "default_threads"]

# the warnings MuJoCo raises when it replaces a diverged state by the model's default
_BAD_STATE_WARNINGS = [
    int(mujoco.mjtWarning.mjWARN_BADQPOS),
    int(mujoco.mjtWarning.mjWARN_BADQVEL),
    int(mujoco.mjtWarning.mjWARN_BADQACC),
]
_BAD = slice(min(_BAD_STATE_WARNINGS), max(_BAD_STATE_WARNINGS) + 1)
assert _BAD.stop - _BAD.start == len(_BAD_STATE_WARNINGS)  # contiguous in mjtWarning


def batch_available() -> bool:
    """Whether the installed mujoco has ``mujoco.batch.Batch`` (mujoco ≥ 4.0.1)."""
    try:
        from mujoco import batch
    except ImportError:
        return False
    return hasattr(batch, "Batch")


def default_threads() -> int:
    """Physics threads: ``SPACERL_PHYSICS_THREADS`` when set, else the CPUs this process may use."""
    env = os.environ.get("SPACERL_PHYSICS_THREADS", "").strip()
    if env:
        try:
            n = int(env)
        except ValueError:
            raise ValueError(f"SPACERL_PHYSICS_THREADS must be a positive integer, got {env!r}") from None
        if n < 1:
            raise ValueError(f"SPACERL_PHYSICS_THREADS must be a positive integer, got {env!r}")
        return n
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # pragma: no cover - not Linux
        return max(1, os.cpu_count() or 1)


class _BatchSims:
    """``nsim`` copies of the model on ``mujoco.batch.Batch``: one C call steps them all."""

    backend = "batch"

    def __init__(self, model: mujoco.MjModel, nsim: int, nthread: int):
        from mujoco import batch

        # not persistent: an MjData per thread, loaded from each copy's state row (which holds
        # the warm start, so the result is bit-identical to one MjData per copy); a persistent
        # batch measured slower here, its 200 MjData do not stay in cache
        self._b = batch.Batch(model, nsim, nthread, persistent=False)
        self.qpos = self._b.bind("qpos")  # live views of the state rows
        self.qvel = self._b.bind("qvel")
        self.ctrl = self._b.bind("ctrl")
        self._warning = self._b.warning  # (nsim, mjNWARNING, 2): lastinfo, number
        self._error = batch.SimulationError

    def step(self) -> np.ndarray:
        """mj_step every copy with its ``ctrl``; returns the copies whose state MuJoCo found
        diverged (and replaced by the model's default)."""
        failed = None
        try:
            self._b.step()
        except self._error as exc:  # those copies kept their state; the others stepped
            failed = np.asarray(exc.ids)
        counts = self._warning[:, _BAD, 1]  # a view
        bad = counts.any(axis=1)
        if bad.any():
            counts[bad] = 0
        if failed is not None:
            bad[failed] = True
        return bad

    def reset(self, idx: np.ndarray, qpos: np.ndarray, qvel: np.ndarray) -> None:
        """``mj_resetData`` the copies ``idx`` (sorted), then set their qpos and qvel."""
        self._b.reset(idx, stage=int(mujoco.mjtStage.mjSTAGE_NONE))
        self.qpos[idx] = qpos
        self.qvel[idx] = qvel
        self._warning[idx] = 0

    def data(self, i: int, out: mujoco.MjData) -> None:
        self._b.get_data(i, out)


class _ThreadedSims:
    """The fallback: one ``MjData`` per copy, ``nthread`` threads each stepping a slice of them.

    The gathered arrays ``qpos``/``qvel``/``ctrl`` have the batch's layout; the copies' MjData
    hold the state, ``ctrl`` is copied in and ``qpos``/``qvel`` out at each step.
    """

    backend = "threads"

    def __init__(self, model: mujoco.MjModel, nsim: int, nthread: int):
        self.model = model
        self.datas = [mujoco.MjData(model) for _ in range(nsim)]
        self.qpos = np.zeros((nsim, model.nq))
        self.qvel = np.zeros((nsim, model.nv))
        self.ctrl = np.zeros((nsim, model.nu))
        self._bad = np.zeros(nsim, dtype=bool)
        nthread = max(1, min(int(nthread), nsim))
        bounds = np.linspace(0, nsim, nthread + 1).astype(int)
        self._slices = [range(a, b) for a, b in itertools.pairwise(bounds) if b > a]
        self._pool = ThreadPoolExecutor(len(self._slices)) if len(self._slices) > 1 else None

    def _step_slice(self, rows: range) -> None:
        m, datas = self.model, self.datas
        qpos, qvel, ctrl, bad = self.qpos, self.qvel, self.ctrl, self._bad
        step = mujoco.mj_step
        for i in rows:
            d = datas[i]
            d.ctrl[:] = ctrl[i]
            step(m, d)
            w = d.warning
            bad[i] = any(w[k].number for k in _BAD_STATE_WARNINGS)
            if bad[i]:
                for k in _BAD_STATE_WARNINGS:
                    w[k].number = 0
            qpos[i] = d.qpos
            qvel[i] = d.qvel

    def step(self) -> np.ndarray:
        if self._pool is None:
            for rows in self._slices:
                self._step_slice(rows)
        else:
            for f in [self._pool.submit(self._step_slice, rows) for rows in self._slices]:
                f.result()
        return self._bad.copy()

    def reset(self, idx: np.ndarray, qpos: np.ndarray, qvel: np.ndarray) -> None:
        m = self.model
        for j, i in enumerate(idx):
            d = self.datas[i]
            mujoco.mj_resetData(m, d)
            d.qpos[:] = qpos[j]
            d.qvel[:] = qvel[j]
            self.qpos[i] = d.qpos
            self.qvel[i] = d.qvel
            self.ctrl[i] = d.ctrl

    def data(self, i: int, out: mujoco.MjData) -> None:
        mujoco.mj_copyData(out, self.model, self.datas[i])

    def __del__(self):
        pool = getattr(self, "_pool", None)
        if pool is not None:
            pool.shutdown(wait=False)
