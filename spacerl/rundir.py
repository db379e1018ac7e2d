"""A run directory: the names of the files a run writes, and how to read a run back.

One run of ``spacerl train`` (or of an experiment's grid) is one directory::

    config.json              the resolved TrainConfig, the sampling it chose, its logging choice
    progress.csv             one row per policy update (rewritten atomically after each)
    checkpoint.safetensors   the state to resume from (checkpoint.prev.safetensors: the one before)
    policy.safetensors       the final policy, written when the run ends
    tb/                      TensorBoard events (unless --no-tensorboard)
    run.log                  stdout and stderr of a run inside an experiment's grid

and, beside it, ``DIR.lock`` while a grid's worker holds the run. Every module that opens one of
these files takes its name from here.
"""

from __future__ import annotations

import json
import shlex
from pathlib import Path

from spacerl.errors import SpaceRLError

CONFIG = "config.json"
PROGRESS = "progress.csv"
CHECKPOINT = "checkpoint.safetensors"
POLICY_FILE = "policy.safetensors"
TENSORBOARD = "tb"
LOG = "run.log"
LOCK_SUFFIX = ".lock"
#: the ``--set`` settings a baseline's training run was started with (spacerl baseline train)
BASELINE_SETTINGS = "baseline_settings.json"

#: The progress columns :func:`read_run` requires (those the plots and reports draw).
REQUIRED_COLUMNS = ("update", "return_discounted", "cost", "divergence", "cumulative_cost")


def lock_path(run_dir: str | Path) -> Path:
    """The lock file of ``run_dir``: ``DIR.lock``, beside the directory (not inside: it is claimed first)."""
    run_dir = Path(run_dir)
    return run_dir.with_name(run_dir.name + LOCK_SUFFIX)


def policy_path(run_dir: str | Path) -> Path:
    """The policy of a run directory: its final policy, else its last checkpoint (while it runs);
    the checkpoint's path is returned even when neither exists."""
    run_dir = Path(run_dir)
    final = run_dir / POLICY_FILE
    return final if final.is_file() else run_dir / CHECKPOINT


def read_config(run_dir: str | Path):
    """The :class:`~spacerl.config.TrainConfig` of a run directory, checked as when it was built."""
    from spacerl.config import TrainConfig

    path = Path(run_dir) / CONFIG
    if not path.is_file():
        raise SpaceRLError(f"{run_dir} is not a spacerl run directory (no {CONFIG})")
    try:
        data = json.loads(path.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise SpaceRLError(f"malformed config {path}: {exc}") from None
    if isinstance(data, dict):
        data = data.get("config", data)
    return TrainConfig.from_dict(data)


def read_run_file(run_dir: str | Path) -> dict:
    """The whole of ``config.json`` (``config``, ``sampling``, ``logging``), ``{}`` if unreadable."""
    try:
        data = json.loads((Path(run_dir) / CONFIG).read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError):
        return {}
    return data if isinstance(data, dict) else {}


def read_run(run_dir: str | Path) -> tuple[dict, list[dict]]:
    """(config, progress rows as floats where numeric) of one run directory, for plots and reports:
    the config as the raw dict of ``config.json`` (``{}`` when absent), unchecked."""
    import csv

    from spacerl.io import read_csv

    run_dir = Path(run_dir)
    progress = run_dir / PROGRESS
    if not progress.is_file():
        raise SpaceRLError(f"{run_dir} has no {PROGRESS}: is it a spacerl run directory?")
    config = {}
    if (run_dir / CONFIG).is_file():
        try:
            data = json.loads((run_dir / CONFIG).read_text())
            config = data.get("config", data) if isinstance(data, dict) else {}
        except (OSError, json.JSONDecodeError) as exc:
            raise SpaceRLError(f"malformed {run_dir / CONFIG}: {exc}") from None
    try:
        raw = read_csv(progress)
    except (UnicodeDecodeError, csv.Error) as exc:
        raise SpaceRLError(f"{progress} is not a readable CSV file: {exc}") from None
    missing = [c for c in REQUIRED_COLUMNS if raw and c not in raw[0]]
    if missing:
        raise SpaceRLError(f"{progress} lacks the column(s) {', '.join(missing)}")
    if not isinstance(config, dict):
        config = {}
    rows = []
    for r in raw:
        out = {}
        for k, v in r.items():
            try:
                out[k] = float(v)
            except (TypeError, ValueError):
                out[k] = v
        rows.append(out)
    return config, rows


def run_status(run_dir: Path, updates: int) -> str:
    """``"done"`` (its checkpoint is at ``updates`` or beyond), ``"partial"`` (a checkpoint to
    resume from) or ``"new"``. A **committed result** — config.json and a progress.csv with
    ``updates`` rows but no checkpoint (results/ keeps only those two files) — is done too, so
    re-running a committed grid skips it instead of starting it over; with fewer rows and no
    checkpoint it is new."""
    from spacerl.checkpoint import checkpoint_update

    if not (run_dir / CONFIG).is_file():
        return "new"
    done = checkpoint_update(run_dir / CHECKPOINT)
    if done is None:
        return "done" if logged_updates(run_dir) >= updates else "new"
    return "done" if done >= updates else "partial"


def logged_updates(run_dir: Path) -> int:
    """The last update in the run's progress.csv (0 if none or unreadable)."""
    from spacerl.io import read_csv

    try:
        rows = read_csv(run_dir / PROGRESS)
        return int(rows[-1]["update"]) if rows else 0
    except (OSError, UnicodeDecodeError, ValueError, KeyError):
        return 0


def fresh_start_hint(run_dir: Path, or_delete: bool = True) -> str:
    """How to start a run again from its own configuration (said when it cannot be resumed)."""
    hint = f'start afresh with "spacerl train --config {shlex.quote(str(Path(run_dir) / CONFIG))} --out NEW_DIR"'
    return hint + (" (or delete the directory and train into it again)" if or_delete else "")
