"""What is left of a grid in an output directory: each run's state, and its time at the seconds per
update measured there (``spacerl experiment ... --out DIR --dry-run``; scripts/grid_left.py for a
whole grid script).

A run's estimate is its remaining updates times a measured median ``update_seconds``: its own
(a started run), else that of the directory's other runs of the same task, algorithm and batch size,
else of the same task and batch size. Each measurement is the machine's and load of the session
that made it, so the estimate is that and nothing more; a run with no such measurement has none.
"""

from __future__ import annotations

import csv
import json
import statistics
from dataclasses import dataclass
from pathlib import Path
from typing import Iterable, Sequence

from spacerl.experiments.grids import RunSpec
from spacerl.io import read_csv
from spacerl.rundir import CONFIG, PROGRESS, run_status


@dataclass(frozen=True)
class RunLeft:
    """One run of a grid: ``status`` done, partial (``at`` its checkpoint's update) or new;
    ``seconds`` its estimated remaining time (``None``: nothing measured to estimate from)."""

    run_id: str
    status: str
    at: int
    updates: int
    seconds: float | None


def _median_update_seconds(run_dir: Path) -> float | None:
    try:
        rows = read_csv(run_dir / PROGRESS)
    except (OSError, UnicodeDecodeError, ValueError, csv.Error):
        return None
    values = []
    for r in rows:
        try:
            v = float(r.get("update_seconds") or "nan")
        except ValueError:
            continue
        if v > 0:
            values.append(v)
    return statistics.median(values) if values else None


def measured_seconds(runs_dir: Path) -> dict[tuple, list[float]]:
    """Median seconds per update of every run in ``runs_dir`` with a measurement, keyed both by
    (task, algo, batch_size) and by (task, batch_size)."""
    out: dict[tuple, list[float]] = {}
    if not runs_dir.is_dir():
        return out
    for run_dir in sorted(p for p in runs_dir.iterdir() if p.is_dir()):
        try:
            data = json.loads((run_dir / CONFIG).read_text())
            config = data.get("config", data)
            task, algo, batch = config["task"], config["algo"], int(config["batch_size"])
        except (OSError, ValueError, KeyError, TypeError, AttributeError):
            continue
        seconds = _median_update_seconds(run_dir)
        if seconds is not None:
            out.setdefault((task, algo, batch), []).append(seconds)
            out.setdefault((task, batch), []).append(seconds)
    return out


def runs_left(out_dir: str | Path, specs: Iterable[RunSpec], measured: dict | None = None) -> list[RunLeft]:
    """The state and estimated remaining time of each of ``specs`` in ``out_dir`` (``measured``:
    :func:`measured_seconds` of its runs, read once by a caller that asks for many grids)."""
    from spacerl.checkpoint import checkpoint_update
    from spacerl.rundir import CHECKPOINT

    runs_dir = Path(out_dir) / "runs"
    if measured is None:
        measured = measured_seconds(runs_dir)
    left = []
    for s in specs:
        run_dir = runs_dir / s.run_id
        status = run_status(run_dir, s.updates)
        at = s.updates if status == "done" else (checkpoint_update(run_dir / CHECKPOINT) or 0)
        if status == "new":
            at = 0
        batch = int(s.settings["batch_size"])
        per_update = _median_update_seconds(run_dir) if status == "partial" else None
        if per_update is None:
            pool = measured.get((s.task, s.algo, batch)) or measured.get((s.task, batch))
            per_update = statistics.median(pool) if pool else None
        seconds = 0.0 if status == "done" else (None if per_update is None else per_update * (s.updates - at))
        left.append(RunLeft(s.run_id, status, at, s.updates, seconds))
    return left


def hours(seconds: float) -> str:
    return f"{seconds / 60:.0f} min" if seconds < 5400 else f"{seconds / 3600:.1f} h"


def describe(run: RunLeft) -> str:
    """`` [done]``, `` [at update 173: about 1.2 h left]``, `` [new: about 1.9 h]`` or `` [new]``."""
    if run.status == "done":
        return " [done]"
    est = "" if run.seconds is None else f"about {hours(run.seconds)}"
    if run.status == "partial":
        return f" [at update {run.at}" + (f": {est} left]" if est else "]")
    return " [new" + (f": {est}]" if est else "]")


def summary(left: Sequence[RunLeft], out_dir: str | Path) -> str:
    """One line: how many runs are done, started and new, and the estimated core-hours left."""
    done = sum(r.status == "done" for r in left)
    started = sum(r.status == "partial" for r in left)
    new = len(left) - done - started
    todo = [r for r in left if r.status != "done"]
    known = [r.seconds for r in todo if r.seconds is not None]
    text = f"{len(left)} runs: {done} done, {started} started, {new} to start"
    if todo:
        text += (f"; about {sum(known) / 3600:.1f} core-hours left at the seconds per update measured in {out_dir}"
                 if known else "; no measurement to estimate their time from")
        if known and len(known) < len(todo):
            n = len(todo) - len(known)
            text += f" ({n} run{'s' if n != 1 else ''} with no measurement left out)"
    return text
