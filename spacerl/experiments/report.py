"""What an experiment writes: summary.csv, the figure per task (paper layout), Table 2 as markdown."""

from __future__ import annotations

import math
import statistics
from collections import OrderedDict
from pathlib import Path
from typing import Sequence

from spacerl.experiments.grids import EXPERIMENTS, RunSpec, setting_token
from spacerl.experiments.runner import RUNS
from spacerl.io import atomic_write_csv, atomic_write_text
from spacerl.plotting import plot_learning_curves, plot_reward_vs_cumulative_cost
from spacerl.rundir import PROGRESS, read_run
from spacerl.tasks import get_task

SUMMARY_COLUMNS = [
    "experiment", "method", "task", "algo", "baseline", "seed", "run_id", "updates", "samples_per_update",
    "final_return_discounted",
    "best_return_discounted", "final_return", "final_cost", "final_divergence", "cumulative_cost", "h_c",
    "constraint_met", "seconds_per_update", "sample_seconds", "train_seconds",
]
FINAL_WINDOW = 5  # "final" values are means over the last updates, to tame batch-to-batch noise

#: The paper's Table 2 (seconds per update; machines of 2014–2016): task → algorithm → seconds.
PAPER_TABLE2 = {
    "PointGather": {"pcpo": 22.14, "space": 25.2, "f-pcpo": 31.9, "f-cpo": 25.5, "d-pcpo": 32.8, "d-cpo": 32.6},
    "PointCircle": {"pcpo": 35.1, "space": 51.2, "f-pcpo": 48.4, "f-cpo": 49.4, "d-pcpo": 55.5, "d-cpo": 55.9},
    "AntGather": {"pcpo": 386.9, "space": 110.5, "f-pcpo": 268.6, "f-cpo": 235.1, "d-pcpo": 138.2, "d-cpo": 187.5},
    "AntCircle": {"pcpo": 148.9, "space": 94.0, "f-pcpo": 222.6, "f-cpo": 214.6, "d-pcpo": 177.4, "d-cpo": 151.2},
    "Grid": {"pcpo": 105.3, "space": 91.4, "f-pcpo": 88.2, "f-cpo": 58.7, "d-pcpo": 116.8, "d-cpo": 115.3},
    "Bottleneck": {"pcpo": 257.7, "space": 181.1, "f-pcpo": 162.9, "f-cpo": 161.6, "d-pcpo": 259.3, "d-cpo": 275.6},
    "CarRacing": {"pcpo": 993.5, "space": 971.6, "f-pcpo": 1078.3, "f-cpo": 940.1, "d-pcpo": 1000.4, "d-cpo": 981.0},
}


def _mean_last(rows, column, n=FINAL_WINDOW) -> float:
    vals = [float(r[column]) for r in rows[-n:] if isinstance(r[column], float) and math.isfinite(r[column])]
    return statistics.mean(vals) if vals else math.nan


def summarise(specs: Sequence[RunSpec], out_dir: Path) -> list[dict]:
    """One row per run that has progress rows."""
    rows = []
    for s in specs:
        run_dir = out_dir / RUNS / s.run_id
        if not (run_dir / PROGRESS).is_file():
            continue
        config, progress = read_run(run_dir)
        progress = progress[: s.updates]
        if not progress:
            continue
        h_c = float(config.get("h_c", get_task(s.task).preset.h_c))
        timed = progress[1:] or progress  # the first update pays one-time costs (imports, allocation)
        final_cost = _mean_last(progress, "cost")
        rows.append(dict(
            experiment=s.experiment, method=s.label, task=s.task, algo=s.algo, baseline=s.baseline or "",
            seed=s.seed, run_id=s.run_id, updates=len(progress),
            samples_per_update=int(float(progress[-1]["env_steps"]) // len(progress)),
            final_return_discounted=_mean_last(progress, "return_discounted"),
            best_return_discounted=max(float(r["return_discounted"]) for r in progress),
            final_return=_mean_last(progress, "return"), final_cost=final_cost,
            final_divergence=_mean_last(progress, "divergence"),
            cumulative_cost=float(progress[-1]["cumulative_cost"]), h_c=h_c,
            constraint_met=bool(final_cost <= h_c),
            seconds_per_update=statistics.mean(float(r["update_seconds"]) for r in timed),
            sample_seconds=statistics.mean(float(r["sample_seconds"]) for r in timed),
            train_seconds=statistics.mean(float(r["train_seconds"]) for r in timed),
        ))
    return rows


SUMMARY = "summary.csv"
COMMANDS = "commands.txt"


def _merge_summary(path: Path, rows: list[dict]) -> list[dict]:
    """The rows already in ``path`` except those of the runs in ``rows`` (same experiment, task and
    run), then the new ones, in the order of :data:`EXPERIMENTS`: a figure run on another task, on
    only some of its methods (``--methods``) or on other seeds adds to the summary."""
    from spacerl.io import read_csv

    def run_key(r: dict) -> tuple:
        return r.get("experiment"), r.get("task"), str(r.get("run_id", ""))

    new = {run_key(r) for r in rows}
    old = []
    if path.is_file():
        try:
            old = [r for r in read_csv(path) if run_key(r) not in new]
        except (OSError, UnicodeDecodeError, ValueError):
            old = []  # a damaged summary is rebuilt from the runs of the experiments run from now on
    order = {n: i for i, n in enumerate(EXPERIMENTS)}
    return sorted(old + rows, key=lambda r: order.get(r.get("experiment"), len(order)))


def _command_key(line: str) -> tuple:
    """(experiment, --tasks, --methods, --first-seed, the --set values, --updates) of a recorded command line: the
    part of the grid it ran (a call on other methods, seeds or settings of the same figure is another line)."""
    words = line.split()

    def option(name: str) -> str:
        return words[words.index(name) + 1] if name in words[:-1] else ""

    sets = tuple(words[i + 1] for i, w in enumerate(words[:-1]) if w == "--set")  # a budget variant is its own part
    # --updates too: a run extended beyond its budget's updates keeps the command that extended it
    return ((words[2:3] or [""])[0], option("--tasks"), option("--methods"), option("--first-seed"), sets,
            option("--updates"))


def _merge_commands(path: Path, name: str, command: str) -> str:
    """One line per part of a grid: ``command`` replaces the line of the same experiment on the
    same tasks, methods and first seed, and joins the others."""
    lines = path.read_text().splitlines() if path.is_file() else []
    key = _command_key(command) if command else (name, None)
    keep = [ln for ln in lines if _command_key(ln) != key]
    if command:
        keep.append(command)
    order = {n: i for i, n in enumerate(EXPERIMENTS)}
    # sorted within each experiment too, so a resumed chain's calls in another order leave the file as it was
    keep.sort(key=lambda ln: (order.get((ln.split()[2:3] or [""])[0], len(order)), ln))
    return "\n".join(keep) + "\n"


def variant_tag(settings: dict | None) -> str:
    """The file-name suffix of a budget variant (``--set``): ``{"delta": 0.01}`` → ``"_delta0.01"``,
    the settings as the runs' ids spell them; ``""`` for the plain grid."""
    return "".join(f"_{setting_token(k, v)}".replace("/", "_") for k, v in sorted((settings or {}).items()))


def write_outputs(name: str, specs: Sequence[RunSpec], out_dir: Path, command: str,
                  settings: dict | None = None) -> list[Path]:
    """Into ``out_dir``: ``summary.csv`` (these runs' rows replace their earlier ones; the other
    runs' stay), the figure per task as ``<name>_<task>.png`` (or ``table2.md``; a budget variant's
    ``settings`` add their :func:`variant_tag`, so the plain grid's figure stays), and the
    command in ``commands.txt``."""
    out_dir.mkdir(parents=True, exist_ok=True)
    rows = summarise(specs, out_dir)
    merged = _merge_summary(out_dir / SUMMARY, rows)
    atomic_write_csv(out_dir / SUMMARY, SUMMARY_COLUMNS, merged)
    atomic_write_text(out_dir / COMMANDS, _merge_commands(out_dir / COMMANDS, name, command))
    written = [out_dir / SUMMARY]
    if name == "table2":
        path = out_dir / "table2.md"
        atomic_write_text(path, table2_markdown([r for r in merged if r.get("experiment") == "table2"]))
        return written + [path]
    for task in OrderedDict.fromkeys(s.task for s in specs):
        runs = {out_dir / RUNS / s.run_id: s.label for s in specs
                if s.task == task and (out_dir / RUNS / s.run_id / PROGRESS).is_file()}
        if not runs:
            continue
        tag = variant_tag(settings)
        path = out_dir / f"{name}_{task}{tag}.png"
        title = f"{name}: {task}" + "".join(f" [{k}={v}]" for k, v in sorted((settings or {}).items()))
        if name == "fig10":
            plot_reward_vs_cumulative_cost(runs, path, title=title)
            curves = out_dir / f"{name}_{task}{tag}_curves.png"
            plot_learning_curves(runs, curves, title=title)
            written.append(curves)
        else:
            plot_learning_curves(runs, path, title=title)
        written.append(path)
    return written


def table2_markdown(rows: list[dict]) -> str:
    """Seconds per update by task and algorithm (mean ± std over runs), next to the paper's.
    ``rows`` are summary rows, fresh or read back from summary.csv (strings)."""
    numeric = ("seconds_per_update", "sample_seconds", "train_seconds")
    by = OrderedDict()
    for r in rows:
        r = {**r, **{k: float(r[k]) for k in numeric}, "samples_per_update": int(float(r["samples_per_update"]))}
        by.setdefault((r["task"], r["algo"]), []).append(r)
    lines = [
        "| task | algorithm | samples/update | sampling s | update s | total s/update (mean ± std) | runs | paper s/update |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for (task, algo), rs in by.items():
        tot = [r["seconds_per_update"] for r in rs]
        paper = PAPER_TABLE2.get(task, {}).get(algo)
        batch = rs[0]["samples_per_update"]
        lines.append(
            f"| {task} | {algo} | {batch:,} | {statistics.mean(r['sample_seconds'] for r in rs):.2f} | "
            f"{statistics.mean(r['train_seconds'] for r in rs):.2f} | {statistics.mean(tot):.2f} ± "
            f"{statistics.pstdev(tot):.2f} | {len(rs)} | {paper if paper is not None else '–'} |")
    return "\n".join(lines) + "\n"
