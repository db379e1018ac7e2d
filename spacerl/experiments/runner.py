"""Running a grid: each run is an ordinary run directory, executed on a process pool or on Ray.

Runs are resumable units: a finished run (its checkpoint is at the last update) is skipped,
an interrupted one continues from its checkpoint, so the same command can be repeated after
a crash or on more machines; a lock file next to each run directory keeps two workers from
running the same run at once. With Ray, the output directory must be visible to every node
(a shared filesystem); each run is one Ray task.

**A sweep survives its runs.** A worker process that dies (the OOM killer, SIGKILL, a crashing
simulator) is replaced and its run resumed from its last checkpoint, up to ``retries`` times
per run; a run that raises an error is not retried (it would fail again): it is recorded with
its error and the path of its log, and the rest of the sweep goes on. Each run's stdout and
stderr go to ``run.log`` in its run directory. :func:`sweep_summary` says at the end what ran,
what was resumed or retried and what failed.
"""

from __future__ import annotations

import os
import time
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from dataclasses import asdict
from pathlib import Path
from typing import Callable, Sequence

from spacerl.errors import SpaceRLError
from spacerl.experiments.grids import RunSpec
from spacerl.procs import die_with_parent
from spacerl.rundir import LOG, lock_path, run_status

RUNS = "runs"


class RunLock:
    """An exclusive claim on a run directory, so that two workers (or machines sharing the output
    directory) never run the same run at once. The holder refreshes it after every update; a
    lock not refreshed for ``stale_seconds`` is taken over (its holder died)."""

    def __init__(self, run_dir: Path, stale_seconds: float = 900.0):
        self.path = lock_path(run_dir)
        self.stale_seconds = stale_seconds

    def acquire(self) -> bool:
        import socket

        self.path.parent.mkdir(parents=True, exist_ok=True)
        for _ in range(2):
            try:
                fd = os.open(self.path, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644)
            except FileExistsError:
                try:
                    age = time.time() - self.path.stat().st_mtime
                    holder = self.path.read_text().split()
                except (FileNotFoundError, UnicodeDecodeError):
                    continue
                if age < self.stale_seconds and self._alive(holder):
                    return False
                try:  # stale: its holder is gone
                    self.path.unlink()
                except FileNotFoundError:
                    pass
                continue
            with os.fdopen(fd, "w") as f:
                f.write(f"{socket.gethostname()} {os.getpid()}\n")
            return True
        return False

    @staticmethod
    def _alive(holder: list[str]) -> bool:
        """False only when the holder is a process of this machine that no longer exists."""
        import socket

        if len(holder) != 2 or holder[0] != socket.gethostname() or not holder[1].isdigit():
            return True
        try:
            os.kill(int(holder[1]), 0)
        except ProcessLookupError:
            return False
        except PermissionError:
            return True
        return True

    def refresh(self, *_):
        try:
            os.utime(self.path)
        except FileNotFoundError:
            pass

    def release(self):
        try:
            self.path.unlink()
        except FileNotFoundError:
            pass


class _LogTo:
    """Send this process's stdout and stderr (Python's and the C level's) to a file, appending."""

    def __init__(self, path: Path):
        self.path = path

    def __enter__(self):
        import sys

        sys.stdout.flush()
        sys.stderr.flush()
        self.file = open(self.path, "a", buffering=1)
        self.saved = [os.dup(1), os.dup(2)]
        os.dup2(self.file.fileno(), 1)
        os.dup2(self.file.fileno(), 2)
        return self.file

    def __exit__(self, *exc):
        import sys

        sys.stdout.flush()
        sys.stderr.flush()
        for fd, saved in zip((1, 2), self.saved):
            os.dup2(saved, fd)
            os.close(saved)
        self.file.close()


def execute_run(spec: dict, out_dir: str, torch_threads: int = 1) -> dict:
    """Run (or resume, or skip) one run; the unit of work sent to a pool worker or a Ray task.

    Returns ``{"run_id", "status", "seconds"}`` with status ``skipped``, ``busy``, ``ran``,
    ``resumed`` or ``failed`` (then also ``error`` and ``log``): an error inside the run is
    reported, not raised, so that it never takes the sweep down.
    """
    import shutil
    import traceback

    import spacerl
    from spacerl.experiments.grids import RunSpec

    spec_obj = RunSpec(**spec)
    run_dir = Path(out_dir) / RUNS / spec_obj.run_id
    if run_status(run_dir, spec_obj.updates) == "done":
        return {"run_id": spec_obj.run_id, "status": "skipped", "seconds": 0.0}
    lock = RunLock(run_dir)
    if not lock.acquire():
        return {"run_id": spec_obj.run_id, "status": "busy", "seconds": 0.0}
    log = run_dir / LOG
    try:
        status = run_status(run_dir, spec_obj.updates)  # again, now that the run is ours
        start = time.time()
        if status == "done":
            return {"run_id": spec_obj.run_id, "status": "skipped", "seconds": 0.0}
        if status == "new" and run_dir.exists():
            shutil.rmtree(run_dir)  # started but never checkpointed: nothing to keep
        run_dir.mkdir(parents=True, exist_ok=True)
        settings = spec_obj.train_settings()
        updates = settings.pop("updates")
        with _LogTo(log) as f:
            print(f"--- {time.strftime('%Y-%m-%d %H:%M:%S')} pid {os.getpid()}: "
                  f"{'resuming' if status == 'partial' else 'starting'} {spec_obj.run_id}", file=f)
            try:
                if status == "partial":
                    # the sweep's thread count only where the environment asks for one (OMP_NUM_THREADS):
                    # otherwise the run keeps the count it was trained with, and so its exact numbers
                    spacerl.train(run_dir=run_dir, resume=True, updates=updates, progress=False,
                                  on_update=lock.refresh, **_requested_threads())
                else:
                    spacerl.train(spec_obj.task, run_dir=run_dir, updates=updates, progress=False,
                                  torch_threads=torch_threads, on_update=lock.refresh, **settings)
            except Exception as exc:  # recorded, not raised: the sweep goes on
                traceback.print_exc(file=f)
                return {"run_id": spec_obj.run_id, "status": "failed", "seconds": time.time() - start,
                        "error": f"{type(exc).__name__}: {exc}".splitlines()[0], "log": str(log)}
        return {"run_id": spec_obj.run_id, "status": "resumed" if status == "partial" else "ran",
                "seconds": time.time() - start}
    finally:
        lock.release()


def _requested_threads() -> dict:
    """``{"torch_threads": N}`` where OMP_NUM_THREADS (or MKL_NUM_THREADS) asks for N threads, else {}."""
    from spacerl.trainer import THREAD_ENV_VARS

    for var in THREAD_ENV_VARS:
        value = os.environ.get(var, "").strip()
        if value.isdigit() and int(value) > 0:
            return {"torch_threads": int(value)}
    return {}


def threads_per_run(workers: int) -> int:
    """Torch threads per run: what OMP_NUM_THREADS (or MKL_NUM_THREADS) asks for where it is set
    (results/chains.sh runs two one-worker sweeps side by side at OMP_NUM_THREADS=1), else a share
    of this machine's cores for each of ``workers`` parallel runs.

    (The environment was once ignored here: two such sweeps ran two torch threads per run on two
    cores, and OpenMP's barriers waiting on a descheduled thread made point gather's updates
    10–80× slower whenever a third process ran, docs/benchmarks.md.)
    """
    return _requested_threads().get("torch_threads") or max(1, (os.cpu_count() or 1) // workers)


def _progress(total: int, already: int, desc: str):
    from tqdm import tqdm

    return tqdm(total=total, initial=already, desc=desc, unit="run", dynamic_ncols=True)


def _pending(specs: Sequence[RunSpec], out_dir: Path) -> tuple[list[RunSpec], list[dict]]:
    """The runs still to do, and the results of those already finished."""
    todo = [s for s in specs if run_status(out_dir / RUNS / s.run_id, s.updates) != "done"]
    skipped = [{"run_id": s.run_id, "status": "skipped", "seconds": 0.0} for s in specs if s not in todo]
    return todo, skipped


def _finished(result: dict, results: list, bar, on_done) -> None:
    results.append(result)
    bar.update(1)
    if on_done:
        on_done(result)


def run_local(specs: Sequence[RunSpec], out_dir: Path, workers: int | None = None,
              on_done: Callable[[dict], None] | None = None, desc: str = "runs", retries: int = 2) -> list[dict]:
    """Every run on a pool of ``workers`` processes (default: one per core).

    When a worker dies, the pool is replaced and every run it broke is submitted again (it
    resumes from its checkpoint), at most ``retries`` times per run; a run lost more often
    is recorded as failed. Results carry ``retries`` (how often the run was resubmitted).
    """
    import multiprocessing as mp
    from concurrent.futures.process import BrokenProcessPool

    todo, results = _pending(specs, out_dir)
    workers = workers or os.cpu_count() or 1
    threads = threads_per_run(workers)
    tries = {s.run_id: 0 for s in todo}
    bar = _progress(len(specs), len(results), desc)
    try:
        while todo:
            broken: list[RunSpec] = []
            # a pool process ends with this one, however it dies (its environment workers with it);
            # no PR_SET_PDEATHSIG: the pool may start processes from its own thread
            with ProcessPoolExecutor(max_workers=min(workers, len(todo)), mp_context=mp.get_context("spawn"),
                                     initializer=die_with_parent, initargs=(os.getpid(), False)) as pool:
                pending = {pool.submit(execute_run, asdict(s), str(out_dir), threads): s for s in todo}
                while pending:
                    finished, _ = wait(pending, return_when=FIRST_COMPLETED)
                    for fut in finished:
                        spec = pending.pop(fut)
                        try:
                            result = fut.result()
                        except BrokenProcessPool:
                            broken.append(spec)
                            continue
                        result["retries"] = tries[spec.run_id]
                        _finished(result, results, bar, on_done)
            todo = []
            for spec in broken:  # the pool lost a worker: every run it broke goes again
                tries[spec.run_id] += 1
                if tries[spec.run_id] > retries:
                    result = {"run_id": spec.run_id, "status": "failed", "seconds": 0.0, "retries": retries,
                              "error": f"its worker process died {retries + 1} times",
                              "log": str(out_dir / RUNS / spec.run_id / LOG)}
                    _finished(result, results, bar, on_done)
                else:
                    todo.append(spec)
            if broken:
                import sys

                bar.write(f"warning: a worker process died; {len(todo)} run(s) resubmitted (they resume from their "
                          "checkpoints)", file=sys.stderr)
    finally:
        bar.close()
    return results


def sweep_summary(results: Sequence[dict]) -> tuple[str, bool]:
    """A few lines on what a sweep did, and whether every run ended well."""
    by = {}
    for r in results:
        by.setdefault(r["status"], []).append(r)
    counts = ", ".join(f"{len(by[k])} {k}" for k in ("ran", "resumed", "skipped", "busy", "failed") if k in by)
    retried = [r for r in results if r.get("retries")]
    lines = [f"{len(results)} runs: {counts}" + (f"; {len(retried)} retried after a lost worker" if retried else "")]
    for r in by.get("busy", []):
        lines.append(f"  busy (another worker holds its lock): {r['run_id']}")
    for r in by.get("failed", []):
        lines.append(f"  FAILED {r['run_id']}: {r.get('error', '?')} (log: {r.get('log', '-')})")
    return "\n".join(lines), not by.get("failed")


def run_ray(specs: Sequence[RunSpec], out_dir: Path, address: str | None = None, workers: int | None = None,
            on_done: Callable[[dict], None] | None = None, desc: str = "runs", retries: int = 2) -> list[dict]:
    """Every run as a Ray task, on a local Ray instance or the cluster at ``address``.

    A task whose worker or node is lost is retried by Ray (``max_retries=retries``) and resumes
    from its checkpoint on the shared filesystem; a run that still cannot finish is recorded as
    failed, as are runs whose training raised (those are not retried).
    """
    try:
        import ray
    except ImportError:
        raise SpaceRLError("the ray executor needs Ray: pip install 'spacerl[ray]'") from None

    todo, results = _pending(specs, out_dir)
    started_here = not ray.is_initialized()
    if started_here:
        kwargs = dict(address=address) if address else dict(num_cpus=workers or os.cpu_count())
        try:
            ray.init(include_dashboard=False, log_to_driver=False, **kwargs)
        except (ConnectionError, RuntimeError, ValueError) as exc:
            raise SpaceRLError(f"cannot start or reach Ray{' at ' + address if address else ''}: {exc}") from None
    remote = ray.remote(num_cpus=1, max_retries=retries, retry_exceptions=False)(execute_run)
    bar = _progress(len(specs), len(results), desc)
    try:
        refs = {remote.remote(asdict(s), str(out_dir.resolve())): s for s in todo}
        pending = list(refs)
        while pending:
            finished, pending = ray.wait(pending, num_returns=1)
            for ref in finished:
                spec = refs[ref]
                try:
                    result = ray.get(ref)
                except ray.exceptions.RayError as exc:  # lost more often than Ray retries
                    result = {"run_id": spec.run_id, "status": "failed", "seconds": 0.0,
                              "error": f"{type(exc).__name__} after {retries} retries: {str(exc).splitlines()[0]}",
                              "log": str(out_dir / RUNS / spec.run_id / LOG)}
                _finished(result, results, bar, on_done)
    finally:
        bar.close()
        if started_here:
            ray.shutdown()
    return results
