"""The update rules: each turns the linearised quantities of one policy update into a step Δθ.

Pure functions, no environment and no network. Notation of docs/specification.md §2 (the paper's Eq. 10,
19–21, 27, 33, 39):

* ``g``  ascent direction of the reward surrogate (∇J_R),
* ``a``, ``b``  divergence constraint aᵀΔθ + b ≤ 0, with b = J_D(π^k) − h_D^k,
* ``c``, ``d``  cost constraint cᵀΔθ + d ≤ 0, with d = J_C(π^k) − h_C,
* ``F``  Fisher information of π^k: a square matrix (numpy array, scipy sparse matrix or torch
  tensor, solved exactly by Cholesky) or a callable v ↦ F·v such as a function or a scipy
  ``LinearOperator`` (solved by conjugate gradient),
* ``delta``  trust-region size: ½ Δθᵀ F Δθ ≤ δ,
* ``projection``  ``"kl"`` projects in the metric L = F, ``"l2"`` in L = I.

All rules share three pieces: the natural-gradient reward step (Eq. 27) and the projection
of a point onto a half-space in the L-metric (Eq. 33/39); they differ only in how they chain
them, which each function below shows in a few lines.

Vectors may be numpy arrays or torch tensors; the step comes back with the type, dtype and
device of ``g``. The arithmetic is done in float64.

Degenerate inputs have defined results (never NaN):

* gᵀF⁻¹g ≤ ``eps`` (no reward direction): the reward step is zero.
* aᵀL⁻¹a ≤ ``eps`` or cᵀL⁻¹c ≤ ``eps`` (a vanishing constraint gradient): the linearised
  constraint does not depend on Δθ, no step can change its value, so it is dropped (its
  projection is skipped; CPO solves the unconstrained problem).
* F not positive definite (or singular, when conjugate gradient diverges):
  :class:`~spacerl.cg.NotPositiveDefiniteError` (a ``ValueError``). A matrix F is symmetrised,
  ½(F + Fᵀ), before its Cholesky factorisation.
* Conjugate gradient (callable F) runs until ‖r‖ ≤ ``cg_tol``·‖v‖ (default 1e-12, or 1e-6
  when g is float32/float16) or ``cg_iters`` products (default 10·n).
* Non-finite inputs, mismatched shapes, unknown options: ``ValueError``.

Every rule takes ``return_info=True`` to also return a :class:`StepInfo` describing what it did.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Callable, Union

import numpy as np
import torch

from spacerl.cg import NotPositiveDefiniteError, conjugate_gradient

__all__ = [
    "StepInfo",
    "NotPositiveDefiniteError",
    "trpo_step",
    "pcpo_step",
    "cpo_step",
    "space_step",
    "HD_RULES",
    "next_h_d",
    "conjugate_gradient",
]

Vector = Union[np.ndarray, torch.Tensor]
FisherLike = Union[np.ndarray, torch.Tensor, Callable[[Vector], Vector]]

PROJECTIONS = ("kl", "l2")
ORDERS = ("paper", "sequential", "alternating")
DEFAULT_EPS = 1e-12


@dataclass
class StepInfo:
    """What a rule did: the stages' multipliers and which case of the rule applied.

    ``eta`` is the reward step length η = sqrt(2δ / gᵀF⁻¹g) (0 when the reward step is zero);
    ``nu_a`` and ``nu_c`` the projection multipliers (the step moves by −ν L⁻¹v; 0 when the
    constraint was already satisfied); for CPO ``lam``/``nu`` are its dual variables.
    ``dropped`` names constraints ignored because their gradient vanished; ``order`` lists
    the projections in the order they were applied.
    """

    rule: str
    case: str = "regular"
    eta: float = 0.0
    nu_a: float = 0.0
    nu_c: float = 0.0
    lam: float = float("nan")
    nu: float = float("nan")
    dropped: tuple = ()
    order: tuple = ()
    extra: dict = field(default_factory=dict)


# --------------------------------------------------------------------------------------------
# Array plumbing: float64 working copies of the inputs, and one solver for F⁻¹v.


class _Problem:
    """float64 copies of the vectors and a solver of F x = v, all of ``g``'s kind."""

    def __init__(self, g, F, *, cg_iters=None, cg_tol=None, name="g"):
        self.is_torch = isinstance(g, torch.Tensor)
        if self.is_torch:
            self.out_dtype = g.dtype if g.dtype.is_floating_point else torch.float64
            self.device = g.device
        else:
            g = np.asarray(g)
            self.out_dtype = g.dtype if np.issubdtype(g.dtype, np.floating) else np.float64
        self.g = self.vec(g, name)
        self.n = int(self.g.shape[0])
        if cg_tol is None:  # what the dtype of F's products can reach
            low = self.out_dtype in (torch.float32, torch.float16, torch.bfloat16, np.float32, np.float16)
            cg_tol = 1e-6 if low else 1e-12
        self.cg_iters, self.cg_tol = cg_iters, cg_tol
        self._chol = None
        self._matvec = None
        if callable(F) and not isinstance(F, (np.ndarray, torch.Tensor)):
            self._setup_callable(F)
        else:
            self._setup_matrix(F)

    # conversion ------------------------------------------------------------------------
    def vec(self, v, name: str):
        if self.is_torch:
            v = torch.as_tensor(v).to(device=self.device, dtype=torch.float64)
        else:
            if isinstance(v, torch.Tensor):
                v = v.detach().cpu().numpy()
            v = np.asarray(v, dtype=np.float64)
        if v.ndim != 1:
            raise ValueError(f"{name} must be a 1-D vector, got shape {tuple(v.shape)}")
        if hasattr(self, "n") and v.shape[0] != self.n:
            raise ValueError(f"{name} has {v.shape[0]} entries but g has {self.n}")
        if not bool(np.isfinite(v).all() if not self.is_torch else torch.isfinite(v).all()):
            raise ValueError(f"{name} contains NaN or infinite entries")
        return v

    def out(self, x):
        if self.is_torch:
            return x.to(dtype=self.out_dtype, device=self.device)
        return x.astype(self.out_dtype, copy=False)

    def zeros(self):
        return self.g * 0.0

    # solving ---------------------------------------------------------------------------
    def _setup_matrix(self, F):
        import scipy.sparse

        if scipy.sparse.issparse(F):
            F = F.toarray()
        if self.is_torch:
            M = torch.as_tensor(F).to(device=self.device, dtype=torch.float64)
        else:
            M = np.asarray(F.detach().cpu().numpy() if isinstance(F, torch.Tensor) else F, dtype=np.float64)
        if tuple(M.shape) != (self.n, self.n):
            raise ValueError(f"F must be a {self.n}x{self.n} matrix or a callable, got shape {tuple(M.shape)}")
        finite = torch.isfinite(M).all() if self.is_torch else np.isfinite(M).all()
        if not bool(finite):
            raise ValueError("F contains NaN or infinite entries")
        M = 0.5 * (M + M.T)
        try:
            if self.is_torch:
                L, info = torch.linalg.cholesky_ex(M)
                if int(info) != 0:
                    raise np.linalg.LinAlgError
            else:
                L = np.linalg.cholesky(M)
        except np.linalg.LinAlgError:
            raise NotPositiveDefiniteError("F is not positive definite (its Cholesky factorisation failed)") from None
        self._chol = L

    def _setup_callable(self, F):
        g_dtype = self.out_dtype
        is_torch = self.is_torch

        def matvec(v):
            return self.vec(F(v.to(g_dtype) if is_torch else v.astype(g_dtype)), "F(v)")

        self._matvec = matvec

    def quad(self, v) -> float:
        """vᵀFv."""
        if self._chol is not None:
            w = self._chol.T @ v
            return _dot(w, w)
        return _dot(v, self._matvec(v))

    def solve(self, v):
        """F⁻¹v."""
        if self._chol is not None:
            if self.is_torch:
                return torch.cholesky_solve(v[:, None], self._chol)[:, 0]
            import scipy.linalg

            return scipy.linalg.cho_solve((self._chol, True), v)
        return conjugate_gradient(self._matvec, v, max_iter=self.cg_iters, tol=self.cg_tol)


def _dot(x, y) -> float:
    return float((x * y).sum())


def _check_scalar(value, name: str) -> float:
    try:
        value = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a real number, got {value!r}") from None
    if not math.isfinite(value):
        raise ValueError(f"{name} must be finite, got {value}")
    return value


def _check_delta(delta) -> float:
    delta = _check_scalar(delta, "delta")
    if delta <= 0:
        raise ValueError(f"delta (the trust-region size) must be positive, got {delta}")
    return delta


def _check_choice(value, name: str, choices) -> str:
    if value not in choices:
        raise ValueError(f"unknown {name} {value!r}; choose one of {', '.join(choices)}")
    return value


# --------------------------------------------------------------------------------------------
# The shared stages.


def _reward_step(P: _Problem, delta: float, eps: float):
    """Eq. 19/27: argmax gᵀx s.t. ½xᵀFx ≤ δ, i.e. x = η F⁻¹g with η = sqrt(2δ / gᵀF⁻¹g)."""
    finv_g = P.solve(P.g)
    q = _dot(P.g, finv_g)
    if q < -eps:
        raise NotPositiveDefiniteError(f"F is not positive definite: gᵀF⁻¹g = {q:.3g} < 0")
    if q <= eps:
        return P.zeros(), 0.0, finv_g, q
    eta = math.sqrt(2.0 * delta / q)
    return eta * finv_g, eta, finv_g, q


class _HalfSpace:
    """The linearised constraint vᵀx + offset ≤ 0 with its L-metric direction L⁻¹v."""

    def __init__(self, name: str, v, offset: float, P: _Problem, projection: str, eps: float):
        self.name, self.v, self.offset = name, v, offset
        self.linv_v = P.solve(v) if projection == "kl" else v
        self.norm2 = _dot(v, self.linv_v)  # vᵀL⁻¹v
        if self.norm2 < -eps:
            raise NotPositiveDefiniteError(f"F is not positive definite: {name}ᵀF⁻¹{name} = {self.norm2:.3g} < 0")
        self.dropped = self.norm2 <= eps

    def project(self, x):
        """Eq. 20/33 (and 21/39): argmin ½(y−x)ᵀL(y−x) s.t. vᵀy + offset ≤ 0; returns (y, ν)."""
        if self.dropped:
            return x, 0.0
        nu = max(0.0, (_dot(self.v, x) + self.offset) / self.norm2)
        if nu == 0.0:
            return x, 0.0
        return x - nu * self.linv_v, nu


def _capped(P: _Problem, x, y, max_kl: float | None):
    """y, or x + s·(y − x) with s < 1 so that the move's KL ½(y − x)ᵀF(y − x) is ``max_kl``
    when it is larger (a cap on one projection step: an option beyond the paper)."""
    if max_kl is None:
        return y
    move = y - x
    kl = 0.5 * P.quad(move)
    if kl <= max_kl:
        return y
    return x + math.sqrt(max_kl / kl) * move


def _finish(P: _Problem, x, info: StepInfo, return_info: bool):
    step = P.out(x)
    return (step, info) if return_info else step


# --------------------------------------------------------------------------------------------
# The rules.


def trpo_step(g, F, delta, *, eps=DEFAULT_EPS, cg_iters=None, cg_tol=None, return_info=False):
    """TRPO (docs/specification.md §3.1, the reward step of Eq. 19/27): Δθ = sqrt(2δ / gᵀF⁻¹g) F⁻¹g."""
    delta = _check_delta(delta)
    P = _Problem(g, F, cg_iters=cg_iters, cg_tol=cg_tol)
    x, eta, _, _ = _reward_step(P, delta, eps)
    info = StepInfo("trpo", case="regular" if eta > 0 else "zero-gradient", eta=eta)
    return _finish(P, x, info, return_info)


def pcpo_step(
    g, F, delta, c, d, projection="kl", *, eps=DEFAULT_EPS, cg_iters=None, cg_tol=None, return_info=False
):
    """PCPO (Yang et al. 2020): the reward step along F⁻¹g, then the cost projection.

    Δθ = η F⁻¹g − max(0, (η cᵀF⁻¹g + d) / cᵀL⁻¹c) L⁻¹c,  η = sqrt(2δ / gᵀF⁻¹g).
    """
    delta, d = _check_delta(delta), _check_scalar(d, "d")
    projection = _check_choice(projection, "projection", PROJECTIONS)
    P = _Problem(g, F, cg_iters=cg_iters, cg_tol=cg_tol)
    cost = _HalfSpace("c", P.vec(c, "c"), d, P, projection, eps)

    x, eta, _, _ = _reward_step(P, delta, eps)
    x, nu_c = cost.project(x)

    info = StepInfo(
        "pcpo", case="regular" if eta > 0 else "zero-gradient", eta=eta, nu_c=nu_c,
        dropped=("c",) if cost.dropped else (), order=("c",),
    )
    return _finish(P, x, info, return_info)


def space_step(
    g, F, delta, a, b, c, d, projection="kl", order="paper", *,
    eps=DEFAULT_EPS, cg_iters=None, cg_tol=None, return_info=False, max_divergence_kl=None,
):
    """SPACE: the reward step, the projection onto the region around π_B, the cost projection.

    ``order="paper"`` (Eq. 10, the default): both projections are taken from θ^{k+1/3},

        Δθ = η F⁻¹g − max(0, (η aᵀF⁻¹g + b) / aᵀL⁻¹a) L⁻¹a − max(0, (η cᵀF⁻¹g + d) / cᵀL⁻¹c) L⁻¹c.

    ``order="sequential"``: the exact chain of Eq. 19–21, the cost projection applied to
    θ^{k+2/3}. ``order="alternating"``: Theorem 5.1's order — when θ^k is inside the cost set
    but outside the divergence region (d ≤ 0 < b), project onto the cost set first and onto
    the divergence region last; otherwise divergence first and cost last (as "sequential").

    ``max_divergence_kl`` (beyond the paper, default ``None``): the divergence projection's own
    move is shortened along its direction to this KL, ½ΔᵀFΔ, when it would be larger.
    """
    delta = _check_delta(delta)
    b, d = _check_scalar(b, "b"), _check_scalar(d, "d")
    projection = _check_choice(projection, "projection", PROJECTIONS)
    order = _check_choice(order, "order", ORDERS)
    P = _Problem(g, F, cg_iters=cg_iters, cg_tol=cg_tol)
    div = _HalfSpace("a", P.vec(a, "a"), b, P, projection, eps)
    cost = _HalfSpace("c", P.vec(c, "c"), d, P, projection, eps)

    x_reward, eta, _, _ = _reward_step(P, delta, eps)
    nu = {"a": 0.0, "c": 0.0}
    if order == "paper":
        # Both projections from θ^{k+1/3}; their corrections add up (Eq. 10).
        x = x_reward
        for half in (div, cost):
            y, nu[half.name] = half.project(x_reward)
            if half is div:
                y = _capped(P, x_reward, y, max_divergence_kl)
            x = x + (y - x_reward)
        applied = ("a", "c")
    else:
        chain = (cost, div) if (order == "alternating" and d <= 0 < b) else (div, cost)
        x = x_reward
        for half in chain:
            y, nu[half.name] = half.project(x)
            x = _capped(P, x, y, max_divergence_kl) if half is div else y
        applied = tuple(h.name for h in chain)

    info = StepInfo(
        "space", case="regular" if eta > 0 else "zero-gradient", eta=eta, nu_a=nu["a"], nu_c=nu["c"],
        dropped=tuple(h.name for h in (div, cost) if h.dropped), order=applied,
    )
    return _finish(P, x, info, return_info)


def cpo_step(g, F, delta, c, d, *, eps=DEFAULT_EPS, cg_iters=None, cg_tol=None, return_info=False):
    """CPO (Achiam et al. 2017): max gᵀx s.t. ½xᵀFx ≤ δ, cᵀx + d ≤ 0, through its dual.

    With q = gᵀF⁻¹g, r = gᵀF⁻¹c, s = cᵀF⁻¹c, A = q − r²/s, B = 2δ − d²/s:

    * ``"infeasible"`` (d > 0 and B ≤ 0: no point of the trust region satisfies the constraint,
      or only one when B = 0): the recovery step x = −sqrt(2δ / s) F⁻¹c;
    * ``"inactive"`` (d < 0 and B ≤ 0, the whole trust region satisfies it): the TRPO step;
    * otherwise the dual max over λ ≥ 0 of the concave
      D(λ) = −A/(2λ) − λB/2 + rd/s where ν = (λd + r)/s > 0, and −q/(2λ) − λδ where ν = 0,
      whose solution gives x = (F⁻¹g − ν F⁻¹c)/λ (``"constrained"`` when ν > 0, else
      ``"unconstrained"``).

    Degenerate cases: c vanishing drops the constraint (TRPO step); g vanishing gives the
    smallest feasible step (0, or the projection of 0 onto the constraint); g parallel to c
    in the F-metric (A = 0) gives the F-smallest optimal step −(d/s) F⁻¹c.
    The backtracking line search is the training loop's job, not this function's.
    """
    delta, d = _check_delta(delta), _check_scalar(d, "d")
    P = _Problem(g, F, cg_iters=cg_iters, cg_tol=cg_tol)
    c = P.vec(c, "c")

    finv_g = P.solve(P.g)
    finv_c = P.solve(c)
    q, r, s = _dot(P.g, finv_g), _dot(P.g, finv_c), _dot(c, finv_c)
    if q < -eps or s < -eps:
        raise NotPositiveDefiniteError("F is not positive definite (a quadratic form vᵀF⁻¹v is negative)")

    def result(x, case, lam=float("nan"), nu=float("nan"), dropped=()):
        info = StepInfo("cpo", case=case, lam=lam, nu=nu, dropped=dropped)
        return _finish(P, x, info, return_info)

    if s <= eps:  # the constraint does not depend on the step: solve the TRPO problem
        if q <= eps:
            return result(P.zeros(), "zero-gradient", dropped=("c",))
        lam = math.sqrt(q / (2.0 * delta))
        return result(finv_g / lam, "unconstrained", lam=lam, nu=0.0, dropped=("c",))

    B = 2.0 * delta - d * d / s
    if d > 0 and B <= 0:  # B = 0: the recovery point is the only feasible one
        return result(-math.sqrt(2.0 * delta / s) * finv_c, "infeasible")
    if q <= eps:  # flat objective: the smallest feasible step
        if d <= 0:
            return result(P.zeros(), "zero-gradient", nu=0.0)
        return result(-(d / s) * finv_c, "zero-gradient", nu=0.0)
    if d < 0 and B <= 0:
        lam = math.sqrt(q / (2.0 * delta))
        return result(finv_g / lam, "inactive", lam=lam, nu=0.0)

    A = max(q - r * r / s, 0.0)
    B = max(B, 0.0)

    # Region where ν(λ) = (λd + r)/s > 0 ("a") and where ν = 0 ("b"), as intervals of λ ≥ 0.
    inf = math.inf
    if d < 0:
        lam_mid = -r / d
        region_a = (0.0, lam_mid) if r > 0 else None
        region_b = (max(lam_mid, 0.0), inf)
    elif d > 0:
        lam_mid = -r / d
        region_a = (max(lam_mid, 0.0), inf)
        region_b = (0.0, lam_mid) if r < 0 else None
    else:
        region_a = (0.0, inf) if r > 0 else None
        region_b = (0.0, inf) if r <= 0 else None

    def clip(lam, region):
        return min(max(lam, region[0]), region[1])

    candidates = []
    if region_a is not None:
        lam_a_free = math.sqrt(A / B) if B > 0 else inf
        lam_a = clip(lam_a_free, region_a)
        if lam_a > 0:
            val = -A / (2 * lam_a) - lam_a * B / 2 + r * d / s if math.isfinite(lam_a) else -inf
        else:  # A = 0: sup of D_a as λ → 0⁺ is rd/s
            val = r * d / s
        candidates.append((val, "a", lam_a, lam_a == lam_a_free))
    if region_b is not None:
        lam_b = clip(math.sqrt(q / (2.0 * delta)), region_b)
        val = -q / (2 * lam_b) - lam_b * delta if lam_b > 0 else -inf
        candidates.append((val, "b", lam_b, True))
    val, which, lam, interior = max(candidates, key=lambda t: t[0])

    if which == "b":
        return result(finv_g / lam, "unconstrained", lam=lam, nu=0.0)
    nu = max(0.0, (lam * d + r) / s)
    if interior or lam == 0.0:
        # Stable form of (F⁻¹g − νF⁻¹c)/λ at λ = sqrt(A/B): the F-orthogonal part of g scaled
        # to fill the trust region, plus the move onto the constraint's boundary.
        finv_g_perp = finv_g - (r / s) * finv_c
        x = -(d / s) * finv_c
        if A > eps * q and B > 0:
            x = x + math.sqrt(B / A) * finv_g_perp
        return result(x, "constrained", lam=lam, nu=nu)
    return result((finv_g - nu * finv_c) / lam, "constrained" if nu > 0 else "unconstrained", lam=lam, nu=nu)


#: The rules for h_D^{k+1} (``hd_rule``); all but "paper" are beyond the paper (docs/algorithms.md).
HD_RULES = ("paper", "cost_ratio", "jd_growth", "geometric")


def next_h_d(h_d, j_c, j_c_prev, j_r, j_r_prev, h_c, scale=10.0, rule="paper", j_d=None, hd0=None, growth=0.1):
    """The practical rule of Lemma 4.1 for the divergence threshold h_D^{k+1}.

    It acts when the learner got worse: J_C(π^k) > J_C(π^{k−1}) or J_R(π^k) < J_R(π^{k−1});
    otherwise h_D^{k+1} = h_D^k. ``j_c_prev``/``j_r_prev`` may be ``None`` at the first update
    (no previous policy): h_D is then unchanged. When it acts, by ``rule``:

    * ``"paper"``: h_D^{k+1} = h_D^k + scale·(J_C − h_C)² (the increment has the cost's units squared);
    * ``"cost_ratio"`` (beyond the paper): h_D^{k+1} = h_D^k + scale·h_D^0·ρ², ρ = (J_C − h_C)/(|J_C| + |h_C|)
      (ρ = 0 when both are 0): the same in every cost unit, and at most scale·h_D^0 per update;
    * ``"jd_growth"`` (beyond the paper): h_D^{k+1} = max(h_D^k, (1 + growth)·J_D^k): the set is widened
      to just beyond where the learner is, in the divergence's own units, whatever J_C − h_C is;
    * ``"geometric"`` (beyond the paper): h_D^{k+1} = (1 + growth)·h_D^k: a release by a fixed factor,
      free of the cost's units and of J_C − h_C, that takes about ln(J_D/h_D)/ln(1 + growth) firings to
      reach a far baseline's J_D.
    """
    h_d = _check_scalar(h_d, "h_d")
    j_c, j_r, h_c = _check_scalar(j_c, "j_c"), _check_scalar(j_r, "j_r"), _check_scalar(h_c, "h_c")
    scale = _check_scalar(scale, "scale")
    if scale < 0:
        raise ValueError(f"scale must be non-negative, got {scale}")
    if rule not in HD_RULES:
        raise ValueError(f"unknown h_D rule {rule!r}; choose one of {', '.join(HD_RULES)}")
    if j_c_prev is None or j_r_prev is None:
        return h_d
    j_c_prev, j_r_prev = _check_scalar(j_c_prev, "j_c_prev"), _check_scalar(j_r_prev, "j_r_prev")
    if not (j_c > j_c_prev or j_r < j_r_prev):
        return h_d
    if rule == "paper":
        return h_d + scale * (j_c - h_c) ** 2
    if rule == "cost_ratio":
        hd0 = _check_scalar(hd0, "hd0")
        denom = abs(j_c) + abs(h_c)
        ratio = (j_c - h_c) / denom if denom > 0 else 0.0
        return h_d + scale * hd0 * ratio ** 2
    growth = _check_scalar(growth, "growth")
    if growth < 0:
        raise ValueError(f"growth must be non-negative, got {growth}")
    if rule == "geometric":
        return (1.0 + growth) * h_d
    return max(h_d, (1.0 + growth) * _check_scalar(j_d, "j_d"))
    j_c_prev, j_r_prev = _check_scalar(j_c_prev, "j_c_prev"), _check_scalar(j_r_prev, "j_r_prev")
    if j_c > j_c_prev or j_r < j_r_prev:
        return h_d + scale * (j_c - h_c) ** 2
    return h_d
