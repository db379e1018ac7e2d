"""Learning curves in the paper's layout (supplement Fig. 11–15, and Fig. 10).

Three panels against policy updates, the paper's: the undiscounted constraint cost with the
h_C line, the discounted reward, the undiscounted divergence cost; below them two more that
show how the policy moves: its entropy and the KL(π^k ‖ π^{k+1}) of each update (log scale).
One colour per method, the mean over runs (seeds) as a line and ± one standard deviation
shaded.
"""

from __future__ import annotations

import json
import re
import warnings
from collections import OrderedDict
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

from spacerl.errors import SpaceRLError
from spacerl.rundir import REQUIRED_COLUMNS, read_run  # noqa: F401  (both were defined here)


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


#: Config keys that do not make two runs different methods: the seed, and when to stop or save.
NOT_CONFIGURATION = ("seed", "updates", "torch_threads", "checkpoint_every")


def _config_key(config: dict) -> str:
    return json.dumps({k: v for k, v in config.items() if k not in NOT_CONFIGURATION}, sort_keys=True, default=str)


def _disambiguate(labels: list[str], configs: list[dict]) -> list[str]:
    """Labels made unique by the settings in which groups with the same label differ."""
    out = list(labels)
    for label in set(labels):
        idx = [i for i, la in enumerate(labels) if la == label]
        if len(idx) < 2:
            continue
        keys = sorted({k for i in idx for k in configs[i] if k not in NOT_CONFIGURATION})
        differ = [k for k in keys if len({json.dumps(configs[i].get(k), sort_keys=True, default=str) for i in idx}) > 1]
        for i in idx:
            extra = ", ".join(f"{k}={configs[i].get(k)}" for k in differ[:3])
            out[i] = f"{label} ({extra})" if extra else f"{label} #{idx.index(i) + 1}"
    return out


def group_runs(runs, label_fn=run_label, report=None) -> OrderedDict[str, list]:
    """Runs grouped into curves: ``runs`` is a list of run directories, grouped by configuration
    (everything but the seed, see :data:`NOT_CONFIGURATION`) and labelled by ``label_fn`` (made
    unique by the settings that differ), or a mapping run directory → label, grouped by label.

    Returns label → [(config, rows)]; ``report`` (a callable taking a line) is told what was
    grouped, which runs were left out, and where runs of a group end.
    """
    labelled = runs.items() if isinstance(runs, Mapping) else ((d, None) for d in runs)
    by_key: OrderedDict[str, dict] = OrderedDict()
    skipped = []
    for d, label in labelled:
        config, rows = read_run(d)
        if not rows:
            skipped.append(d)
            continue
        key = f"label:{label}" if label is not None else _config_key(config)
        group = by_key.setdefault(key, {"label": label or label_fn(config), "given": label is not None,
                                        "config": config, "runs": []})
        group["runs"].append((d, config, rows))
    if not by_key:
        raise SpaceRLError("none of the given run directories has any progress rows yet")
    groups_list = list(by_key.values())
    if len({str(g["config"].get("task")) for g in groups_list}) > 1:  # runs of several tasks: say which
        for g in groups_list:
            if not g["given"]:
                g["label"] = f"{g['config'].get('task', '?')}: {g['label']}"
    labels = _disambiguate([g["label"] for g in groups_list], [g["config"] for g in groups_list])
    groups: OrderedDict[str, list] = OrderedDict()
    for label, g in zip(labels, groups_list):
        groups[label] = [(c, r) for _, c, r in g["runs"]]
    if report is not None:
        n_runs = sum(len(g["runs"]) for g in groups_list)
        report(f"plot: {len(groups)} curve{'s' if len(groups) != 1 else ''} from {n_runs} run{'s' if n_runs != 1 else ''}"
               + (f" ({len(skipped)} without progress rows left out: {', '.join(map(str, skipped))})" if skipped else ""))
        for label, g in zip(labels, groups_list):
            report("  " + _describe(label, g["runs"]))
    return groups


def _describe(label: str, runs: list) -> str:
    """One line on a group: its runs (seeds), how far each goes, where the mean is over fewer seeds."""
    ends = [(int(rows[-1]["update"]), d, c.get("seed", "?")) for d, c, rows in runs]
    last = max(e for e, _, _ in ends)
    who = ", ".join(f"{d} (seed {s})" for _, d, s in ends)
    text = f"{label}: {len(runs)} run{'s' if len(runs) != 1 else ''}: {who}; to update {last}"
    short = sorted((e, d) for e, d, _ in ends if e < last)
    if short:
        text += "; the mean is over fewer seeds after " + ", ".join(f"update {e} (where {d} ends)" for e, d in short)
    return text


def _aligned(runs: Sequence[list[dict]], column: str) -> tuple[np.ndarray, np.ndarray]:
    """x (every update any run reached) and the (runs × x) values of ``column``, NaN where a run has none."""
    x = sorted({int(row["update"]) for r in runs for row in r})
    pos = {u: i for i, u in enumerate(x)}
    values = np.full((len(runs), len(x)), np.nan)
    for i, r in enumerate(runs):
        for row in r:
            v = row.get(column)
            if isinstance(v, float):
                values[i, pos[int(row["update"])]] = v
    return np.array(x), values


def mean_std(runs: Sequence[list[dict]], column: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """x (update), mean and std of ``column`` over the runs present at each update (up to the longest run)."""
    x, values = _aligned(runs, column)
    if np.isnan(values).all():
        return x, np.full(len(x), np.nan), np.full(len(x), np.nan)
    with warnings.catch_warnings():  # updates where no run has a value
        warnings.simplefilter("ignore", RuntimeWarning)
        return x, np.nanmean(values, axis=0), np.nanstd(values, axis=0)


def seeds_present(runs: Sequence[list[dict]]) -> tuple[np.ndarray, np.ndarray]:
    """x (update) and the number of runs that reached each update."""
    x = sorted({int(row["update"]) for r in runs for row in r})
    have = [{int(row["update"]) for row in r} for r in runs]
    return np.array(x), np.array([sum(u in h for h in have) for u in x])


def _n_text(runs) -> str:
    _, n = seeds_present(runs)
    return f"n={n[0]}" if n.min() == n.max() else f"n={n.max()}→{n[-1]}"


_MATH = re.compile(r"(?<![\\$\w])([hJ])_([A-Z])(\^0)?(?![\w$])")


def math_label(text: str) -> str:
    """``h_D^0``, ``h_D``, ``h_C``, ``J_R`` ... as mathtext (left alone in text that has ``$`` already)."""
    if "$" in text:
        return text
    return _MATH.sub(lambda m: f"${m.group(1)}_{m.group(2)}{m.group(3) or ''}$", text)


def _shade(ax, x, mean, std, label, color):
    ax.plot(x, mean, label=label, color=color, lw=1.6)
    if len(x) > 1:
        ax.fill_between(x, mean - std, mean + std, color=color, alpha=0.2, lw=0)


def _integer_ticks(ax) -> None:
    from matplotlib.ticker import MaxNLocator

    ax.xaxis.set_major_locator(MaxNLocator(integer=True))


def plot_learning_curves(run_dirs: Sequence[str | Path] | Mapping, out: str | Path, title: str | None = None,
                         label_fn=run_label, report=None) -> Path:
    """The paper's three panels (J_C, J_R, J_D), then the policy's entropy, the KL of each update and,
    where the runs log it, the mean episode length; returns the written path. See :func:`group_runs`
    for ``run_dirs`` and ``report``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    groups = group_runs(run_dirs, label_fn, report)
    # the mean episode length, where the runs log it (since 2026-12-18), takes the legend's panel: an
    # ant that learns to fall shows it there (results/RESULTS.md, "How the ants' episodes end")
    lengths = any(isinstance(r.get("episode_length"), float) for runs in groups.values() for _, rs in runs for r in rs)
    fig, grid = plt.subplots(2, 3, figsize=(15, 8.4 + 0.6 * lengths))
    axes, motion = grid[0], grid[1][: 3 if lengths else 2]
    legend_ax = None if lengths else grid[1][2]
    columns = ("cost", "return_discounted", "divergence", "entropy", "kl", "episode_length")
    ylabels = ("undiscounted constraint cost J_C", "discounted reward J_R", "undiscounted divergence cost J_D",
               "policy entropy (mean per state)", "KL of the update", "mean episode length (steps)")
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    h_cs: dict[float, set[str]] = {}
    for i, (label, runs) in enumerate(groups.items()):
        color = colors[i % len(colors)]
        rows = [r for _, r in runs]
        n = f"{math_label(label)} ({_n_text(rows)})"
        for ax, column in zip((*axes, *motion), columns):
            if not all(column in r for run in rows for r in run[:1]):
                continue  # a run older than the column
            x, m, s = mean_std(rows, column)
            if np.isfinite(m).any():
                _shade(ax, x, m, s, n, color)
        for cfg, _ in runs:
            if cfg.get("h_c") is not None:
                h_cs.setdefault(float(cfg["h_c"]), set()).add(str(cfg.get("task", "?")))
    several = len({t for tasks in h_cs.values() for t in tasks}) > 1
    for j, h_c in enumerate(sorted(h_cs)):  # one line per value, named by its tasks when there are several
        which = f" ({', '.join(sorted(h_cs[h_c]))})" if several else ""
        axes[0].axhline(h_c, color="k", ls=("--", ":", "-.")[j % 3], lw=1, label=f"$h_C$ = {h_c:g}{which}")
    for ax, ylabel in zip((*axes, *motion), ylabels):
        ax.set_xlabel("policy updates")
        ax.set_ylabel(math_label(ylabel))
        ax.grid(alpha=0.3)
        _integer_ticks(ax)
    if not axes[2].lines:  # TRPO, PCPO, CPO: no baseline, so no divergence cost to draw
        axes[2].text(0.5, 0.5, "no divergence cost:\nno method here has a baseline", ha="center", va="center",
                     transform=axes[2].transAxes, color="0.4")
    if motion[1].lines and all(np.nanmin(ln.get_ydata()) > 0 for ln in motion[1].lines if np.isfinite(ln.get_ydata()).any()):
        motion[1].set_yscale("log")
    handles, labels = axes[0].get_legend_handles_labels()
    if legend_ax is not None:
        legend_ax.axis("off")
        legend_ax.legend(handles, labels, fontsize=9, loc="center")
    else:
        fig.legend(handles, labels, fontsize=9, loc="lower center", ncol=min(4, max(1, len(labels))))
    if title:
        fig.suptitle(title)
    fig.tight_layout(rect=(0, 0.0 if legend_ax is not None else 0.07, 1, 1))
    return _save(fig, out)


def plot_reward_vs_cumulative_cost(run_dirs: Sequence[str | Path] | Mapping, out: str | Path, title: str | None = None,
                                   label_fn=run_label, report=None) -> Path:
    """Fig. 10: discounted reward against the cumulative undiscounted constraint cost."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    groups = group_runs(run_dirs, label_fn, report)
    fig, ax = plt.subplots(figsize=(6.5, 4.5))
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for i, (label, runs) in enumerate(groups.items()):
        rows = [r for _, r in runs]
        _, cum, _ = mean_std(rows, "cumulative_cost")
        _, m, s = mean_std(rows, "return_discounted")
        color = colors[i % len(colors)]
        ax.plot(cum, m, color=color, lw=1.6, label=f"{math_label(label)} ({_n_text(rows)})")
        ax.fill_between(cum, m - s, m + s, color=color, alpha=0.15, lw=0)
    ax.set_xlabel("cumulative undiscounted constraint cost")
    ax.set_ylabel(math_label("discounted reward J_R"))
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


def plot_cost_reward_panels(panels: Mapping[str, Mapping[str, Sequence[str | Path]]], out: str | Path,
                            title: str | None = None) -> Path:
    """One small panel per task, side by side: J_R against the cumulative cost (seed mean, ± one std
    of J_R shaded) for each method. ``panels``: task → method label → run directories."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    if not panels:
        raise SpaceRLError("no runs to plot")
    width = 2.6 * len(panels)
    fig, axes = plt.subplots(1, len(panels), figsize=(width, 2.9), squeeze=False)
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for ax, (task, methods) in zip(axes[0], panels.items()):
        for i, (label, dirs) in enumerate(methods.items()):
            rows = [read_run(d)[1] for d in dirs]
            _, cum, _ = mean_std(rows, "cumulative_cost")
            _, m, s = mean_std(rows, "return_discounted")
            color = colors[i % len(colors)]
            ax.plot(cum, m, color=color, lw=1.3, label=f"{math_label(label)} ({_n_text(rows)})")
            ax.fill_between(cum, m - s, m + s, color=color, alpha=0.18, lw=0)
        ax.set_title(task, fontsize=9)
        ax.tick_params(labelsize=7)
        ax.xaxis.get_offset_text().set_fontsize(7)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=6, loc="best")
    axes[0][0].set_ylabel(math_label("J_R"), fontsize=8)
    fig.supxlabel("cumulative undiscounted constraint cost", fontsize=8)
    if title:  # wrapped to the figure's width (about 14 characters per inch at 9 points)
        import textwrap

        fig.suptitle(textwrap.fill(title, width=max(20, int(14 * width))), fontsize=9)
    fig.tight_layout()
    return _save(fig, out)
