"""Conjugate gradient for ``F x = b`` with F symmetric positive definite, given only v ↦ F·v.

Works on 1-D numpy arrays and torch tensors alike (the matrix-vector product decides the
type); scalars are carried as Python floats.
"""

from __future__ import annotations

import math
from typing import Callable, TypeVar

import numpy as np

V = TypeVar("V")


class NotPositiveDefiniteError(ValueError):
    """The matrix given as F is not positive definite (found through a direction p with pᵀFp ≤ 0)."""


def _dot(x, y) -> float:
    with np.errstate(over="ignore", invalid="ignore"):  # a diverging iteration is detected, not warned about
        return float((x * y).sum())


def conjugate_gradient(
    matvec: Callable[[V], V],
    b: V,
    max_iter: int | None = None,
    tol: float = 1e-12,
) -> V:
    """Solve ``F x = b`` by conjugate gradient (Hestenes & Stiefel), starting from x = 0.

    ``matvec(v)`` must return F·v for a vector of b's type. Iterates until the residual
    satisfies ‖r‖ ≤ tol·‖b‖ or ``max_iter`` iterations are done (default 10·n, enough for
    an exact solve of small problems; TRPO-style training passes a small number such as 10 and
    gets the truncated-CG approximation). ``b = 0`` gives ``x = 0``.

    Raises :class:`NotPositiveDefiniteError` when a search direction has non-positive or
    non-finite curvature pᵀFp, or the iteration diverges (a singular F), so an indefinite F
    never yields a silent wrong answer.
    """
    n = int(b.shape[0])
    if max_iter is None:
        max_iter = 10 * n
    if max_iter < 1:
        raise ValueError(f"max_iter must be at least 1, got {max_iter}")
    x = b * 0.0
    r = b * 1.0
    p = b * 1.0
    rr = _dot(r, r)
    if not math.isfinite(rr):
        raise ValueError("conjugate_gradient: the right-hand side is not finite")
    b_norm = math.sqrt(rr)
    if b_norm == 0.0:
        return x
    for _ in range(max_iter):
        fp = matvec(p)
        p_fp = _dot(p, fp)
        if not (p_fp > 0.0) or not math.isfinite(p_fp):
            raise NotPositiveDefiniteError(
                f"F is not positive definite: conjugate gradient met a direction with pᵀFp = {p_fp:.3g}"
            )
        alpha = rr / p_fp
        x = x + alpha * p
        r = r - alpha * fp
        rr_new = _dot(r, r)
        if not (math.isfinite(alpha) and math.isfinite(rr_new) and math.isfinite(_dot(x, x))):
            raise NotPositiveDefiniteError(
                "conjugate gradient diverged: F is singular or not positive definite"
            )
        if math.sqrt(rr_new) <= tol * b_norm:
            break
        p = r + (rr_new / rr) * p
        rr = rr_new
    return x
