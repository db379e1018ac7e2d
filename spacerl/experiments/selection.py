"""Issue 28's selection of a recommended SPACE configuration, as pure functions of a grid's rows.

The rule was fixed before the runs (results/RESULTS.md, "Issue 28's selection protocol, written
before its runs"). Each candidate is compared with PCPO on the same task, budget and seeds:

* it *keeps the promise* on a task when its final J_R is at least PCPO's less one pooled seed std
  (``ΔR = (mean J_R − mean J_R(PCPO)) / s ≥ −1``, ``s`` the two methods' pooled seed std; PCPO's
  own while the candidate has one seed) and its cumulative cost is at most half PCPO's
  (``ρ = mean cumulative cost / PCPO's ≤ ½``);
* candidates are ranked by the number of tasks on which they keep the promise; then, among those
  whose J_R is within one pooled std of PCPO's or above on every task (ΔR ≥ −1 everywhere), by the
  geometric mean over the tasks of ρ, lowest first, ahead of the rest; then by the mean over the
  tasks of their final J_R / PCPO's, highest first.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Iterable, Sequence

REWARD_GOAL = -1.0  # ΔR, in pooled seed stds
COST_GOAL = 0.5  # ρ


def _mean_std(values: Sequence[float]) -> tuple[float, float | None]:
    n = len(values)
    mean = sum(values) / n
    if n < 2:
        return mean, None
    return mean, math.sqrt(sum((v - mean) ** 2 for v in values) / (n - 1))


@dataclass(frozen=True)
class TaskScore:
    """One candidate on one task, against PCPO."""

    delta_r: float  # (J_R − J_R(PCPO)) in pooled seed stds
    rho: float  # cumulative cost / PCPO's
    reward_ratio: float  # final J_R / PCPO's
    seeds: int

    @property
    def reward_ok(self) -> bool:
        return self.delta_r >= REWARD_GOAL

    @property
    def met(self) -> bool:
        """The promise kept: PCPO's reward less one pooled std or more, at most half its cumulative cost."""
        return self.reward_ok and self.rho <= COST_GOAL


def task_score(returns: Sequence[float], cumulative_costs: Sequence[float],
               pcpo_returns: Sequence[float], pcpo_cumulative_costs: Sequence[float]) -> TaskScore:
    """The candidate's final J_R and cumulative costs (one value per seed) against PCPO's."""
    if not returns or len(returns) != len(cumulative_costs):
        raise ValueError("a candidate needs one return and one cumulative cost per seed")
    if len(pcpo_returns) < 2 or len(pcpo_returns) != len(pcpo_cumulative_costs):
        raise ValueError("PCPO needs at least two seeds (its std is the scale of the reward goal)")
    m, s = _mean_std(returns)
    m_ref, s_ref = _mean_std(pcpo_returns)
    pooled = s_ref if s is None else math.sqrt((s ** 2 + s_ref ** 2) / 2)
    diff = m - m_ref
    delta_r = diff / pooled if pooled > 0 else (0.0 if diff == 0 else math.copysign(math.inf, diff))
    ref_cost = sum(pcpo_cumulative_costs) / len(pcpo_cumulative_costs)
    cost = sum(cumulative_costs) / len(cumulative_costs)
    rho = cost / ref_cost if ref_cost > 0 else (1.0 if cost == 0 else math.inf)
    ratio = m / m_ref if m_ref != 0 else math.copysign(math.inf, diff) if diff else 1.0
    return TaskScore(delta_r, rho, ratio, len(returns))


@dataclass(frozen=True)
class Ranked:
    name: str
    scores: dict  # task -> TaskScore

    @property
    def met(self) -> int:
        return sum(s.met for s in self.scores.values())

    @property
    def reward_ok_everywhere(self) -> bool:
        return all(s.reward_ok for s in self.scores.values())

    @property
    def geo_mean_rho(self) -> float:
        rhos = [s.rho for s in self.scores.values()]
        if any(r == 0 for r in rhos):
            return 0.0
        return math.exp(sum(math.log(r) for r in rhos) / len(rhos))

    @property
    def mean_reward_ratio(self) -> float:
        return sum(s.reward_ratio for s in self.scores.values()) / len(self.scores)

    def key(self) -> tuple:
        ok = self.reward_ok_everywhere
        return (-self.met, not ok, self.geo_mean_rho if ok else 0.0, -self.mean_reward_ratio, self.name)


def rank(scores: dict[str, dict]) -> list[Ranked]:
    """Candidates (name → {task: TaskScore}) best first, by the pre-registered order."""
    return sorted((Ranked(name, s) for name, s in scores.items()), key=Ranked.key)


def split_label(label: str) -> tuple[str, str]:
    """A grid label and its variant suffix: "SPACE, ... [delta=0.01]" → ("SPACE, ...", " [delta=0.01]")."""
    if label.endswith("]") and " [" in label:
        i = label.rindex(" [")
        return label[:i], label[i:]
    return label, ""


def scores_from_rows(rows: Iterable[dict], names_by_label: dict[str, str], tasks: Sequence[str],
                     seeds: Sequence[int] | None = None,
                     variants: dict[str, str] | None = None) -> tuple[dict[str, dict], list[str]]:
    """Scores of every candidate with finished runs on every task in ``tasks`` (summary.csv rows:
    ``experiment`` "candidates" for the candidates, ``method`` "PCPO" for the reference), and notes on
    what was left out and why.

    ``variants`` gives a task's budget variant as its label suffix (``{"AntCircle": " [delta=0.01]"}``,
    a ``--set`` of every method alike); on that task only the runs of that variant count, for the
    candidates and PCPO alike. A run counts when it has the most updates of its (task, method) — the
    others are still running — and, with ``seeds``, when its seed is one of them (PCPO's reference
    uses all its finished seeds).
    """
    rows = [dict(r) for r in rows]
    variants = variants or {}
    most: dict[tuple, int] = {}
    for r in rows:
        k = (r["task"], r["method"])
        most[k] = max(most.get(k, 0), int(r["updates"]))
    cand: dict[tuple, dict] = {}
    ref: dict[str, dict] = {}
    for r in rows:
        if int(r["updates"]) != most[(r["task"], r["method"])]:
            continue
        base, variant = split_label(r["method"])
        if variant != variants.get(r["task"], ""):
            continue
        if base == "PCPO":
            ref.setdefault(r["task"], {})[r["run_id"]] = r
        elif r["experiment"] == "candidates" and base in names_by_label:
            if seeds is None or int(r["seed"]) in seeds:
                cand.setdefault((names_by_label[base], r["task"]), {})[r["run_id"]] = r
    notes = []
    out: dict[str, dict] = {}
    for name in sorted({n for n, _ in cand}):
        per_task = {}
        for task in tasks:
            runs = list(cand.get((name, task), {}).values())
            pcpo = list(ref.get(task, {}).values())
            if not runs:
                notes.append(f"{name}: no finished run on {task}{variants.get(task, '')}")
                break
            if len(pcpo) < 2:
                notes.append(f"{name}: fewer than two finished PCPO seeds on {task}{variants.get(task, '')}")
                break
            per_task[task] = task_score([float(r["final_return_discounted"]) for r in runs],
                                        [float(r["cumulative_cost"]) for r in runs],
                                        [float(r["final_return_discounted"]) for r in pcpo],
                                        [float(r["cumulative_cost"]) for r in pcpo])
        else:
            out[name] = per_task
    return out, notes
