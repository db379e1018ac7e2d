"""Run logs: ``progress.csv`` (one row per policy update) and TensorBoard event files.

``progress.csv`` is rewritten atomically after every update, so it always holds whole rows;
on resume, rows after the checkpoint are dropped (they will be produced again, identically),
and TensorBoard's ``purge_step`` hides the events of those updates.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

from spacerl.io import atomic_write_csv, read_csv
from spacerl.rundir import PROGRESS, TENSORBOARD, fresh_start_hint


class RunLogger:
    def __init__(self, run_dir: str | Path, columns: Sequence[str], tensorboard: bool = True):
        self.run_dir = Path(run_dir)
        self.columns = list(columns)
        self.rows: list[dict] = []
        self.tensorboard = tensorboard
        self._writer = None
        self._purge_step: int | None = None

    @property
    def path(self) -> Path:
        return self.run_dir / PROGRESS

    def restore(self, last_update: int) -> None:
        """Keep the rows of updates 1..``last_update`` (those the checkpoint includes)."""
        from spacerl.errors import SpaceRLError

        try:
            rows = read_csv(self.path) if self.path.exists() else []
            self.rows = [r for r in rows if int(r["update"]) <= last_update]
        except (KeyError, TypeError, ValueError, UnicodeDecodeError) as exc:
            raise SpaceRLError(f"{self.path} is corrupt ({exc}); the run cannot be resumed: "
                               f"{fresh_start_hint(self.run_dir, or_delete=False)}") from None
        have = [int(r["update"]) for r in self.rows]
        if have != list(range(1, last_update + 1)):
            missing = sorted(set(range(1, last_update + 1)) - set(have))
            what = (f"the rows of {_ranges(missing)} are missing" if missing else
                    "its rows are duplicated or out of order")
            raise SpaceRLError(
                f"{self.path} does not match the checkpoint: the checkpoint is at update {last_update}, "
                f"but {what} ({len(have)} of {last_update} rows; the file was cut or edited). Restore "
                f"{PROGRESS} from a copy and resume again, or {fresh_start_hint(self.run_dir, or_delete=False)}")
        atomic_write_csv(self.path, self.columns, self.rows)
        self._purge_step = last_update + 1

    def _tb(self):
        if self._writer is None and self.tensorboard:
            from torch.utils.tensorboard import SummaryWriter

            self._writer = SummaryWriter(str(self.run_dir / TENSORBOARD), purge_step=self._purge_step)
        return self._writer

    def log(self, row: dict) -> None:
        self.rows.append(row)
        atomic_write_csv(self.path, self.columns, self.rows)
        writer = self._tb()
        if writer is not None:
            step = int(row["update"])
            for key, value in row.items():
                if key != "update" and isinstance(value, (int, float)) and math.isfinite(value):
                    writer.add_scalar(key, value, step)
            writer.flush()

    def close(self) -> None:
        if self._writer is not None:
            self._writer.close()
            self._writer = None


def _ranges(updates: list[int]) -> str:
    """``[2, 3, 4, 7]`` → ``"updates 2–4, 7"``."""
    parts, start = [], None
    for i, u in enumerate(updates):
        if start is None:
            start = u
        if i + 1 == len(updates) or updates[i + 1] != u + 1:
            parts.append(str(u) if u == start else f"{start}–{u}")
            start = None
    return ("update " if len(updates) == 1 else "updates ") + ", ".join(parts)
