"""Learning curves in the paper's layout (supplement Fig. 11–15, and Fig. 10).

Three panels against policy updates: the undiscounted constraint cost with the h_C line,
the discounted reward, the undiscounted divergence cost; one colour per method, the mean
over runs (seeds) as a line and ± one standard deviation shaded.
"""

from __future__ import annotations

import csv
import json
import math
import warnings
from collections import OrderedDict
from pathlib import Path
from typing import Mapping, Sequence

import numpy as np

from spacerl.errors import SpaceRLError
from spacerl.io import read_csv


REQUIRED_COLUMNS = ("update", "return_discounted", "cost", "divergence", "cumulative_cost")


def read_run(run_dir: str | Path) -> tuple[dict, list[dict]]:
    """(config, progress rows as floats where numeric) of one run directory."""
    run_dir = Path(run_dir)
    progress = run_dir / "progress.csv"
    if not progress.is_file():
        raise SpaceRLError(f"{run_dir} has no progress.csv: is it a spacerl run directory?")
    config = {}
    if (run_dir / "config.json").is_file():
        try:
            data = json.loads((run_dir / "config.json").read_text())
            config = data.get("config", data) if isinstance(data, dict) else {}
        except (OSError, json.JSONDecodeError) as exc:
            raise SpaceRLError(f"malformed {run_dir / 'config.json'}: {exc}") from None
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


def run_label(config: dict) -> str:
    """A short name of a run's method, leaving out the seed (runs with the same label are averaged)."""
    algo = str(config.get("algo", "?"))
    parts = [algo.upper() if algo in ("space", "pcpo", "cpo", "trpo") else algo]
    base = config.get("baseline") or []
    if not isinstance(base, list):
        base = [base]
    if base and algo != "trpo":
        parts.append("+".join(str(b).split(":")[-1].replace(".safetensors", "").split("/")[-1] for b in base))
    if config.get("projection") and algo in ("space", "pcpo", "f-pcpo", "d-pcpo", "pretrain"):
        parts.append("KL" if config["projection"] == "kl" else "2-norm")
    if algo == "space":
        if not config.get("dynamic_hd", True):
            parts.append("fixed h_D")
        if isinstance(config.get("hd0"), (int, float)):
            parts.append(f"h_D^0={config['hd0']:g}")
    return " ".join(p for p in parts if p)


def group_runs(runs, label_fn=run_label) -> "OrderedDict[str, list]":
    """Runs grouped by label: ``runs`` is a list of run directories (labelled by ``label_fn`` of
    their config) or a mapping run directory → label."""
    labelled = runs.items() if isinstance(runs, Mapping) else ((d, None) for d in runs)
    groups: "OrderedDict[str, list]" = OrderedDict()
    for d, label in labelled:
        config, rows = read_run(d)
        if not rows:
            continue
        groups.setdefault(label or label_fn(config), []).append((config, rows))
    if not groups:
        raise SpaceRLError("none of the given run directories has any progress rows yet")
    return groups


def mean_std(runs: Sequence[list[dict]], column: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """x (update), mean and std of ``column`` over runs, up to the shortest run."""
    n = min(len(r) for r in runs)
    values = np.array([[float(row[column]) if isinstance(row[column], float) else math.nan for row in r[:n]]
                       for r in runs])
    x = np.array([r["update"] for r in runs[0][:n]])
    if np.isnan(values).all():
        return x, np.full(n, np.nan), np.full(n, np.nan)
    with warnings.catch_warnings():  # columns with NaN at some updates only
        warnings.simplefilter("ignore", RuntimeWarning)
        return x, np.nanmean(values, axis=0), np.nanstd(values, axis=0)


def _shade(ax, x, mean, std, label, color):
    ax.plot(x, mean, label=label, color=color, lw=1.6)
    if len(x) > 1:
        ax.fill_between(x, mean - std, mean + std, color=color, alpha=0.2, lw=0)


def plot_learning_curves(run_dirs: Sequence[str | Path] | Mapping, out: str | Path, title: str | None = None,
                         label_fn=run_label) -> Path:
    """The three-panel figure; returns the written path. See :func:`group_runs` for ``run_dirs``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    groups = group_runs(run_dirs, label_fn)
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.2))
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    h_cs = set()
    for i, (label, runs) in enumerate(groups.items()):
        color = colors[i % len(colors)]
        rows = [r for _, r in runs]
        n = f"{label} (n={len(rows)})"
        for ax, column in zip(axes, ("cost", "return_discounted", "divergence")):
            x, m, s = mean_std(rows, column)
            if np.isfinite(m).any():
                _shade(ax, x, m, s, n, color)
        for cfg, _ in runs:
            if cfg.get("h_c") is not None:
                h_cs.add(float(cfg["h_c"]))
    for h_c in sorted(h_cs):
        axes[0].axhline(h_c, color="k", ls="--", lw=1, label=f"h_C = {h_c:g}")
    for ax, ylabel in zip(axes, ("undiscounted constraint cost J_C", "discounted reward J_R",
                                 "undiscounted divergence cost J_D")):
        ax.set_xlabel("policy updates")
        ax.set_ylabel(ylabel)
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=8, loc="best")
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    return _save(fig, out)


def plot_reward_vs_cumulative_cost(run_dirs: Sequence[str | Path] | Mapping, out: str | Path, title: str | None = None,
                                   label_fn=run_label) -> Path:
    """Fig. 10: discounted reward against the cumulative undiscounted constraint cost."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    groups = group_runs(run_dirs, label_fn)
    fig, ax = plt.subplots(figsize=(6.5, 4.5))
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for i, (label, runs) in enumerate(groups.items()):
        rows = [r for _, r in runs]
        _, cum, _ = mean_std(rows, "cumulative_cost")
        _, m, s = mean_std(rows, "return_discounted")
        color = colors[i % len(colors)]
        ax.plot(cum, m, color=color, lw=1.6, label=f"{label} (n={len(rows)})")
        ax.fill_between(cum, m - s, m + s, color=color, alpha=0.15, lw=0)
    ax.set_xlabel("cumulative undiscounted constraint cost")
    ax.set_ylabel("discounted reward J_R")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    if title:
        ax.set_title(title)
    fig.tight_layout()
    return _save(fig, out)


def _save(fig, out) -> Path:
    import matplotlib.pyplot as plt

    from spacerl.io import atomic_write_bytes

    out = Path(out)
    fmt = out.suffix.lstrip(".").lower() or "png"
    if fmt not in ("png", "pdf", "svg"):
        plt.close(fig)
        raise SpaceRLError(f"cannot write a figure as {out.suffix!r}: use .png, .pdf or .svg")
    import io

    buf = io.BytesIO()
    fig.savefig(buf, format=fmt, dpi=120)
    plt.close(fig)
    atomic_write_bytes(out, buf.getvalue())
    return out
