"""The update rules against independent solutions: closed forms, SLSQP, KKT conditions."""

import math

import numpy as np
import pytest
import torch
from scipy.optimize import minimize

from spacerl.cg import NotPositiveDefiniteError, conjugate_gradient
from spacerl.updates import cpo_step, next_h_d, pcpo_step, space_step, trpo_step

RTOL_EXACT = 1e-6  # exact answers
RTOL_OPT = 2e-4  # answers of a generic optimiser (SLSQP stops at its own tolerance)


def rel_err(x, y):
    x, y = np.asarray(x, dtype=np.float64), np.asarray(y, dtype=np.float64)
    return np.linalg.norm(x - y) / max(np.linalg.norm(y), 1e-300)


def random_pd(rng, n, cond=50.0):
    """A random symmetric positive-definite matrix with the given condition number."""
    Q, _ = np.linalg.qr(rng.standard_normal((n, n)))
    eig = np.exp(rng.uniform(0, math.log(cond), n))
    return (Q * eig) @ Q.T


def problem(seed, n=8):
    rng = np.random.default_rng(seed)
    F = random_pd(rng, n)
    g, a, c = rng.standard_normal((3, n))
    return rng, F, g, a, c


# ----- independent closed forms (docs/specification.md §2), written out with explicit inverses ---


def closed_reward(F, g, delta):
    Fi = np.linalg.inv(F)
    return math.sqrt(2 * delta / (g @ Fi @ g)) * (Fi @ g)


def closed_projection(x, v, off, L):
    Li = np.linalg.inv(L)
    return x - max(0.0, (v @ x + off) / (v @ Li @ v)) * (Li @ v)


def closed_space_paper(F, g, delta, a, b, c, d, L):
    """Eq. 10 literally."""
    Fi, Li = np.linalg.inv(F), np.linalg.inv(L)
    eta = math.sqrt(2 * delta / (g @ Fi @ g))
    return (
        eta * Fi @ g
        - max(0.0, (eta * a @ Fi @ g + b) / (a @ Li @ a)) * (Li @ a)
        - max(0.0, (eta * c @ Fi @ g + d) / (c @ Li @ c)) * (Li @ c)
    )


# ----- a generic optimiser --------------------------------------------------------------------


def slsqp(fun, jac, x0, cons):
    res = minimize(fun, x0, jac=jac, constraints=cons, method="SLSQP", options={"ftol": 1e-15, "maxiter": 2000})
    # status 8 ("positive directional derivative in line search") means SLSQP cannot improve
    # further at this precision; accept it when the point is feasible.
    feasible = all(con["fun"](res.x) >= -1e-10 for con in cons)
    assert res.success or (res.status == 8 and feasible), res.message
    return res.x


def slsqp_reward(F, g, delta):
    cons = [{"type": "ineq", "fun": lambda x: delta - 0.5 * x @ F @ x, "jac": lambda x: -(F @ x)}]
    return slsqp(lambda x: -g @ x, lambda x: -g, np.zeros_like(g), cons)


def slsqp_projection(x0, v, off, L):
    cons = [{"type": "ineq", "fun": lambda x: -(v @ x + off), "jac": lambda x: -v}]
    return slsqp(lambda x: 0.5 * (x - x0) @ L @ (x - x0), lambda x: L @ (x - x0), x0.copy(), cons)


def slsqp_cpo(F, g, delta, c, d):
    cons = [
        {"type": "ineq", "fun": lambda x: delta - 0.5 * x @ F @ x, "jac": lambda x: -(F @ x)},
        {"type": "ineq", "fun": lambda x: -(c @ x + d), "jac": lambda x: -c},
    ]
    best = None
    # SLSQP is local; the problem is convex, but start from a few points to be safe.
    for x0 in (np.zeros_like(g), -0.01 * c, 0.01 * g):
        x = slsqp(lambda x: -g @ x, lambda x: -g, x0, cons)
        if best is None or g @ x > g @ best:
            best = x
    return best


# ----- TRPO -------------------------------------------------------------------------------------


@pytest.mark.parametrize("seed", range(5))
def test_trpo_matches_closed_form_and_optimiser(seed):
    _, F, g, _, _ = problem(seed)
    delta = 0.01
    x = trpo_step(g, F, delta)
    assert rel_err(x, closed_reward(F, g, delta)) < RTOL_EXACT
    assert rel_err(x, slsqp_reward(F, g, delta)) < RTOL_OPT
    assert 0.5 * x @ F @ x == pytest.approx(delta, rel=1e-9)  # on the trust-region boundary


def test_trpo_step_is_natural_not_plain_gradient():
    # The known bug elsewhere: stepping along g instead of F⁻¹g. With a non-isotropic F the
    # two directions differ; ours must be parallel to F⁻¹g.
    F = np.diag([1.0, 100.0])
    g = np.array([1.0, 1.0])
    x = trpo_step(g, F, 0.5)
    nat = np.linalg.solve(F, g)
    cos = x @ nat / (np.linalg.norm(x) * np.linalg.norm(nat))
    assert cos == pytest.approx(1.0, abs=1e-12)
    assert abs(x @ g / (np.linalg.norm(x) * np.linalg.norm(g))) < 0.8


# ----- PCPO -------------------------------------------------------------------------------------


@pytest.mark.parametrize("projection", ["kl", "l2"])
@pytest.mark.parametrize("seed", range(6))
def test_pcpo_matches_closed_form_and_optimiser(seed, projection):
    rng, F, g, _, c = problem(seed)
    delta = 0.02
    d = rng.uniform(-0.3, 0.3)
    L = F if projection == "kl" else np.eye(len(g))
    x, info = pcpo_step(g, F, delta, c, d, projection=projection, return_info=True)
    x1 = closed_reward(F, g, delta)
    assert rel_err(x, closed_projection(x1, c, d, L)) < RTOL_EXACT
    assert rel_err(x, slsqp_projection(x1, c, d, L)) < RTOL_OPT
    assert c @ x + d <= 1e-9  # the linearised cost constraint holds after the projection
    assert info.nu_c >= 0


def test_pcpo_leaves_feasible_step_alone():
    rng, F, g, _, c = problem(11)
    x1 = trpo_step(g, F, 0.01)
    d = -(c @ x1) - 1.0  # comfortably satisfied at θ^{k+1/2}
    x, info = pcpo_step(g, F, 0.01, c, d, return_info=True)
    assert np.array_equal(x, x1) and info.nu_c == 0.0


# ----- SPACE ------------------------------------------------------------------------------------


@pytest.mark.parametrize("projection", ["kl", "l2"])
@pytest.mark.parametrize("seed", range(8))
def test_space_paper_order_matches_eq10(seed, projection):
    rng, F, g, a, c = problem(seed, n=10)
    delta = 0.01
    # constraints violated by the reward step in at least some seeds (b, d around 0)
    b, d = rng.uniform(-0.2, 0.2, 2)
    L = F if projection == "kl" else np.eye(len(g))
    x = space_step(g, F, delta, a, b, c, d, projection=projection, order="paper")
    assert rel_err(x, closed_space_paper(F, g, delta, a, b, c, d, L)) < RTOL_EXACT


@pytest.mark.parametrize("projection", ["kl", "l2"])
@pytest.mark.parametrize("seed", range(6))
def test_a_cap_on_the_divergence_projection_shortens_only_that_move(seed, projection):
    """max_divergence_kl (beyond the paper): the divergence correction of Eq. 10 is scaled so that
    ½ΔᵀFΔ equals the cap when it was larger; the reward step and the cost correction stay."""
    rng, F, g, a, c = problem(300 + seed, n=9)
    delta, b, d = 0.01, 0.5, rng.uniform(-0.2, 0.2)  # b > 0: outside the divergence region, a large move
    L = F if projection == "kl" else np.eye(len(g))
    x_r = closed_reward(F, g, delta)
    div_move = closed_projection(x_r, a, b, L) - x_r
    cost_move = closed_projection(x_r, c, d, L) - x_r
    kl = 0.5 * div_move @ F @ div_move
    assert kl > 0
    for cap in (kl / 10, kl * 10):
        x = space_step(g, F, delta, a, b, c, d, projection=projection, max_divergence_kl=cap)
        scale = min(1.0, math.sqrt(cap / kl))
        assert rel_err(x, x_r + scale * div_move + cost_move) < RTOL_EXACT
    assert rel_err(space_step(g, F, delta, a, b, c, d, projection=projection, max_divergence_kl=kl * 10),
                   space_step(g, F, delta, a, b, c, d, projection=projection)) < RTOL_EXACT
    # through a Fisher-vector product (CG) and in the sequential order the cap holds as well
    y = space_step(torch.as_tensor(g), lambda v: torch.as_tensor(F) @ v, delta, torch.as_tensor(a), b,
                   torch.as_tensor(c), -10.0, projection=projection, order="sequential", max_divergence_kl=kl / 4)
    move = y.numpy() - x_r
    assert abs(0.5 * move @ F @ move - kl / 4) < 1e-6 * kl


@pytest.mark.parametrize("projection", ["kl", "l2"])
@pytest.mark.parametrize("seed", range(6))
def test_space_sequential_is_the_chain_of_projections(seed, projection):
    rng, F, g, a, c = problem(100 + seed, n=7)
    delta = 0.01
    b, d = rng.uniform(-0.2, 0.2, 2)
    L = F if projection == "kl" else np.eye(len(g))
    x = space_step(g, F, delta, a, b, c, d, projection=projection, order="sequential")
    x1 = slsqp_reward(F, g, delta)
    x2 = slsqp_projection(x1, a, b, L)
    x3 = slsqp_projection(x2, c, d, L)
    assert rel_err(x, x3) < RTOL_OPT
    # and exactly the closed-form chain
    exact = closed_projection(closed_projection(closed_reward(F, g, delta), a, b, L), c, d, L)
    assert rel_err(x, exact) < RTOL_EXACT
    assert c @ x + d <= 1e-9  # the last projection's constraint holds


def test_space_orders_differ_when_both_projections_are_active():
    rng, F, g, a, c = problem(3, n=6)
    x1 = closed_reward(F, g, 0.01)
    b, d = -(a @ x1) + 0.05, -(c @ x1) + 0.05  # both violated at θ^{k+1/3}
    paper = space_step(g, F, 0.01, a, b, c, d, order="paper")
    seq = space_step(g, F, 0.01, a, b, c, d, order="sequential")
    assert rel_err(paper, seq) > 1e-3


def test_space_alternating_order_follows_theorem_5_1():
    rng, F, g, a, c = problem(4, n=6)
    delta = 0.01
    x1 = closed_reward(F, g, delta)
    L = F
    # θ^k inside the cost set (d ≤ 0) but outside the divergence region (b > 0):
    # cost projection first, divergence last.
    b, d = 0.05, -0.001
    x, info = space_step(g, F, delta, a, b, c, d, order="alternating", return_info=True)
    expect = closed_projection(closed_projection(x1, c, d, L), a, b, L)
    assert info.order == ("c", "a")
    assert rel_err(x, expect) < RTOL_EXACT
    assert a @ x + b <= 1e-9
    # θ^k inside the divergence region: divergence first, cost last (= sequential)
    b, d = -0.001, 0.05
    x, info = space_step(g, F, delta, a, b, c, d, order="alternating", return_info=True)
    assert info.order == ("a", "c")
    assert rel_err(x, space_step(g, F, delta, a, b, c, d, order="sequential")) < 1e-12


def test_space_without_active_constraints_is_trpo():
    rng, F, g, a, c = problem(5)
    x1 = trpo_step(g, F, 0.01)
    x, info = space_step(g, F, 0.01, a, -abs(a @ x1) - 1, c, -abs(c @ x1) - 1, return_info=True)
    assert np.array_equal(x, x1)
    assert info.nu_a == 0 and info.nu_c == 0


def test_space_kkt_of_each_projection():
    """Eq. 28–32: L(θ* − θ^{k+1/3}) + λ a = 0, λ ≥ 0, aᵀΔθ + b = 0 when λ > 0."""
    rng, F, g, a, c = problem(6)
    x1 = closed_reward(F, g, 0.01)
    b = -(a @ x1) + 0.1
    x, info = space_step(g, F, 0.01, a, b, c, -1e3, order="sequential", return_info=True)
    assert info.nu_a > 0 and info.nu_c == 0
    assert np.allclose(F @ (x - x1) + info.nu_a * a, 0, atol=1e-10)
    assert a @ x + b == pytest.approx(0, abs=1e-10)


# ----- CPO --------------------------------------------------------------------------------------


def cpo_cases(n_per_case=4):
    """Random problems spread over CPO's cases (by where d puts the constraint)."""
    out = []
    for seed in range(n_per_case):
        for kind in ("inactive", "active", "violated", "infeasible", "boundary"):
            out.append((seed, kind))
    return out


def make_cpo(seed, kind, n=8):
    rng, F, g, _, c = problem(1000 + seed, n)
    delta = 0.01
    s = c @ np.linalg.solve(F, c)
    reach = math.sqrt(2 * delta * s)  # max |cᵀx| over the trust region
    x_trpo = closed_reward(F, g, delta)
    if kind == "inactive":
        d = -reach * rng.uniform(1.1, 2.0)
    elif kind == "active":  # feasible now, the TRPO step would violate
        d = -abs(c @ x_trpo) * rng.uniform(0.1, 0.9)
        if c @ x_trpo < 0:
            c = -c
    elif kind == "violated":
        d = reach * rng.uniform(0.1, 0.9)
    elif kind == "infeasible":
        d = reach * rng.uniform(1.1, 2.0)
    else:
        d = 0.0
    return F, g, delta, c, d


@pytest.mark.parametrize("seed,kind", cpo_cases())
def test_cpo_matches_optimiser(seed, kind):
    F, g, delta, c, d = make_cpo(seed, kind)
    x, info = cpo_step(g, F, delta, c, d, return_info=True)
    if kind == "infeasible":
        assert info.case == "infeasible"
        s = c @ np.linalg.solve(F, c)
        expect = -math.sqrt(2 * delta / s) * np.linalg.solve(F, c)
        assert rel_err(x, expect) < RTOL_EXACT
        return
    ref = slsqp_cpo(F, g, delta, c, d)
    assert rel_err(x, ref) < RTOL_OPT, info
    assert 0.5 * x @ F @ x <= delta * (1 + 1e-9)
    assert c @ x + d <= 1e-9
    if kind == "inactive":
        assert info.case == "inactive"
        assert rel_err(x, closed_reward(F, g, delta)) < RTOL_EXACT


@pytest.mark.parametrize("seed,kind", [(s, k) for s, k in cpo_cases() if k != "infeasible"])
def test_cpo_kkt(seed, kind):
    """Stationarity g = λFx + νc, λ,ν ≥ 0, feasibility and complementary slackness."""
    F, g, delta, c, d = make_cpo(seed, kind)
    x, info = cpo_step(g, F, delta, c, d, return_info=True)
    lam, nu = info.lam, info.nu
    assert lam > 0 and nu >= 0
    assert np.allclose(lam * F @ x + nu * c, g, atol=1e-9 * np.linalg.norm(g))
    assert lam * (0.5 * x @ F @ x - delta) == pytest.approx(0, abs=1e-10)
    assert nu * (c @ x + d) == pytest.approx(0, abs=1e-10)


def test_cpo_constraint_gradient_parallel_to_reward():
    """g = αc: the optimum set is a piece of the hyperplane; we return its F-smallest point."""
    rng, F, g, _, c = problem(7)
    g = 2.0 * c
    delta = 0.01
    s = c @ np.linalg.solve(F, c)
    d = -0.5 * math.sqrt(2 * delta * s)  # TRPO step would cross the boundary
    x, info = cpo_step(g, F, delta, c, d, return_info=True)
    assert np.all(np.isfinite(x))
    assert c @ x + d == pytest.approx(0, abs=1e-10)
    assert rel_err(x, -(d / s) * np.linalg.solve(F, c)) < RTOL_EXACT
    assert g @ x == pytest.approx(slsqp_cpo(F, g, delta, c, d) @ g, rel=1e-5)


# ----- degenerate inputs --------------------------------------------------------------------


def test_zero_reward_gradient():
    rng, F, _, a, c = problem(8)
    g = np.zeros(8)
    assert np.array_equal(trpo_step(g, F, 0.01), np.zeros(8))
    # PCPO with a zero gradient projects θ^k itself onto the cost set
    x = pcpo_step(g, F, 0.01, c, 0.3)
    assert rel_err(x, closed_projection(np.zeros(8), c, 0.3, F)) < RTOL_EXACT
    x = space_step(g, F, 0.01, a, -1.0, c, -1.0)
    assert np.array_equal(x, np.zeros(8))
    x, info = cpo_step(g, F, 0.01, c, -1.0, return_info=True)
    assert np.array_equal(x, np.zeros(8)) and info.case == "zero-gradient"
    x = cpo_step(g, F, 0.01, c, 0.01)
    assert c @ x + 0.01 == pytest.approx(0, abs=1e-12)


def test_zero_constraint_gradients_are_dropped():
    rng, F, g, a, c = problem(9)
    zero = np.zeros(8)
    x1 = trpo_step(g, F, 0.01)
    for projection in ("kl", "l2"):
        x, info = pcpo_step(g, F, 0.01, zero, 5.0, projection=projection, return_info=True)
        assert np.array_equal(x, x1) and info.dropped == ("c",)
        x, info = space_step(g, F, 0.01, zero, 5.0, zero, 5.0, projection=projection, return_info=True)
        assert np.array_equal(x, x1) and set(info.dropped) == {"a", "c"}
        x, info = space_step(g, F, 0.01, zero, 5.0, c, -1e6, projection=projection, return_info=True)
        assert np.array_equal(x, x1) and info.dropped == ("a",)
    x, info = cpo_step(g, F, 0.01, zero, 5.0, return_info=True)
    assert rel_err(x, x1) < 1e-12 and info.dropped == ("c",)


def test_not_positive_definite_is_an_error():
    rng, F, g, a, c = problem(10)
    bad = F.copy()
    bad[0, 0] = -5.0
    bad_op = lambda v: bad @ v  # noqa: E731
    for F_ in (bad, bad_op, -F, lambda v: -F @ v):
        with pytest.raises(NotPositiveDefiniteError):
            trpo_step(g, F_, 0.01)
        with pytest.raises(NotPositiveDefiniteError):
            space_step(g, F_, 0.01, a, 0.0, c, 0.0)
        with pytest.raises(NotPositiveDefiniteError):
            cpo_step(g, F_, 0.01, c, 0.0)


def test_bad_inputs_are_value_errors():
    rng, F, g, a, c = problem(12)
    with pytest.raises(ValueError, match="delta"):
        trpo_step(g, F, -1.0)
    with pytest.raises(ValueError, match="NaN"):
        trpo_step(np.full(8, np.nan), F, 0.01)
    with pytest.raises(ValueError, match="entries"):
        pcpo_step(g, F, 0.01, c[:3], 0.0)
    with pytest.raises(ValueError, match="matrix"):
        trpo_step(g, F[:3, :3], 0.01)
    with pytest.raises(ValueError, match="projection"):
        pcpo_step(g, F, 0.01, c, 0.0, projection="l1")
    with pytest.raises(ValueError, match="order"):
        space_step(g, F, 0.01, a, 0.0, c, 0.0, order="random")
    with pytest.raises(ValueError, match="d must be finite"):
        pcpo_step(g, F, 0.01, c, float("inf"))


# ----- array types --------------------------------------------------------------------------


def all_rules(g, F, a, c, b=0.05, d=0.05, delta=0.01):
    return {
        "trpo": trpo_step(g, F, delta),
        "pcpo-kl": pcpo_step(g, F, delta, c, d, projection="kl"),
        "pcpo-l2": pcpo_step(g, F, delta, c, d, projection="l2"),
        "cpo": cpo_step(g, F, delta, c, d),
        "space-kl": space_step(g, F, delta, a, b, c, d, projection="kl"),
        "space-l2-seq": space_step(g, F, delta, a, b, c, d, projection="l2", order="sequential"),
        "space-alt": space_step(g, F, delta, a, 0.05, c, -0.01, order="alternating"),
    }


def test_numpy_torch_and_matrix_free_agree():
    rng, F, g, a, c = problem(13, n=12)
    ref = all_rules(g, F, a, c)
    t = lambda v: torch.tensor(v, dtype=torch.float64)  # noqa: E731
    variants = {
        "torch-matrix": all_rules(t(g), t(F), t(a), t(c)),
        "numpy-callable": all_rules(g, lambda v: F @ v, a, c),
        "torch-callable": all_rules(t(g), lambda v: t(F) @ v, t(a), t(c)),
    }
    for name, got in variants.items():
        for rule, x in got.items():
            if name.startswith("torch"):
                assert isinstance(x, torch.Tensor) and x.dtype == torch.float64, (name, rule)
            else:
                assert isinstance(x, np.ndarray) and x.dtype == np.float64, (name, rule)
            assert rel_err(np.asarray(x), ref[rule]) < RTOL_EXACT, (name, rule)


def test_output_dtype_follows_g():
    rng, F, g, a, c = problem(14)
    x = space_step(g.astype(np.float32), F, 0.01, a, 0.1, c, 0.1)
    assert x.dtype == np.float32
    gt = torch.tensor(g, dtype=torch.float32)
    seen = []

    def fvp(v):  # the callable sees g's type and dtype
        seen.append((type(v), v.dtype))
        return torch.tensor(F, dtype=torch.float32) @ v

    x = space_step(gt, fvp, 0.01, torch.tensor(a), 0.1, torch.tensor(c), 0.1)
    assert x.dtype == torch.float32
    assert set(seen) == {(torch.Tensor, torch.float32)}
    ref = space_step(g, F, 0.01, a, 0.1, c, 0.1)
    assert rel_err(x.numpy(), ref) < 1e-4  # float32 products


# ----- conjugate gradient -------------------------------------------------------------------


@pytest.mark.parametrize("seed", range(4))
def test_cg_matches_direct_solve(seed):
    rng = np.random.default_rng(seed)
    n = 30
    F = random_pd(rng, n, cond=1e3)
    b = rng.standard_normal(n)
    x = conjugate_gradient(lambda v: F @ v, b)
    assert rel_err(x, np.linalg.solve(F, b)) < RTOL_EXACT
    xt = conjugate_gradient(lambda v: torch.tensor(F) @ v, torch.tensor(b))
    assert isinstance(xt, torch.Tensor) and rel_err(xt.numpy(), np.linalg.solve(F, b)) < RTOL_EXACT


def test_cg_truncated_and_exact_in_n_steps():
    rng = np.random.default_rng(0)
    F = random_pd(rng, 5, cond=10)
    b = rng.standard_normal(5)
    x5 = conjugate_gradient(lambda v: F @ v, b, max_iter=5)
    assert rel_err(x5, np.linalg.solve(F, b)) < 1e-8  # n steps suffice in exact arithmetic
    x1 = conjugate_gradient(lambda v: F @ v, b, max_iter=1)
    alpha = (b @ b) / (b @ F @ b)  # one step = steepest descent with exact line search
    assert rel_err(x1, alpha * b) < 1e-12
    assert np.array_equal(conjugate_gradient(lambda v: F @ v, np.zeros(5)), np.zeros(5))


def test_cg_detects_indefinite_matrix():
    F = np.diag([1.0, -1.0, 2.0])
    with pytest.raises(NotPositiveDefiniteError):
        conjugate_gradient(lambda v: F @ v, np.ones(3))


# ----- dynamic h_D (Lemma 4.1) --------------------------------------------------------------


def test_next_h_d_rule():
    # cost went up: grow by 10·(J_C − h_C)²
    assert next_h_d(5.0, j_c=8.0, j_c_prev=7.0, j_r=1.0, j_r_prev=0.0, h_c=5.0) == pytest.approx(5.0 + 10 * 9)
    # reward went down: grow
    assert next_h_d(5.0, 4.0, 6.0, 0.5, 1.0, 5.0) == pytest.approx(5.0 + 10 * 1)
    # both improved: unchanged
    assert next_h_d(5.0, 4.0, 6.0, 2.0, 1.0, 5.0) == 5.0
    # scale is a parameter; equal values do not trigger
    assert next_h_d(2.0, 7.0, 6.0, 0.0, 0.0, 5.0, scale=1.0) == pytest.approx(6.0)
    assert next_h_d(2.0, 6.0, 6.0, 1.0, 1.0, 5.0) == 2.0
    # first update: no previous policy
    assert next_h_d(3.0, 9.0, None, 1.0, None, 5.0) == 3.0
    with pytest.raises(ValueError):
        next_h_d(3.0, float("nan"), 1.0, 1.0, 1.0, 5.0)


def test_next_h_d_rules_beyond_the_paper():
    """cost_ratio: + scale·h_D^0·((J_C − h_C)/(|J_C| + |h_C|))², the same in every cost unit and at
    most scale·h_D^0; jd_growth: max(h_D, (1 + growth)·J_D), which does not vanish at J_C = h_C.
    Both act only when the paper's condition holds (J_C rose or J_R fell)."""
    # cost_ratio, exact: J_C 8, h_C 5 -> ρ = 3/13
    got = next_h_d(5.0, 8.0, 7.0, 1.0, 0.0, 5.0, scale=10.0, rule="cost_ratio", hd0=5.0)
    assert got == pytest.approx(5.0 + 10.0 * 5.0 * (3 / 13) ** 2, rel=1e-14)
    # invariant to the cost's unit: costs and h_C × 1000 give the same h_D (the paper's rule does not)
    big = next_h_d(5.0, 8000.0, 7000.0, 1.0, 0.0, 5000.0, scale=10.0, rule="cost_ratio", hd0=5.0)
    assert big == pytest.approx(got, rel=1e-12)
    assert next_h_d(5.0, 8000.0, 7000.0, 1.0, 0.0, 5000.0) > 1000 * next_h_d(5.0, 8.0, 7.0, 1.0, 0.0, 5.0)
    # h_C = 0 (the traffic tasks): any J_C > 0 gives the largest increment, scale·h_D^0, never more
    assert next_h_d(1.0, 3627.0, 1.0, 0.0, 0.0, 0.0, scale=10.0, rule="cost_ratio", hd0=10.0) == pytest.approx(101.0)
    assert next_h_d(1.0, 0.0, -1.0, 0.0, 0.0, 0.0, rule="cost_ratio", hd0=10.0) == 1.0  # 0/0: no increment
    # jd_growth: widened to 1.1·J_D when it acts, never narrowed, unchanged when the learner improved
    assert next_h_d(5.0, 5.0, 4.0, 1.0, 1.0, 5.0, rule="jd_growth", j_d=20.0) == pytest.approx(22.0)
    assert next_h_d(5.0, 5.0, 4.0, 1.0, 1.0, 5.0, rule="paper") == 5.0  # the paper's vanishes at J_C = h_C
    assert next_h_d(30.0, 5.0, 4.0, 1.0, 1.0, 5.0, rule="jd_growth", j_d=20.0) == 30.0
    assert next_h_d(5.0, 4.0, 6.0, 2.0, 1.0, 5.0, rule="jd_growth", j_d=20.0) == 5.0
    assert next_h_d(5.0, 5.0, 4.0, 1.0, 1.0, 5.0, rule="jd_growth", j_d=20.0, growth=0.5) == pytest.approx(30.0)
    assert next_h_d(5.0, 9.0, None, 1.0, None, 5.0, rule="jd_growth", j_d=20.0) == 5.0
    # geometric: × (1 + growth) when it acts, whatever J_C, h_C and J_D are
    assert next_h_d(5.0, 5.0, 4.0, 1.0, 1.0, 5.0, rule="geometric", growth=0.1) == pytest.approx(5.5, rel=1e-15)
    assert next_h_d(5.0, 5000.0, 4.0, 1.0, 1.0, 0.0, rule="geometric", growth=0.1) == pytest.approx(5.5, rel=1e-15)
    assert next_h_d(5.0, 4.0, 6.0, 2.0, 1.0, 5.0, rule="geometric") == 5.0
    with pytest.raises(ValueError):
        next_h_d(5.0, 5.0, 4.0, 1.0, 1.0, 5.0, rule="jd-growth", j_d=20.0)
    with pytest.raises(ValueError):
        next_h_d(5.0, 5.0, 4.0, 1.0, 1.0, 5.0, rule="jd_growth", j_d=None)


def test_integer_torch_gradient_is_promoted_like_numpy():
    F = torch.eye(3, dtype=torch.float64)
    x = trpo_step(torch.tensor([1, 2, 3]), F, 0.01)
    ref = trpo_step(np.array([1, 2, 3]), np.eye(3), 0.01)
    assert x.dtype == torch.float64 and ref.dtype == np.float64
    assert np.allclose(x.numpy(), ref) and np.linalg.norm(ref) > 0


def test_singular_callable_fisher_is_not_positive_definite():
    singular = np.diag([1.0, 1.0, 0.0])
    with pytest.raises(NotPositiveDefiniteError):
        trpo_step(np.array([1.0, 0.5, 0.2]), lambda v: singular @ v, 0.01)


def test_scipy_sparse_matrix_and_linear_operator():
    import scipy.sparse
    from scipy.sparse.linalg import aslinearoperator

    rng, F, g, a, c = problem(15)
    ref = space_step(g, F, 0.01, a, 0.1, c, 0.1)
    assert rel_err(space_step(g, scipy.sparse.csr_matrix(F), 0.01, a, 0.1, c, 0.1), ref) < RTOL_EXACT
    assert rel_err(space_step(g, aslinearoperator(F), 0.01, a, 0.1, c, 0.1), ref) < RTOL_EXACT
