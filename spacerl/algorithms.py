"""The algorithms, each a few lines that turn one update's linearisation into a step Δθ.

Every algorithm of SPEC §3 sees the same :class:`Linearisation` (g, a, b, c, d, F, δ) and
calls one rule of :mod:`spacerl.updates`; adding an algorithm means adding a function here
and a name to :data:`ALGORITHMS`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import torch

from spacerl.config import TrainConfig
from spacerl.updates import StepInfo, cpo_step, pcpo_step, space_step, trpo_step


@dataclass
class SurrogateChange:
    """Changes of the surrogates and the mean KL(π_k ‖ π) for a candidate step."""

    reward: float
    cost: float
    divergence: float
    kl: float


@dataclass
class Linearisation:
    """One update's linearised problem (SPEC §2) at θ^k, plus a way to test a candidate step.

    ``g``, ``a``, ``c``: gradients of the reward, divergence and cost surrogates (per-episode
    units); ``b = J_D(π^k) − h_D^k``; ``d = J_C(π^k) − h_C``; ``F``: v ↦ F·v (damped Fisher).
    """

    g: torch.Tensor
    a: torch.Tensor
    b: float
    c: torch.Tensor
    d: float
    F: Callable[[torch.Tensor], torch.Tensor]
    delta: float
    update: int
    evaluate: Callable[[torch.Tensor], SurrogateChange]


def _cg(cfg: TrainConfig) -> dict:
    return dict(cg_iters=cfg.cg_iters, cg_tol=1e-12, return_info=True)


def _lagrangian_lambda(cfg: TrainConfig, k: int, fixed: bool) -> float:
    """λ of the f-/d- objective J_R − λ·J_D: fixed, or λ_0·β^k annealed towards 0."""
    return cfg.fixed_lambda if fixed else cfg.lambda0 * cfg.lambda_decay ** k


# --- the algorithms ------------------------------------------------------------------------


def space(lin: Linearisation, cfg: TrainConfig, state: dict):
    return space_step(lin.g, lin.F, lin.delta, lin.a, lin.b, lin.c, lin.d, projection=cfg.projection,
                      order=cfg.space_order, **_cg(cfg))


def pcpo(lin, cfg, state):
    return pcpo_step(lin.g, lin.F, lin.delta, lin.c, lin.d, projection=cfg.projection, **_cg(cfg))


def cpo(lin, cfg, state):
    return cpo_step(lin.g, lin.F, lin.delta, lin.c, lin.d, **_cg(cfg))


def trpo(lin, cfg, state):
    return trpo_step(lin.g, lin.F, lin.delta, **_cg(cfg))


def _penalised(rule, fixed: bool):
    """f-/d- variants: the rule applied to the objective J_R − λ·J_D (gradient g − λa)."""

    def algorithm(lin, cfg, state):
        lam = _lagrangian_lambda(cfg, lin.update, fixed)
        state["lambda"] = lam
        return rule(_replace(lin, g=lin.g - lam * lin.a), cfg, state)

    return algorithm


def pretrain(lin, cfg, state):
    """Pre-training: trust-region steps that minimise J_D until J_R(π) ≈ J_R(π_B), then PCPO."""
    if state.get("phase", "imitate") == "imitate":
        return trpo_step(-lin.a, lin.F, lin.delta, **_cg(cfg))
    return pcpo(lin, cfg, state)


def _replace(lin: Linearisation, **changes) -> Linearisation:
    return Linearisation(**{**lin.__dict__, **changes})


ALGORITHMS: dict[str, Callable[[Linearisation, TrainConfig, dict], tuple[torch.Tensor, StepInfo]]] = {
    "space": space,
    "pcpo": pcpo,
    "cpo": cpo,
    "trpo": trpo,
    "f-pcpo": _penalised(pcpo, fixed=True),
    "f-cpo": _penalised(cpo, fixed=True),
    "d-pcpo": _penalised(pcpo, fixed=False),
    "d-cpo": _penalised(cpo, fixed=False),
    "pretrain": pretrain,
}


# --- backtracking line search (TRPO, CPO) -------------------------------------------------


def objective_gain(change: SurrogateChange, cfg: TrainConfig, state: dict) -> float:
    """Improvement of the objective the algorithm maximises (J_R, or J_R − λJ_D for f-/d-)."""
    if cfg.algo.startswith(("f-", "d-")):
        return change.reward - state.get("lambda", 0.0) * change.divergence
    if cfg.algo == "pretrain" and state.get("phase", "imitate") == "imitate":
        return -change.divergence
    return change.reward


def line_search(step: torch.Tensor, info: StepInfo, lin: Linearisation, cfg: TrainConfig, state: dict):
    """Shrink the step by ``backtrack_ratio`` until KL ≤ δ, the objective does not decrease and
    (for CPO) the cost surrogate stays within max(−d, 0) of its value; 0 if nothing passes.

    Returns the accepted step and the number of backtracks (−1 when the step was rejected).
    """
    uses_cost = cfg.algo in ("cpo", "f-cpo", "d-cpo")
    recovering = info.case == "infeasible" or (uses_cost and lin.d > 0)
    for i in range(cfg.max_backtracks):
        candidate = step * cfg.backtrack_ratio ** i
        ch = lin.evaluate(candidate)
        ok = ch.kl <= lin.delta
        ok &= recovering or objective_gain(ch, cfg, state) >= 0.0
        if uses_cost:
            ok &= ch.cost <= max(-lin.d, 0.0)
        if ok:
            return candidate, i
    return torch.zeros_like(step), -1
