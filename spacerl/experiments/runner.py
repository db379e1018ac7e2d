"""Running a grid: each run is an ordinary run directory, executed on a process pool or on Ray.

Runs are resumable units: a finished run (``progress.csv`` has its updates) is skipped, an
interrupted one continues from its checkpoint, so the same command can be repeated after a
crash or on more machines. With Ray, the output directory must be visible to every node
(a shared filesystem); each run is one Ray task.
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

RUNS = "runs"


def run_status(run_dir: Path, updates: int) -> str:
    """``"done"``, ``"partial"`` (has a checkpoint to resume) or ``"new"``."""
    from spacerl.io import read_csv

    if (run_dir / "checkpoint.safetensors").is_file() and (run_dir / "progress.csv").is_file():
        try:
            n = len(read_csv(run_dir / "progress.csv"))
        except OSError:
            n = 0
        return "done" if n >= updates else "partial"
    return "new"


def execute_run(spec: dict, out_dir: str, torch_threads: int = 1) -> dict:
    """Run (or resume, or skip) one run; the unit of work sent to a pool worker or a Ray task."""
    import shutil

    import spacerl
    from spacerl.experiments.grids import RunSpec

    spec_obj = RunSpec(**spec)
    run_dir = Path(out_dir) / RUNS / spec_obj.run_id
    status = run_status(run_dir, spec_obj.updates)
    start = time.time()
    if status == "done":
        return {"run_id": spec_obj.run_id, "status": "skipped", "seconds": 0.0}
    if status == "new" and run_dir.exists():
        shutil.rmtree(run_dir)  # started but never checkpointed: nothing to keep
    settings = spec_obj.train_settings()
    updates = settings.pop("updates")
    if status == "partial":
        spacerl.train(run_dir=run_dir, resume=True, updates=updates, progress=False)
    else:
        spacerl.train(spec_obj.task, run_dir=run_dir, updates=updates, progress=False, torch_threads=torch_threads,
                      **settings)
    return {"run_id": spec_obj.run_id, "status": "resumed" if status == "partial" else "ran",
            "seconds": time.time() - start}


def threads_per_run(workers: int) -> int:
    """Torch threads per run so that ``workers`` parallel runs share this machine's cores."""
    return max(1, (os.cpu_count() or 1) // workers)


def _progress(total: int, already: int, desc: str):
    from tqdm import tqdm

    return tqdm(total=total, initial=already, desc=desc, unit="run", dynamic_ncols=True)


def run_local(specs: Sequence[RunSpec], out_dir: Path, workers: int | None = None,
              on_done: Callable[[dict], None] | None = None, desc: str = "runs") -> list[dict]:
    """Every run on a pool of ``workers`` processes (default: one per core)."""
    import multiprocessing as mp

    todo = [s for s in specs if run_status(out_dir / RUNS / s.run_id, s.updates) != "done"]
    results = [{"run_id": s.run_id, "status": "skipped", "seconds": 0.0} for s in specs if s not in todo]
    workers = workers or os.cpu_count() or 1
    threads = threads_per_run(workers)
    bar = _progress(len(specs), len(specs) - len(todo), desc)
    try:
        if todo:
            with ProcessPoolExecutor(max_workers=min(workers, len(todo)), mp_context=mp.get_context("spawn")) as pool:
                pending = {pool.submit(execute_run, asdict(s), str(out_dir), threads) for s in todo}
                while pending:
                    finished, pending = wait(pending, return_when=FIRST_COMPLETED)
                    for fut in finished:
                        res = fut.result()
                        results.append(res)
                        bar.update(1)
                        if on_done:
                            on_done(res)
    finally:
        bar.close()
    return results


def run_ray(specs: Sequence[RunSpec], out_dir: Path, address: str | None = None, workers: int | None = None,
            on_done: Callable[[dict], None] | None = None, desc: str = "runs") -> list[dict]:
    """Every run as a Ray task, on a local Ray instance or the cluster at ``address``."""
    try:
        import ray
    except ImportError:
        raise SpaceRLError("the ray executor needs Ray: pip install 'spacerl[ray]'") from None

    todo = [s for s in specs if run_status(out_dir / RUNS / s.run_id, s.updates) != "done"]
    results = [{"run_id": s.run_id, "status": "skipped", "seconds": 0.0} for s in specs if s not in todo]
    started_here = not ray.is_initialized()
    if started_here:
        kwargs = dict(address=address) if address else dict(num_cpus=workers or os.cpu_count())
        try:
            ray.init(include_dashboard=False, log_to_driver=False, **kwargs)
        except (ConnectionError, RuntimeError, ValueError) as exc:
            raise SpaceRLError(f"cannot start or reach Ray{' at ' + address if address else ''}: {exc}") from None
    remote = ray.remote(num_cpus=1)(execute_run)
    bar = _progress(len(specs), len(specs) - len(todo), desc)
    try:
        pending = [remote.remote(asdict(s), str(out_dir.resolve())) for s in todo]
        while pending:
            finished, pending = ray.wait(pending, num_returns=1)
            for ref in finished:
                res = ray.get(ref)
                results.append(res)
                bar.update(1)
                if on_done:
                    on_done(res)
    finally:
        bar.close()
        if started_here:
            ray.shutdown()
    return results
