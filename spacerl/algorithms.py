"""The algorithms of docs/specification.md §2–§3, one object each: how one update's linearisation becomes a step.

Every algorithm sees the same :class:`Linearisation` (g, a, b, c, d, F, δ) and differs only in

* :meth:`Algorithm.step` — which rule of :mod:`spacerl.updates` turns it into Δθ;
* its line search (:attr:`~Algorithm.line_search`: on by default for TRPO and CPO;
  :attr:`~Algorithm.cost_checked`: CPO's line search also bounds the cost surrogate);
* :meth:`Algorithm.objective_gain` — the objective its line search must not decrease;
* :meth:`Algorithm.after_update` — what it carries to the next update in the run's
  :class:`~spacerl.state.RunState` (h_D for SPACE, the pre-training phase); λ of the f-/d-
  variants is set in :meth:`step`.

Each also declares what it needs and what it logs: :attr:`~Algorithm.needs_baseline` (checked
once, :meth:`Algorithm.lacks_baseline`), its defaults of the settings
(:meth:`~Algorithm.defaults`, applied by :func:`resolve_config`) and the progress columns it
fills (:attr:`~Algorithm.columns`, :meth:`~Algorithm.progress`).

Adding an algorithm means writing a small subclass here and an entry in :data:`ALGORITHMS`;
nothing above this module compares algorithm names.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any, Callable

import torch

from spacerl.config import TrainConfig
from spacerl.errors import SpaceRLError
from spacerl.state import RunState
from spacerl.tasks import config_preset
from spacerl.updates import StepInfo, cpo_step, next_h_d, pcpo_step, space_step, trpo_step


@dataclass
class SurrogateChange:
    """Changes of the surrogates and the mean KL(π_k ‖ π) for a candidate step."""

    reward: float
    cost: float
    divergence: float
    kl: float


@dataclass
class Linearisation:
    """One update's linearised problem (docs/specification.md §2) at θ^k, plus a way to test a candidate step.

    ``g``, ``a``, ``c``: gradients of the reward, divergence and cost surrogates (per-episode
    units); ``b = J_D(π^k) − h_D^k``; ``d = J_C(π^k) − h_C``; ``F``: v ↦ F·v (damped Fisher);
    ``surrogate_change``: step ↦ the surrogates' changes and the mean KL of θ^k + step (the line search's test).
    """

    g: torch.Tensor
    a: torch.Tensor
    b: float
    c: torch.Tensor
    d: float
    F: Callable[[torch.Tensor], torch.Tensor]
    delta: float
    update: int
    surrogate_change: Callable[[torch.Tensor], SurrogateChange]

    def replace(self, **changes) -> "Linearisation":
        return dataclasses.replace(self, **changes)


@dataclass
class EpisodeStats:
    """The batch's estimates of π^k: J_R (discounted), return, J_C, J_D, over ``episodes``
    episodes of mean length ``mean_length`` (the per-episode scale of g, a, c)."""

    return_discounted: float
    ret: float
    cost: float
    divergence: float
    episodes: int
    mean_length: float


def _cg(cfg: TrainConfig) -> dict:
    return dict(cg_iters=cfg.cg_iters, cg_tol=1e-12, return_info=True)


#: Progress columns that some algorithms fill (:attr:`Algorithm.columns`), with the value an
#: algorithm that does not declare one writes there (progress.csv has one layout for all).
OPTIONAL_COLUMNS: dict[str, Any] = {"h_d": float("nan"), "lambda": float("nan"), "phase": ""}


class Algorithm:
    """Base class: the parts of one algorithm (see the module docstring)."""

    name: str = ""
    needs_baseline: bool = False
    line_search: bool = False  # the default of TrainConfig.line_search
    cost_checked: bool = False  # CPO: the line search keeps the cost surrogate within max(−d, 0)
    needs_baseline_return: bool = False  # pre-training: J_R(π_B) is measured once before the first update
    #: the progress columns whose values :meth:`progress` gives (those of :data:`OPTIONAL_COLUMNS`
    #: it uses, ``nu_c`` where its multiplier is not the cost projection's, and any of its own)
    columns: tuple[str, ...] = ()

    def defaults(self) -> dict[str, Any]:
        """The algorithm's values of the settings left unset (``None``) in a config."""
        return {"line_search": self.line_search}

    def lacks_baseline(self, baseline) -> bool:
        """The one check of a baseline: the algorithm learns from one and ``baseline`` names none."""
        return self.needs_baseline and not baseline

    def check(self, cfg: TrainConfig) -> None:
        """Refuse a config the algorithm cannot run (one clear line)."""
        if self.lacks_baseline(cfg.baseline):
            raise SpaceRLError(f"algorithm {self.name!r} learns from a baseline policy: pass --baseline "
                               "(builtin:cost|reward|near or a file)")

    def init_state(self, state: RunState) -> None:
        """Set what the algorithm carries between updates in a fresh run's state."""

    def step(self, lin: Linearisation, cfg: TrainConfig, state: RunState) -> tuple[torch.Tensor, StepInfo]:
        raise NotImplementedError

    def objective_gain(self, change: SurrogateChange, cfg: TrainConfig, state: RunState) -> float:
        """Improvement of the objective the algorithm maximises (J_R unless said otherwise)."""
        return change.reward

    def progress(self, state: RunState, info: StepInfo) -> dict[str, Any]:
        """The values of :attr:`columns` for update k's row (``state`` before :meth:`after_update`)."""
        return {}

    def after_update(self, stats: EpisodeStats, cfg: TrainConfig, state: RunState) -> None:
        """Update what the algorithm carries to update k+1, given π^k's estimates ``stats``
        (``state.j_c_prev``, ``state.j_r_prev`` still hold π^{k−1}'s)."""


class Trpo(Algorithm):
    """The reward step of docs/specification.md §2.1 only: η F⁻¹g, with a backtracking line search."""

    name, line_search = "trpo", True

    def step(self, lin, cfg, state):
        return trpo_step(lin.g, lin.F, lin.delta, **_cg(cfg))


class Pcpo(Algorithm):
    """PCPO: the TRPO step along F⁻¹g, then the cost projection in the L-metric."""

    name = "pcpo"

    def step(self, lin, cfg, state):
        return pcpo_step(lin.g, lin.F, lin.delta, lin.c, lin.d, projection=cfg.projection, **_cg(cfg))


class Cpo(Algorithm):
    """CPO's dual solution (recovery step when infeasible), line search with the cost check."""

    name, line_search, cost_checked = "cpo", True, True
    columns = ("nu_c",)

    def step(self, lin, cfg, state):
        return cpo_step(lin.g, lin.F, lin.delta, lin.c, lin.d, **_cg(cfg))

    def progress(self, state, info):
        return {"nu_c": info.nu if math.isfinite(info.nu) else 0.0}  # its dual ν


class Space(Algorithm):
    """SPACE (Eq. 10): reward step, divergence and cost projections; dynamic h_D (Lemma 4.1)."""

    name, needs_baseline = "space", True
    columns = ("h_d",)

    def step(self, lin, cfg, state):
        return space_step(lin.g, lin.F, lin.delta, lin.a, lin.b, lin.c, lin.d, projection=cfg.projection,
                          order=cfg.space_order, max_divergence_kl=cfg.max_divergence_kl, **_cg(cfg))

    def progress(self, state, info):
        return {"h_d": state.h_d}

    def after_update(self, stats, cfg, state):
        if cfg.dynamic_hd:
            state.h_d = next_h_d(state.h_d, stats.cost, state.j_c_prev, stats.return_discounted,
                                 state.j_r_prev, cfg.h_c, cfg.hd_scale, rule=cfg.hd_rule,
                                 j_d=stats.divergence, hd0=cfg.hd0, growth=cfg.hd_growth)


def lagrangian_lambda(cfg: TrainConfig, k: int, fixed: bool) -> float:
    """λ of the f-/d- objective J_R − λ·J_D: fixed, or λ_k = λ_0·β^k annealed towards 0."""
    return cfg.fixed_lambda if fixed else cfg.lambda0 * cfg.lambda_decay ** k


class Penalised(Algorithm):
    """f-/d- variants (docs/specification.md §3.4–§3.5): ``base`` applied to the objective J_R − λ·J_D
    (gradient g − λa)."""

    needs_baseline = True

    def __init__(self, base: Algorithm, fixed: bool):
        self.base, self.fixed = base, fixed
        self.name = f"{'f' if fixed else 'd'}-{base.name}"
        self.line_search, self.cost_checked = base.line_search, base.cost_checked
        self.columns = (*base.columns, "lambda")

    def step(self, lin, cfg, state):
        lam = lagrangian_lambda(cfg, lin.update, self.fixed)
        state.lam = lam
        return self.base.step(lin.replace(g=lin.g - lam * lin.a), cfg, state)

    def objective_gain(self, change, cfg, state):
        return change.reward - (state.lam or 0.0) * change.divergence

    def progress(self, state, info):
        return {**self.base.progress(state, info), "lambda": float("nan") if state.lam is None else state.lam}


class Pretrain(Algorithm):
    """Pre-training: trust-region steps that minimise J_D until J_R(π) ≈ J_R(π_B), then PCPO."""

    name, needs_baseline, needs_baseline_return = "pretrain", True, True
    columns = ("phase",)
    pcpo = Pcpo()

    def init_state(self, state):
        state.phase = "imitate"

    def imitating(self, state) -> bool:
        return state.phase == "imitate"

    def step(self, lin, cfg, state):
        if self.imitating(state):
            return trpo_step(-lin.a, lin.F, lin.delta, **_cg(cfg))
        return self.pcpo.step(lin, cfg, state)

    def objective_gain(self, change, cfg, state):
        return -change.divergence if self.imitating(state) else change.reward

    def progress(self, state, info):
        return {"phase": state.phase}

    def after_update(self, stats, cfg, state):
        target = state.baseline_return
        if self.imitating(state) and target is not None:
            if stats.return_discounted >= target - cfg.pretrain_tolerance * max(abs(target), 1.0):
                state.phase = "reward"


ALGORITHMS: dict[str, Algorithm] = {
    a.name: a
    for a in (Space(), Pcpo(), Cpo(), Trpo(), Penalised(Pcpo(), fixed=True), Penalised(Cpo(), fixed=True),
              Penalised(Pcpo(), fixed=False), Penalised(Cpo(), fixed=False), Pretrain())
}


#: the names of the algorithms, and of those that learn from a baseline policy
ALGORITHM_NAMES = tuple(ALGORITHMS)
NEEDS_BASELINE = tuple(n for n, a in ALGORITHMS.items() if a.needs_baseline)


def get_algorithm(name: str) -> Algorithm:
    if name not in ALGORITHMS:
        raise SpaceRLError(f"unknown algorithm {name!r}; choose one of {', '.join(ALGORITHMS)}")
    return ALGORITHMS[name]


def resolve_config(cfg: TrainConfig) -> TrainConfig:
    """A copy of ``cfg`` with every ``None`` replaced, checked: by the task's Table 1 preset
    (:func:`spacerl.tasks.config_preset`), then by the algorithm's defaults; then the
    algorithm's checks. The run ids of the experiment grids hash this config."""
    algorithm = get_algorithm(cfg.algo)
    out = cfg.resolved(config_preset(cfg.task), algorithm.defaults())
    algorithm.check(out)
    return out


# --- backtracking line search (TRPO, CPO) -------------------------------------------------


def line_search(step: torch.Tensor, info: StepInfo, lin: Linearisation, algorithm: Algorithm,
                cfg: TrainConfig, state: RunState) -> tuple[torch.Tensor, int]:
    """Shrink the step by ``backtrack_ratio`` until KL ≤ δ, the objective does not decrease and
    (for CPO) the cost surrogate stays within max(−d, 0) of its value; 0 if nothing passes.

    While recovering (CPO's infeasible case, or d > 0 for a cost-checked algorithm) the
    objective may decrease. Returns the accepted step and the number of backtracks (−1 when
    the step was rejected).
    """
    recovering = info.case == "infeasible" or (algorithm.cost_checked and lin.d > 0)
    for i in range(cfg.max_backtracks):
        candidate = step * cfg.backtrack_ratio ** i
        ch = lin.surrogate_change(candidate)
        ok = ch.kl <= lin.delta
        ok &= recovering or algorithm.objective_gain(ch, cfg, state) >= 0.0
        if algorithm.cost_checked:
            ok &= ch.cost <= max(-lin.d, 0.0)
        if ok:
            return candidate, i
    return torch.zeros_like(step), -1
