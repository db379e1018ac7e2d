"""KL divergences against Monte Carlo, Fisher-vector products against the explicit Hessian."""

import numpy as np
import pytest
import torch
from torch.func import functional_call, grad, vmap

from spacerl.distributions import Categorical, DiagGaussian, kl_categorical, kl_diag_gaussian
from spacerl.fisher import make_fisher_vector_product
from spacerl.policies import CategoricalMLPPolicy, GaussianMLPPolicy, build_policy
from spacerl.updates import conjugate_gradient


def test_gaussian_kl_closed_form_vs_monte_carlo():
    g = torch.Generator().manual_seed(0)
    mp, mq = torch.randn(3, generator=g, dtype=torch.float64), torch.randn(3, generator=g, dtype=torch.float64)
    lp, lq = 0.3 * torch.randn(3, generator=g, dtype=torch.float64), 0.3 * torch.randn(3, generator=g, dtype=torch.float64)
    p, q = DiagGaussian(mp, lp), DiagGaussian(mq, lq)
    n = 400_000
    x = mp + lp.exp() * torch.randn(n, 3, generator=g, dtype=torch.float64)
    samples = DiagGaussian(mp.expand(n, 3), lp).log_prob(x) - DiagGaussian(mq.expand(n, 3), lq).log_prob(x)
    mc, se = samples.mean().item(), samples.std().item() / np.sqrt(n)
    exact = p.kl(q).item()
    assert abs(exact - mc) < 4 * se
    ref = torch.distributions.kl_divergence(
        torch.distributions.Normal(mp, lp.exp()), torch.distributions.Normal(mq, lq.exp())).sum().item()
    assert exact == pytest.approx(ref, rel=1e-12)
    assert kl_diag_gaussian(mp, lp, mp, lp).item() == pytest.approx(0.0, abs=1e-15)


def test_categorical_kl_closed_form_vs_monte_carlo():
    g = torch.Generator().manual_seed(1)
    lp, lq = torch.randn(5, generator=g, dtype=torch.float64), torch.randn(5, generator=g, dtype=torch.float64)
    p, q = Categorical(lp), Categorical(lq)
    n = 400_000
    a = torch.multinomial(lp.softmax(-1), n, replacement=True, generator=g)
    samples = torch.log_softmax(lp, -1)[a] - torch.log_softmax(lq, -1)[a]
    mc, se = samples.mean().item(), samples.std().item() / np.sqrt(n)
    assert abs(p.kl(q).item() - mc) < 4 * se
    assert kl_categorical(lp, lp).item() == pytest.approx(0.0, abs=1e-15)


def test_gaussian_log_prob_and_entropy_match_torch():
    m, ls = torch.randn(4, 2, dtype=torch.float64), torch.randn(2, dtype=torch.float64) * 0.2
    x = torch.randn(4, 2, dtype=torch.float64)
    d = DiagGaussian(m, ls)
    ref = torch.distributions.Normal(m, ls.exp().expand_as(m))
    assert torch.allclose(d.log_prob(x), ref.log_prob(x).sum(-1))
    assert torch.allclose(d.entropy(), ref.entropy().sum(-1))


def explicit_kl_hessian(policy, obs):
    """∇²_θ mean KL(π_θk ‖ π_θ) at θk by autograd.functional.hessian on the flat parameters."""
    names = [n for n, _ in policy.named_parameters()]
    shapes = [p.shape for _, p in policy.named_parameters()]
    theta_k = torch.cat([p.detach().reshape(-1) for p in policy.parameters()])
    ref = policy.distribution(obs).detach()

    def mean_kl(theta):
        params, i = {}, 0
        for name, shape in zip(names, shapes):
            k = int(np.prod(shape))
            params[name] = theta[i:i + k].reshape(shape)
            i += k
        return ref.kl(_distribution_with(policy, params, obs)).mean()

    return torch.autograd.functional.hessian(mean_kl, theta_k)


def _distribution_with(policy, params, obs):
    class Wrapper(torch.nn.Module):
        def __init__(self, p):
            super().__init__()
            self.p = p

        def forward(self, o):
            d = self.p.distribution(o)
            return (d.mean, d.log_std) if isinstance(d, DiagGaussian) else d.logits

    out = functional_call(Wrapper(policy), {f"p.{k}": v for k, v in params.items()}, (obs,))
    if isinstance(out, tuple):
        return DiagGaussian(*out)
    return Categorical(out)


@pytest.mark.parametrize("kind", ["gaussian", "categorical"])
@pytest.mark.parametrize("damping", [0.0, 0.1])
def test_fisher_vector_product_equals_kl_hessian(kind, damping):
    torch.manual_seed(0)
    if kind == "gaussian":
        policy = GaussianMLPPolicy(3, 2, hidden=(4,), init_log_std=-0.3).double()
    else:
        policy = CategoricalMLPPolicy(3, 4, hidden=(4,)).double()
    # make the output layer non-trivial (it is initialised tiny)
    with torch.no_grad():
        for p in policy.parameters():
            p.add_(0.5 * torch.randn_like(p))
    obs = torch.randn(16, 3, dtype=torch.float64)
    H = explicit_kl_hessian(policy, obs)
    fvp = make_fisher_vector_product(lambda: policy.distribution(obs), list(policy.parameters()), damping)
    for _ in range(3):
        v = torch.randn(H.shape[0], dtype=torch.float64)
        assert torch.allclose(fvp(v), H @ v + damping * v, rtol=1e-9, atol=1e-12)
    # H is a Fisher: symmetric positive semi-definite
    assert torch.allclose(H, H.T, atol=1e-12)
    assert torch.linalg.eigvalsh(H).min() > -1e-10


def test_fisher_equals_expected_score_outer_product():
    """F = E_s E_a∼π [∇log π ∇log πᵀ], estimated by Monte Carlo on a tiny Gaussian policy."""
    torch.manual_seed(1)
    policy = GaussianMLPPolicy(2, 1, hidden=(3,), init_log_std=-0.2).double()
    with torch.no_grad():
        for p in policy.parameters():
            p.add_(0.5 * torch.randn_like(p))
    obs = torch.randn(4, 2, dtype=torch.float64)
    params = list(policy.parameters())
    fvp = make_fisher_vector_product(lambda: policy.distribution(obs), params)
    n = sum(p.numel() for p in params)
    F = torch.stack([fvp(e) for e in torch.eye(n, dtype=torch.float64)])
    g = torch.Generator().manual_seed(2)
    obs_rep = obs.repeat(15000, 1)
    a = policy.distribution(obs_rep).sample(g).detach()
    named = {k: v.detach() for k, v in policy.named_parameters()}

    def logp_one(ps, o, act):
        return _distribution_with(policy, ps, o[None]).log_prob(act[None]).sum()

    scores = vmap(grad(logp_one), in_dims=(None, 0, 0))(named, obs_rep, a)
    S = torch.cat([scores[k].reshape(len(a), -1) for k in named], dim=1)
    outer = S[:, :, None] * S[:, None, :]
    F_mc, se = outer.mean(0), outer.std(0) / len(a) ** 0.5
    assert ((F - F_mc).abs() <= 5 * se + 1e-9).all()
    assert (F - F_mc).abs().max() < 0.1 * F.abs().max()


def test_cg_on_fisher_solves_the_natural_gradient():
    torch.manual_seed(3)
    policy = GaussianMLPPolicy(3, 2, hidden=(5,)).double()
    obs = torch.randn(64, 3, dtype=torch.float64)
    params = list(policy.parameters())
    fvp = make_fisher_vector_product(lambda: policy.distribution(obs), params, damping=1e-2)
    n = sum(p.numel() for p in params)
    F = torch.stack([fvp(e) for e in torch.eye(n, dtype=torch.float64)])
    b = torch.randn(n, dtype=torch.float64)
    x = conjugate_gradient(fvp, b)
    assert torch.allclose(x, torch.linalg.solve(F, b), rtol=1e-6, atol=1e-8)


def test_build_policy_round_trip_and_rejects_unknown_kinds():
    p = GaussianMLPPolicy(9, 2, hidden=(64, 32))
    q = build_policy(p.spec)
    assert isinstance(q, GaussianMLPPolicy) and q.spec == p.spec
    with pytest.raises(ValueError, match="unknown policy kind"):
        build_policy({"kind": "os.system", "obs_dim": 1})
    with pytest.raises(ValueError, match="invalid"):
        build_policy({"kind": "gaussian_mlp", "obs_dim": 1, "act_dim": 1, "evil": 3})
