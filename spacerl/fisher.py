"""Fisher-vector products F·v of a policy, F = ∇²_θ mean_s KL(π_θk(·|s) ‖ π_θ(·|s)) at θ = θk.

At θ = θk the Hessian of the mean KL equals the Fisher information of π_θk (docs/specification.md §2), so
F·v is a Hessian-vector product of the mean KL (Pearlmutter's trick: differentiate
(∇KL)ᵀv once more). The gradient graph is built once and reused for every product, which is
what conjugate gradient calls repeatedly.
"""

from __future__ import annotations

import functools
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


def _mean_layers(policy: torch.nn.Module):
    """(input transform, layers) of the mean of a Gaussian MLP or CNN policy, or ``None``."""
    from spacerl.policies import GaussianCNNPolicy, GaussianMLPPolicy, flat_obs

    if isinstance(policy, GaussianMLPPolicy):
        return flat_obs, list(policy.mean_net)
    if isinstance(policy, GaussianCNNPolicy):
        return (lambda obs: obs.permute(0, 3, 1, 2) * (1.0 / 255.0)), [*policy.trunk.net, "flatten", *policy.head]
    return None


def supports_jvp_fisher(policy: torch.nn.Module) -> bool:
    """Whether :func:`make_gaussian_fisher_vector_product` handles ``policy``."""
    layers = _mean_layers(policy)
    ok = (torch.nn.Linear, torch.nn.Conv2d, torch.nn.Tanh, torch.nn.ReLU)
    return layers is not None and all(m == "flatten" or isinstance(m, ok) for m in layers[1])


def _tangent(module, h_in: torch.Tensor, h_out: torch.Tensor, dh: torch.Tensor | None, v: dict):
    """The forward-mode derivative of one layer: its output's change for the input change ``dh``
    (``None``: zero) and the parameter changes ``v`` (keyed by parameter)."""
    F = torch.nn.functional
    if module == "flatten":
        return None if dh is None else dh.flatten(1)
    if isinstance(module, torch.nn.Linear):
        out = F.linear(h_in, v[module.weight], v[module.bias])
        return out if dh is None else out + F.linear(dh, module.weight)
    if isinstance(module, torch.nn.Conv2d):
        conv = functools.partial(F.conv2d, stride=module.stride, padding=module.padding, dilation=module.dilation,
                                 groups=module.groups)
        out = conv(h_in, v[module.weight], v[module.bias])
        return out if dh is None else out + conv(dh, module.weight)
    if dh is None:
        return None
    if isinstance(module, torch.nn.Tanh):
        return dh * (1.0 - h_out * h_out)
    if isinstance(module, torch.nn.ReLU):
        return dh * (h_out > 0)
    raise TypeError(f"no forward-mode rule for {type(module).__name__}")


def _dense_backward(record, g: torch.Tensor, grad_of: dict) -> None:
    """Add Jᵀ·g of an MLP (Linear, Tanh, ReLU layers) to ``grad_of[parameter]``."""
    for m, h_in, h_out in reversed(record):
        if isinstance(m, torch.nn.Linear):
            grad_of[m.weight].addmm_(g.T, h_in)
            grad_of[m.bias].add_(g.sum(0))
            g = g @ m.weight
        elif isinstance(m, torch.nn.Tanh):
            g = g * (1.0 - h_out * h_out)
        elif isinstance(m, torch.nn.ReLU):
            g = g * (h_out > 0)


def _patches(h: torch.Tensor, conv: torch.nn.Conv2d) -> torch.Tensor:
    """The convolution's input patches, (B, L, C_in·kh·kw) in the weight's (C_in, kh, kw) order
    (``unfold``, transposed; one strided copy, twice as fast here, where there is no padding)."""
    if conv.padding != (0, 0) or conv.dilation != (1, 1):
        return torch.nn.functional.unfold(h, conv.kernel_size, dilation=conv.dilation, padding=conv.padding,
                                          stride=conv.stride).transpose(1, 2)
    (kh, kw), (sh, sw) = conv.kernel_size, conv.stride
    B, C, H, W = h.shape
    ho, wo = (H - kh) // sh + 1, (W - kw) // sw + 1
    sB, sC, sH, sW = h.stride()
    return h.as_strided((B, ho, wo, C, kh, kw), (sB, sh * sH, sw * sW, sC, sH, sW)).reshape(B, ho * wo, C * kh * kw)


def _conv_jacobian(record, conv_outs: list, mean: torch.Tensor, convs: list) -> torch.Tensor:
    """The Jacobian of the mean (B, K) in the parameters of the convolutions ``convs``, per state
    and output: (B·K, Σ numel), columns in the order [weight, bias] of each convolution.

    The derivative of output k in a convolution's weight is, per state, G (C_out × L) times the
    unfolded input (L × C_in·kh·kw), G = ∂μ_k/∂(the convolution's output, ``conv_outs``, in the
    graph): one reverse pass per action dimension, then one batched product per convolution.
    """
    B, K = mean.shape
    Gs = [torch.empty(B, K, out.shape[1], out[0, 0].numel(), dtype=mean.dtype, device=mean.device) for out in conv_outs]
    for k in range(K):
        e = torch.zeros_like(mean)
        e[:, k] = 1.0
        for G, g in zip(Gs, torch.autograd.grad(mean, conv_outs, grad_outputs=e, retain_graph=True)):
            G[:, k] = g.reshape(B, g.shape[1], -1)
    inputs = {id(m): h for m, h, _ in record if m != "flatten"}
    blocks = []
    for m, G in zip(convs, Gs):
        blocks.append(torch.bmm(G.reshape(B, -1, G.shape[-1]), _patches(inputs[id(m)], m)).reshape(B * K, -1))
        blocks.append(G.sum(-1).reshape(B * K, -1))  # the bias
    del Gs
    return torch.cat(blocks, dim=1)


def make_gaussian_fisher_vector_product(
    policy: torch.nn.Module,
    obs_fns: Sequence[Callable[[], torch.Tensor]],
    damping: float = 0.0,
    conv_jacobian: bool = True,
) -> Callable[[torch.Tensor], torch.Tensor]:
    """v ↦ (F + damping·I) v for a Gaussian MLP or CNN policy (state-independent ``log_std``), as
    Jᵀ·Σ⁻¹·J·v instead of differentiating the KL's gradient a second time
    (:func:`make_fisher_vector_product`, the reference it is tested against: the same F to float
    rounding).

    At θ = θk the Hessian of mean_s KL(π_θk ‖ π_θ) is, per state, Jᵀ diag(σ⁻²) J in the mean's
    parameters (J = ∂μ/∂θ), 2·I in ``log_std`` (shared by all states), and zero between the
    two. ``obs_fns`` evaluate the observations of the subsample's chunks; the vector's layout is
    that of ``policy.parameters()``.

    J·v is a forward-mode pass, layer by layer on the activations of one forward evaluation; Jᵀ·u
    a reverse pass by hand for the dense layers. A CNN's convolutions — most of the arithmetic,
    the first one above all — would cost two convolutions over every frame per product; with
    ``conv_jacobian`` (default) their part of J is built once instead (per state and action
    dimension, :func:`_conv_jacobian`: 222 MB for 2,000 car-racing frames) and every product
    takes it in two matrix-vector products. Without it the reverse pass goes through autograd's
    graph of the forward evaluation.
    """
    if damping < 0:
        raise ValueError(f"damping must be non-negative, got {damping}")
    if not supports_jvp_fisher(policy):
        raise TypeError(f"no Jacobian Fisher-vector product for {type(policy).__name__}")
    pre, layers = _mean_layers(policy)
    params = list(policy.parameters())
    log_std = policy.log_std
    mean_params = [p for p in params if p is not log_std]
    sizes = [p.numel() for p in params]
    convs = [m for m in layers if isinstance(m, torch.nn.Conv2d)]
    first_dense = next((i for i, m in enumerate(layers) if isinstance(m, torch.nn.Linear)), len(layers))
    explicit = bool(convs) and conv_jacobian and all(layers.index(m) < first_dense for m in convs)
    conv_params = [q for m in convs for q in (m.weight, m.bias)] if explicit else []
    if explicit and any(m.bias is None for m in convs):
        explicit, conv_params = False, []
    chunks = []
    total = 0
    for fn in obs_fns:
        h = pre(fn())
        record, conv_outs = [], []
        for m in layers:
            out = h.flatten(1) if m == "flatten" else m(h)
            record.append((m, h.detach(), out.detach()))
            if m in convs:
                conv_outs.append(out)
            h = out
        if explicit:  # J of the convolutions now; afterwards only the dense layers' activations are needed
            jac = _conv_jacobian(record, conv_outs, h, convs).detach()
            record = [r for i, r in enumerate(record) if i >= first_dense or r[0] == "flatten"]
            chunks.append((record, None, jac))
        else:
            chunks.append((record, h, None))  # h: the mean, with the graph the reverse pass uses
        total += len(h)
        del conv_outs, h
    inv_var = torch.exp(-2.0 * log_std.detach()) / total
    # a reverse pass by hand where no convolution needs one (a few small matrix products:
    # autograd's per-call overhead is most of it at these sizes), else through autograd's graph
    by_hand = explicit or not convs

    def fvp(v: torch.Tensor) -> torch.Tensor:
        v = v.to(log_std.dtype)
        pieces = [piece.view_as(p) for piece, p in zip(torch.split(v, sizes), params)]
        by_param = dict(zip(params, pieces))
        grads = [torch.zeros_like(p) for p in mean_params]
        grad_of = dict(zip(mean_params, grads))
        v_conv = torch.cat([by_param[q].reshape(-1) for q in conv_params]) if explicit else None
        g_conv = torch.zeros_like(v_conv) if explicit else None
        for record, mean, jac in chunks:
            with torch.no_grad():
                d = None
                for m, h_in, h_out in record:
                    d = _tangent(m, h_in, h_out, d, by_param)
                if explicit:
                    jv = (jac @ v_conv).view_as(d)
                    d = d + jv
                u = d * inv_var
                if by_hand:
                    _dense_backward(record, u, grad_of)
                    if explicit:
                        g_conv += jac.T @ u.reshape(-1)
                    continue
            part = torch.autograd.grad(mean, mean_params, grad_outputs=u, retain_graph=True)
            for g, q in zip(grads, part):
                g += q
        if explicit:
            for q, piece in zip(conv_params, torch.split(g_conv, [q.numel() for q in conv_params])):
                grad_of[q].copy_(piece.view_as(q))
        it = iter(grads)
        out = torch.cat([(2.0 * piece if p is log_std else next(it)).reshape(-1) for piece, p in zip(pieces, params)])
        return out + damping * v if damping else out

    return fvp
