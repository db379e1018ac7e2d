"""The experiment grids of the paper's supplement §E.2 (docs/specification.md §6), as lists of runs.

Each figure is a set of *methods* (an algorithm with its settings and baseline) crossed with
tasks and seeds. A run is identified by its full settings, so figures that share a method
(SPACE guided by π_B^cost appears in Fig. 10–15) share its runs when they use the same output
directory.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass, field
from typing import Sequence

from spacerl.errors import SpaceRLError
from spacerl.presets import get_preset, preset_settings
from spacerl.tasks import TASKS, get_task

EXPERIMENTS = ("fig10", "fig11", "fig12", "fig13", "fig14", "fig15", "table2")
#: Grids beyond the paper (not part of ``all``): "options" is SPACE guided by the figure
#: baseline with each of the settings the paper leaves open (docs/algorithms.md, issue 14);
#: "learning" is the two reference learners, TRPO (reward only) and PCPO, which say whether a
#: budget lets a task be learnt at all (issue 26). Its PCPO runs are fig10's (the same run ids).
#: "candidates" is every SPACE configuration beyond the paper that issue 28's selection compares.
BEYOND_PAPER = ("options", "learning", "candidates")

#: Budgets: "paper" is Table 1's (updates and batch size per task); "quick" and "study" are
#: each task's own, as (updates, samples per update): TaskSpec.quick_budget and .study_budget
#: (spacerl/tasks.py says what each is for).
BUDGETS = {
    "paper": None,
    "quick": "quick_budget",
    "study": "study_budget",
}
#: The shipped tasks' quick and study budgets.
QUICK_BUDGETS = {name: spec.quick_budget for name, spec in TASKS.items()}
STUDY_BUDGETS = {name: spec.study_budget for name, spec in TASKS.items()}
#: Settings newer than the first committed runs, with the value that reproduces those runs
#: ("auto": the task decides). Left out of a run's id at that value, so ids stay stable.
SETTINGS_ADDED_LATER = {"network": "auto", "sampling": "auto", "env_kwargs": None, "divergence": "kl",
                        "max_divergence_kl": None, "baseline_log_std": None,
                        "hd_rule": "paper", "hd_growth": 0.1, "critic_standardise": True}
TABLE2_UPDATES = 5  # Table 2 times a few updates at the paper's batch size
#: Tasks whose environment's default settings changed after runs were committed, with a name
#: of the current settings that enters their runs' ids, so that a run directory made under the
#: old defaults is never taken for a run under the new ones (the traffic demand of issue 23;
#: the first versions stay reachable as env_kwargs, docs/traffic.md).
ENV_REVISIONS = {"Grid": "demand-2026-12-17", "Bottleneck": "idm-1600-av10"}


@dataclass(frozen=True)
class Method:
    """One curve of a figure: an algorithm, its baseline and the settings that differ."""

    label: str
    algo: str
    baseline: str | None = None
    settings: dict = field(default_factory=dict)
    #: a short name that ``--methods`` accepts beside the algorithm's (the candidates of issue 28:
    #: paper, jd_growth+kl_cap, ...); not part of the run's id
    name: str = ""

    def key(self) -> tuple:
        return (self.algo, self.baseline, tuple(sorted(self.settings.items())))


def _methods(name: str, task: str, over: dict | None = None) -> list[Method]:
    """The curves of figure ``name`` on ``task``: SPACE and the comparison methods, guided by the
    task's figure baseline (π_B^cost; car-racing: the demonstrations' π_B). ``over``: the settings
    every method of the grid shares (``--set``), from which the candidates' δ and log std are taken."""
    base = TASKS[task].figure_baseline
    kind = base.split(":", 1)[1]
    space = Method(f"SPACE (π_B^{kind})", "space", base)
    if name in ("fig10", "table2"):
        return [
            space,
            Method("PCPO", "pcpo"),
            Method("CPO", "cpo"),
            Method("f-PCPO", "f-pcpo", base),
            Method("f-CPO", "f-cpo", base),
            Method("d-PCPO", "d-pcpo", base),
            Method("d-CPO", "d-cpo", base),
        ]
    if name == "fig11":  # the figure's baseline and each other shipped kind (car-racing: what ships)
        from spacerl.baselines import TRAINED_KINDS, builtin_path

        others = [k for k in TRAINED_KINDS if k != kind and builtin_path(task, k).is_file()]
        return [space] + [Method(f"SPACE (π_B^{k})", "space", f"builtin:{k}") for k in others]
    if name == "fig12":
        return [Method("SPACE, dynamic h_D", "space", base),
                Method("SPACE, fixed h_D", "space", base, {"dynamic_hd": False})]
    if name == "fig13":
        return [space, Method("d-CPO", "d-cpo", base), Method("d-PCPO", "d-pcpo", base),
                Method("pre-training", "pretrain", base)]
    if name == "fig14":
        return [Method("SPACE, KL projection", "space", base, {"projection": "kl"}),
                Method("SPACE, 2-norm projection", "space", base, {"projection": "l2"})]
    if name == "fig15":
        return [Method(f"SPACE, h_D^0 = {h:g}", "space", base, {"hd0": float(h)}) for h in (1, 5, 25)]
    if name == "learning":
        return [Method("PCPO", "pcpo"), Method("TRPO (reward only)", "trpo")]
    if name == "candidates":  # issue 28: the configurations a recommended SPACE is chosen from
        def beyond(label: str, short: str) -> Method:
            return Method(f"SPACE, {label} (beyond the paper)", "space", base, preset_settings(short, task, "space", over),
                          short)

        return _methods("options", task, over) + [
            beyond("h_D rule cost_ratio", "cost_ratio"),
            beyond("h_D rule jd_growth", "jd_growth"),
            beyond("cost_ratio + KL ≤ δ", "cost_ratio+kl_cap"),
            beyond("jd_growth + KL ≤ δ", "jd_growth+kl_cap"),
            beyond("jd_growth + π_B's log std", "jd_growth+sigma"),
            beyond("h_D rule geometric", "geometric"),
            beyond("geometric + KL ≤ δ", "geometric+kl_cap"),
            beyond("a from the KL term alone", "direct"),
        ]
    if name == "options":  # beyond the paper: what it leaves open about the baseline's σ and the step
        preset = get_task(task).preset
        log_std = (over or {}).get("init_log_std", preset.init_log_std)
        delta = (over or {}).get("delta", preset.delta)
        return [Method(space.label, "space", base, {}, "paper"),
                Method(f"SPACE, π_B's log std = {log_std:g} (beyond the paper)", "space", base,
                       preset_settings("sigma", task, "space", over), "sigma"),
                Method("SPACE, divergence of the means (beyond the paper)", "space", base,
                       preset_settings("mean_kl", task, "space", over), "mean_kl"),
                Method(f"SPACE, projection KL ≤ δ = {delta:g} (beyond the paper)", "space", base,
                       preset_settings("kl_cap", task, "space", over), "kl_cap")]
    raise SpaceRLError(f"unknown experiment {name!r}; choose one of {', '.join(EXPERIMENTS + BEYOND_PAPER)}")


def variant_label(settings: dict | None) -> str:
    """How a budget variant's settings (``--set``) suffix a method's label: `` [delta=0.01, env_kwargs={...}]``."""
    return " [" + ", ".join(f"{k}={v}" for k, v in sorted(settings.items())) + "]" if settings else ""


def setting_token(key: str, value) -> str:
    """How a setting that differs from the default names a run or a figure: ``delta0.01``; a
    setting whose value is a mapping (``env_kwargs``) by its own keys and values,
    ``{"fall_reward": -10.0}`` → ``fall_reward-10.0``, so the name stays free of braces and quotes."""
    if isinstance(value, dict):
        return "_".join(setting_token(k, v) for k, v in sorted(value.items()))
    return f"{key}{value}"


@dataclass(frozen=True)
class RunSpec:
    """Everything that defines one run of a grid."""

    experiment: str
    label: str
    task: str
    algo: str
    baseline: str | None
    seed: int
    updates: int
    settings: dict

    def train_settings(self) -> dict:
        """Keyword arguments of :func:`spacerl.train` (besides env, run_dir, progress)."""
        return dict(algo=self.algo, baseline=self.baseline, updates=self.updates, seed=self.seed, **self.settings)

    @property
    def run_id(self) -> str:
        """A readable, unique directory name: what differs, plus a hash of the full definition.

        The hash covers the resolved configuration (so a default and an explicit Table 1 value
        name the same run) except the number of updates, which a later call may extend, and
        the compute settings (threads, checkpoint interval).
        """
        from spacerl.algorithms import resolve_config
        from spacerl.config import TrainConfig

        common = dict(task=self.task, algo=self.algo, baseline=[self.baseline] if self.baseline else [],
                      seed=self.seed)
        defining = resolve_config(TrainConfig(**common, **self.settings)).to_dict()
        defaults = resolve_config(TrainConfig(**common)).to_dict()
        for compute_only in ("updates", "torch_threads", "checkpoint_every", "device", "chunk_size",
                             "env_workers"):
            defining.pop(compute_only)
        for name, default in SETTINGS_ADDED_LATER.items():  # at their default they define nothing new
            if defining.get(name) == default or (default is None and defining.get(name) in (None, {}, [])):
                defining.pop(name, None)
        hashed = dict(defining, env_revision=ENV_REVISIONS[self.task]) if self.task in ENV_REVISIONS else defining
        digest = hashlib.sha1(json.dumps(hashed, sort_keys=True).encode()).hexdigest()[:8]
        parts = [self.task, self.algo]
        if self.baseline:
            parts.append(self.baseline.split(":")[-1])
        parts += [setting_token(k, v) for k, v in sorted(defining.items()) if v != defaults[k] and k != "batch_size"]
        parts.append(f"s{self.seed}")
        return "-".join(str(p).replace("/", "_") for p in parts) + f"-{digest}"


def expand(name: str, tasks: list[str], seeds: int, budget: str = "quick", updates: int | None = None,
           batch_size: int | None = None, first_seed: int = 0, algos: Sequence[str] | None = None,
           settings: dict | None = None, preset: str | None = None) -> list[RunSpec]:
    """The runs of experiment ``name``: methods × tasks × seeds (first_seed … first_seed + seeds − 1);
    with ``algos``, only the methods of those algorithms (e.g. fig10's SPACE and PCPO); ``settings``
    (TrainConfig fields) apply to every method alike — a labelled variant of a budget, such as a
    larger δ, for every method compared — and may not set what a figure varies. ``preset``
    (:mod:`spacerl.presets`) configures the grid's SPACE methods, and only those; a preset beyond
    the paper's labels them ``[preset NAME]``."""
    if name not in EXPERIMENTS + BEYOND_PAPER:
        raise SpaceRLError(f"unknown experiment {name!r}; choose one of {', '.join(EXPERIMENTS + BEYOND_PAPER)}")
    if budget not in BUDGETS:
        raise SpaceRLError(f"unknown budget {budget!r}; choose {', '.join(BUDGETS)}")
    if seeds < 1:
        raise SpaceRLError("--seeds must be at least 1")
    if preset is not None:
        get_preset(preset)  # an unknown name fails here, with the list
    if first_seed < 0:
        raise SpaceRLError("--first-seed must be non-negative")
    specs = []
    for task in tasks:
        if task not in TASKS:
            raise SpaceRLError(f"unknown or unavailable task {task!r}; choose from {', '.join(TASKS)}")
        spec = get_task(task)
        table1 = spec.preset
        if name == "table2":
            n_updates, batch = TABLE2_UPDATES, table1.batch_size
        elif budget == "paper":
            n_updates, batch = table1.updates, table1.batch_size
        else:
            n_updates, batch = getattr(spec, BUDGETS[budget])
        n_updates = updates or n_updates
        batch = batch_size or batch
        methods = _methods(name, task, settings)
        if algos:  # algorithm names, or the methods' own short names (the candidates')
            known = {m.algo for m in methods} | {m.name for m in methods if m.name}
            unknown = sorted(set(algos) - known)
            if unknown:
                names = [m.name for m in methods if m.name]
                raise SpaceRLError(f"{name} has no method of algorithm or name {', '.join(unknown)}; its algorithms "
                                   f"are {', '.join(dict.fromkeys(m.algo for m in methods))}"
                                   + (f"; its methods' names {', '.join(names)}" if names else ""))
            methods = [m for m in methods if m.algo in algos or m.name in algos]
        for method in methods:
            clash = sorted(set(settings or {}) & set(method.settings))
            if clash:
                raise SpaceRLError(f"{name} varies {', '.join(clash)} itself; --set cannot set it")
            chosen = {}
            if preset not in (None, "paper") and method.algo == "space":
                chosen = preset_settings(preset, task, "space", settings)
                clash = sorted(k for k in set(chosen) & set(method.settings) if chosen[k] != method.settings[k])
                if clash:
                    raise SpaceRLError(f"{name} varies {', '.join(clash)} itself; --preset {preset} cannot set it")
                clash = sorted(set(chosen) & set(settings or {}))
                if clash:
                    raise SpaceRLError(f"--preset {preset} sets {', '.join(clash)}; --set cannot set it too")
            run_settings = dict(method.settings, **chosen, **(settings or {}), batch_size=batch)
            label = method.label + (f" [preset {preset}]" if chosen else "")
            label += variant_label(settings)
            for seed in range(first_seed, first_seed + seeds):
                specs.append(RunSpec(name, label, task, method.algo, method.baseline, seed, n_updates, run_settings))
    return specs
