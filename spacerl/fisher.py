"""Fisher-vector products F·v of a policy, F = ∇²_θ mean_s KL(π_θk(·|s) ‖ π_θ(·|s)) at θ = θk.

At θ = θk the Hessian of the mean KL equals the Fisher information of π_θk (docs/specification.md §2), so
F·v is a Hessian-vector product of the mean KL (Pearlmutter's trick: differentiate
(∇KL)ᵀv once more). The gradient graph is built once and reused for every product, which is
what conjugate gradient calls repeatedly.
"""

from __future__ import annotations

from typing import Callable, Sequence

import torch

from spacerl.distributions import Distribution


def flat_grad(output: torch.Tensor, params: Sequence[torch.Tensor], **kwargs) -> torch.Tensor:
    """∂output/∂params as one flat vector (zeros for parameters the output does not use)."""
    grads = torch.autograd.grad(output, params, allow_unused=True, **kwargs)
    return torch.cat([(torch.zeros_like(p) if g is None else g).reshape(-1) for p, g in zip(params, grads)])


def make_fisher_vector_product(
    dist_fn: Callable[[], Distribution] | Sequence[Callable[[], Distribution]],
    params: Sequence[torch.Tensor],
    damping: float = 0.0,
) -> Callable[[torch.Tensor], torch.Tensor]:
    """Return v ↦ (F + damping·I) v for the distributions ``dist_fn()`` (a batch over states).

    ``dist_fn`` evaluates the policy at its current parameters ``params``; the reference
    distribution is the same evaluation, detached, so F is the Fisher at the current θ. A
    list of callables is a batch evaluated in chunks: F is then the Fisher of the mean KL over
    all their states (each chunk weighted by its number of states).
    """
    if damping < 0:
        raise ValueError(f"damping must be non-negative, got {damping}")
    params = list(params)
    fns = [dist_fn] if callable(dist_fn) else list(dist_fn)
    kls = []
    for fn in fns:
        dist = fn()
        kls.append(dist.detach().kl(dist))
    total = sum(len(k) for k in kls)
    mean_kl = kls[0].mean() if len(kls) == 1 else sum(k.sum() for k in kls) / total
    grad_kl = flat_grad(mean_kl, params, create_graph=True)

    def fvp(v: torch.Tensor) -> torch.Tensor:
        v = v.to(grad_kl.dtype)
        hv = flat_grad(grad_kl @ v, params, retain_graph=True)
        return hv + damping * v if damping else hv

    return fvp
