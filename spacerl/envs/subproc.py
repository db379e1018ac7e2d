"""Environments stepped in worker processes, behind the :class:`~spacerl.envs.vector.VecEnv` contract.

:class:`SubprocVecEnv` splits ``num_envs`` copies of a Gymnasium environment over ``workers``
processes (default: one per core); each worker owns a contiguous block of copies and steps
them with a :class:`~spacerl.envs.vector.SerialVecEnv`, so reset, automatic reset and the
per-episode seeds are exactly those of the serial vector: the same seeds give the same
trajectories with 1 worker or N. This is what a slow Gymnasium environment needs to use more
than one core, and what simulators that allow one instance per process (libsumo) need at all.

**A worker that dies** — killed (the OOM killer, SIGKILL), crashed, silent for longer than
``timeout`` seconds, or raising one of the exception types named in ``restart_on`` (e.g. a
simulator's "connection closed") — is replaced by a new process, which brings each of its
copies back to where it was by starting the copy's current episode again from its seed and
replaying the actions taken in it so far (the parent keeps them); then the step is sent
again. One warning line goes to stderr; the batch, and the run, lose nothing. This needs
environments that are deterministic given their seed and actions (Gymnasium's contract). After
``max_restarts`` consecutive failures of one call the error is raised.

Any other exception inside a worker (a bug, an environment that reports no cost) is raised in
the parent with the worker's traceback, not retried.

:meth:`SubprocVecEnv.call_in_workers` runs a function of the caller's in every worker, on the
worker's copies (SB3's ``env_method`` generalised): the sampler samples a whole batch there
(:func:`spacerl.sampling.rollout_in_workers`). This module knows environments only; what is
sent to a worker and how it acts is the caller's.
"""

from __future__ import annotations

import multiprocessing as mp
import os
import sys
import time
import traceback
from typing import Any, Callable, Sequence

import gymnasium as gym
import numpy as np

from spacerl.envs.vector import SerialVecEnv, VecEnv, VecStep
from spacerl.errors import SpaceRLError

__all__ = ["SubprocVecEnv", "WorkerDied"]


class WorkerDied(RuntimeError):
    """A worker process ended, stopped answering, or raised a restartable error."""


def _worker(conn, env_fn: Callable[[], gym.Env], n: int, restart_on: tuple[str, ...],
            parent: tuple[int, bool] | None = None) -> None:
    """The loop of one worker process: commands in, results out, over ``conn``. ``parent``:
    (the parent's pid, whether it started us from its main thread): the worker ends when the
    parent dies, however it dies (:func:`spacerl.procs.die_with_parent`)."""
    if parent is not None:
        from spacerl.procs import die_with_parent

        die_with_parent(parent[0], pdeathsig=parent[1])
    try:
        vec = SerialVecEnv([env_fn] * n)
        while True:
            cmd, arg = conn.recv()
            try:
                if cmd == "step":
                    s = vec.step(arg)
                    out = (s.obs, s.reward, s.cost, s.terminated, s.truncated, s.final_obs)
                elif cmd == "reset":
                    out = vec.reset(arg)
                elif cmd == "replay":
                    out = vec.replay(*arg)
                elif cmd == "call":
                    fn, fn_args = arg
                    out = fn(vec, _heartbeat(conn), *fn_args)
                elif cmd == "spaces":
                    out = (vec.observation_space, vec.action_space, vec.horizon)
                elif cmd == "pid":
                    out = os.getpid()
                elif cmd == "close":
                    vec.close()
                    conn.send(("ok", None))
                    return
                else:
                    raise ValueError(f"unknown command {cmd!r}")
            except Exception as exc:  # reported to the parent, which decides
                kind = "restart" if type(exc).__name__ in restart_on else "error"
                conn.send((kind, (type(exc).__name__, str(exc), traceback.format_exc())))
                continue
            conn.send(("ok", out))
    except (EOFError, KeyboardInterrupt, BrokenPipeError):
        return
    except Exception as exc:  # the environments could not even be made
        try:
            conn.send(("error", (type(exc).__name__, str(exc), traceback.format_exc())))
        except (BrokenPipeError, OSError):
            pass


def _heartbeat(conn) -> Callable[[], None]:
    """A function for a long call in a worker to call often: it tells the parent every
    :data:`HEARTBEAT` seconds that the worker is alive (so a call may outlast ``timeout``)."""
    last = [time.monotonic()]

    def beat() -> None:
        now = time.monotonic()
        if now - last[0] > HEARTBEAT:
            conn.send(("alive", None))
            last[0] = now

    return beat


def _warn(line: str) -> None:
    """One line on stderr, on a line of its own even under a progress bar (tqdm's write)."""
    try:
        from tqdm import tqdm

        tqdm.write(line, file=sys.stderr)
    except ImportError:
        print(line, file=sys.stderr, flush=True)


#: seconds between a rolling-out worker's "still alive" messages
HEARTBEAT = 2.0


class _Worker:
    def __init__(self, ctx, env_fn, copies: np.ndarray, restart_on: tuple[str, ...]):
        self.copies = copies
        from spacerl.procs import started_from_main_thread

        self.conn, child = ctx.Pipe()
        parent = (os.getpid(), started_from_main_thread())
        self.process = ctx.Process(target=_worker, args=(child, env_fn, len(copies), restart_on, parent), daemon=True)
        self.process.start()
        child.close()

    def send(self, cmd: str, arg: Any = None) -> None:
        try:
            self.conn.send((cmd, arg))
        except (BrokenPipeError, OSError, EOFError) as exc:
            raise WorkerDied(f"pipe closed ({exc})") from None

    def recv(self, timeout: float) -> Any:
        try:
            while True:
                if not self.conn.poll(timeout):
                    raise WorkerDied(f"no answer within {timeout:g} s")
                status, out = self.conn.recv()
                if status != "alive":  # a heartbeat of a long command: wait on
                    break
        except (EOFError, BrokenPipeError, OSError, ConnectionResetError) as exc:
            code = self.process.exitcode
            raise WorkerDied(f"process ended (exit code {code})" if code is not None else f"pipe closed ({exc})") from None
        if status == "restart":
            name, msg, _ = out
            raise WorkerDied(f"{name}: {msg}")
        if status == "error":
            name, msg, tb = out
            if name == "SpaceRLError":  # a user-facing error (e.g. no cost reported): its message says it all
                raise SpaceRLError(msg)
            raise SpaceRLError(f"an environment worker failed with {name}: {msg}\n--- worker traceback ---\n{tb.rstrip()}")
        return out

    def kill(self) -> None:
        if self.process.is_alive():
            self.process.kill()
        self.process.join(timeout=5)
        self.conn.close()


class SubprocVecEnv(VecEnv):
    """``num_envs`` copies of ``env_fn()`` stepped in ``workers`` processes (see the module docstring).

    Args:
        env_fn: makes one environment; under the ``spawn`` start method it must be picklable
            (``functools.partial(gymnasium.make, id)`` is); under ``fork`` (Linux) anything.
        num_envs: copies in all.
        workers: processes (default: ``os.cpu_count()``, at most ``num_envs``).
        timeout: seconds a worker may take to answer one command before it counts as dead.
        restart_on: names of exception types that count as a dead worker (simulator crashes).
        max_restarts: consecutive failed attempts of one command before giving up.
    """

    def __init__(self, env_fn: Callable[[], gym.Env], num_envs: int, workers: int | None = None,
                 timeout: float = 120.0, restart_on: Sequence[str] = (), max_restarts: int = 3,
                 start_method: str | None = None):
        if num_envs < 1:
            raise ValueError(f"num_envs must be positive, got {num_envs}")
        self.num_envs = int(num_envs)
        n_workers = max(1, min(int(workers or os.cpu_count() or 1), self.num_envs))
        if start_method is None:
            start_method = "fork" if "fork" in mp.get_all_start_methods() else "spawn"
        self._ctx = mp.get_context(start_method)
        self._env_fn = env_fn
        self._restart_on = tuple(restart_on)
        self.timeout = float(timeout)
        self.max_restarts = int(max_restarts)
        self.restarts = 0
        self._blocks = np.array_split(np.arange(self.num_envs), n_workers)
        self._workers = [self._spawn(b) for b in self._blocks]
        self.observation_space, self.action_space, self.horizon = self._call(0, "spaces")
        self._seeds: list[int] | None = None
        self._episode = np.zeros(self.num_envs, dtype=np.int64)
        self._history: list[list[np.ndarray]] = [[] for _ in range(self.num_envs)]

    @property
    def num_workers(self) -> int:
        return len(self._workers)

    def worker_pids(self) -> list[int]:
        return [w.process.pid for w in self._workers]

    def _spawn(self, copies: np.ndarray) -> _Worker:
        return _Worker(self._ctx, self._env_fn, copies, self._restart_on)

    # --- fault tolerance ------------------------------------------------------------------
    def _restart(self, w: int, why: str) -> None:
        """Replace worker ``w`` and bring its copies back to their current state."""
        old = self._workers[w]
        old.kill()
        self.restarts += 1
        copies = old.copies
        which = f"copy {copies[0]}" if len(copies) == 1 else f"copies {copies[0]}–{copies[-1]}"
        _warn(f"warning: environment worker {w} ({which}) died ({why}); restarted, its episodes replayed from "
              "their seeds")
        new = self._spawn(copies)
        self._workers[w] = new
        if self._seeds is not None:
            seeds = [self._seeds[i] for i in copies]
            episodes = [int(self._episode[i]) for i in copies]
            history = [list(self._history[i]) for i in copies]
            new.send("replay", (seeds, episodes, history))
            new.recv(self.timeout)

    def _gather(self, ws: Sequence[int], cmd: str, args: Sequence[Any]) -> list[Any]:
        """Send ``cmd`` with ``args[j]`` to workers ``ws[j]`` (in parallel), collect the answers;
        a dead worker is restarted and asked again."""
        out: list[Any] = [None] * len(ws)
        for j, w in enumerate(ws):
            try:
                self._workers[w].send(cmd, args[j])
            except WorkerDied:
                pass  # found dead when its answer is read
        for j, w in enumerate(ws):
            failures, why = 0, None
            while True:
                try:
                    if why is not None:  # the last attempt failed: a new worker, then the command again
                        self._restart(w, why)
                        self._workers[w].send(cmd, args[j])
                        why = None
                    out[j] = self._workers[w].recv(self.timeout)
                    break
                except WorkerDied as exc:
                    failures += 1
                    if failures > self.max_restarts:
                        raise SpaceRLError(f"environment worker {w} failed {failures} times in a row: {exc}") from None
                    why = str(exc)
        return out

    def _call(self, w: int, cmd: str, arg: Any = None) -> Any:
        return self._gather([w], cmd, [arg])[0]

    # --- the VecEnv contract --------------------------------------------------------------
    def reset(self, seeds: Sequence[int]) -> np.ndarray:
        if len(seeds) != self.num_envs:
            raise ValueError(f"reset() got {len(seeds)} seeds for {self.num_envs} environments")
        self._seeds = [int(s) for s in seeds]
        self._episode[:] = 0
        self._history = [[] for _ in range(self.num_envs)]
        parts = self._gather(range(self.num_workers), "reset", [[self._seeds[i] for i in b] for b in self._blocks])
        return np.concatenate(parts)

    def step(self, actions: np.ndarray) -> VecStep:
        if self._seeds is None:
            raise RuntimeError("call reset(seeds) before step()")
        actions = np.asarray(actions)
        if len(actions) != self.num_envs:
            raise ValueError(f"step() got {len(actions)} actions for {self.num_envs} environments")
        parts = self._gather(range(self.num_workers), "step", [actions[b] for b in self._blocks])
        obs, reward, cost, terminated, truncated, final_obs = (np.concatenate(x) for x in zip(*parts))
        done = terminated | truncated
        for i in range(self.num_envs):
            if done[i]:
                self._episode[i] += 1
                self._history[i] = []
            else:
                self._history[i].append(np.array(actions[i]))
        return VecStep(obs, reward, cost, terminated, truncated, final_obs)

    @property
    def blocks(self) -> list[np.ndarray]:
        """The copies of each worker, in worker order (contiguous blocks)."""
        return list(self._blocks)

    def call_in_workers(self, fn: Callable[..., Any], args: Sequence[tuple]) -> list[Any]:
        """``fn(vec, heartbeat, *args[w])`` in each worker ``w``, on the
        :class:`~spacerl.envs.vector.SerialVecEnv` of its copies (:attr:`blocks`); returns the
        results in worker order. ``fn`` must pickle (a module-level function) and should call
        ``heartbeat()`` often when it runs long. A worker that dies is restarted and asked again
        (so ``fn`` must give the same result when run again from the start). Afterwards the
        copies must be reset before :meth:`step`.
        """
        if len(args) != self.num_workers:
            raise ValueError(f"call_in_workers() needs the arguments of each of the {self.num_workers} workers")
        self._seeds = None  # the copies' episodes are the call's; step() needs a reset first
        return self._gather(range(self.num_workers), "call", [(fn, tuple(a)) for a in args])

    def close(self) -> None:
        for w in self._workers:
            try:
                w.send("close")
                w.recv(5.0)
            except (WorkerDied, SpaceRLError):
                pass
            w.kill()
        self._workers = []

    def __del__(self):
        if getattr(self, "_workers", None):
            for w in self._workers:
                if w.process.is_alive():
                    w.process.kill()
