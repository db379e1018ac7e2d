"""Tests that catch a wrong trainer: the linearisation against exact gradients, the units, the
h_D rule as the trainer applies it, the line search, the λ schedule and SPACE's order.

The environments here are small Gymnasium environments whose J_R, J_C and J_D are known in
closed form as functions of the policy's parameters: the observation never changes, the reward
and the cost are linear in the action (r = w·a, C = v·a), and episodes last H steps (or end
at random, independently of the actions). Then, with γ = 1 and a Gaussian policy of mean μ_θ,
J_R(θ) = E[L]·w·μ_θ, J_C(θ) = E[L]·v·μ_θ and J_D(θ) = E[L]·KL(π_θ ‖ π_B), whose gradients
autograd gives exactly; the trainer's g, c and a are Monte-Carlo estimates of them.
"""

from __future__ import annotations

import csv
import math

import gymnasium as gym
import numpy as np
import pytest
import torch

import spacerl
from spacerl.algorithms import (
    ALGORITHMS,
    Cpo,
    EpisodeStats,
    Linearisation,
    Pcpo,
    Penalised,
    Pretrain,
    Space,
    SurrogateChange,
    Trpo,
    lagrangian_lambda,
    line_search,
    resolve_config,
)
from spacerl.baselines import BaselineSet, HeuristicBaseline
from spacerl.config import TrainConfig
from spacerl.fisher import flat_grad
from spacerl.state import RunState
from spacerl.trainer import Trainer
from spacerl.updates import StepInfo, next_h_d, pcpo_step, space_step

W, V = 2.0, -0.5  # reward r = W·a, cost C = V·a
BASE_MEAN, BASE_LOG_STD = 1.0, 0.5


class LinearEnv(gym.Env):
    """Constant observation; reward W·a and cost V·a; ends with probability ``p_end`` per step."""

    def __init__(self, p_end: float = 0.0):
        self.observation_space = gym.spaces.Box(-np.inf, np.inf, (2,), np.float64)
        self.action_space = gym.spaces.Box(-1e3, 1e3, (1,), np.float32)
        self.p_end = p_end

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        return np.array([1.0, -0.5]), {}

    def step(self, action):
        a = float(np.asarray(action).reshape(-1)[0])
        end = bool(self.np_random.random() < self.p_end)
        return np.array([1.0, -0.5]), W * a, end, False, {"cost": V * a}


def _register(name: str, horizon: int, p_end: float) -> str:
    env_id = f"spacerl_test/{name}-v0"
    if env_id not in gym.registry:
        gym.register(id=env_id, entry_point=lambda: LinearEnv(p_end), max_episode_steps=horizon,
                     disable_env_checker=True)
    return env_id


FIXED = _register("LinearFixed", 5, 0.0)
RANDOM = _register("LinearRandom", 20, 0.1)


def make_trainer(tmp_path, task, algo="space", baseline=True, base_action=(BASE_MEAN,), **settings) -> Trainer:
    base = dict(task=task, algo=algo, baseline=["heuristic"] if baseline else [], gamma=1.0, lam_r=1.0, lam_c=1.0,
                lam_d=1.0, policy_hidden=[8], critic="linear", h_c=0.0, hd0=1.0, seed=3)
    cfg = resolve_config(TrainConfig(**{**base, **settings}))
    k = len(base_action)
    baselines = BaselineSet([HeuristicBaseline(lambda obs: np.tile(base_action, (len(obs), 1)), k,
                                               log_std=BASE_LOG_STD)] if baseline else [])
    return Trainer(cfg, task, baselines, tmp_path)


def exact_gradients(trainer: Trainer, expected_length: float):
    """∇J_R, ∇J_C, ∇J_D at the trainer's θ, by autograd of the closed forms."""
    params = list(trainer.policy.parameters())
    obs = torch.tensor([[1.0, -0.5]], dtype=torch.float32)
    dist = trainer.policy.distribution(obs)
    mean = dist.mean.sum()
    base = HeuristicBaseline(lambda o: np.full((len(o), 1), BASE_MEAN), 1, log_std=BASE_LOG_STD).distribution(obs)
    j_r = flat_grad(expected_length * W * mean, params, retain_graph=True)
    j_c = flat_grad(expected_length * V * mean, params, retain_graph=True)
    j_d = flat_grad(expected_length * dist.kl(base).sum(), params)
    return j_r, j_c, j_d


def assert_close_direction(estimate, exact, what, rel=0.1):
    cos = float(estimate @ exact / (estimate.norm() * exact.norm()))
    ratio = float(estimate.norm() / exact.norm())
    assert cos > 0.98 and abs(ratio - 1) < rel, f"{what}: cosine {cos:.4f}, norm ratio {ratio:.4f}"


# --- the linearisation against exact gradients --------------------------------------------------


def linearise(trainer):
    batch = trainer.collect(0)
    ev = trainer.evaluate(batch)
    return batch, ev, trainer.linearise(batch, ev, 0)


def test_g_a_c_are_the_gradients_of_j_r_j_d_j_c(tmp_path):
    """g, a, c in per-episode units: estimates of ∇J_R, ∇J_D, ∇J_C (H = 5, every episode complete)."""
    trainer = make_trainer(tmp_path, FIXED, batch_size=40_000)
    batch, ev, lin = linearise(trainer)
    assert ev.stats.mean_length == 5
    g, c, a = exact_gradients(trainer, 5.0)
    assert_close_direction(lin.g, g, "g")
    assert_close_direction(lin.c, c, "c")
    assert_close_direction(lin.a, a, "a")
    # b and d from the same batch: J_D = 5·KL(π ‖ π_B) exactly (the state never changes), J_C ≈ 5·V·μ
    obs = torch.tensor([[1.0, -0.5]])
    with torch.no_grad():
        kl = float(trainer.policy.distribution(obs).kl(trainer.baselines.baselines[0].distribution(obs)))
    assert lin.b == pytest.approx(5 * kl - 1.0, rel=1e-5)
    trainer.close()


def test_a_without_the_direct_kl_term_misses_the_gradient(tmp_path):
    """The divergence of this task does not depend on the actions taken, so the score-function
    part of a is ≈ 0: the direct gradient of the KL term is what makes a ≈ ∇J_D."""
    trainer = make_trainer(tmp_path, FIXED, batch_size=40_000, divergence_gradient="score")
    _, _, lin = linearise(trainer)
    _, _, a = exact_gradients(trainer, 5.0)
    assert float(lin.a.norm() / a.norm()) < 0.1
    trainer.close()


def test_the_direct_divergence_gradient_is_the_kl_term_alone(tmp_path):
    """divergence_gradient=direct (beyond the paper): a = ∇_θ L̄·mean(KL(π_θ(·|s) ‖ π_B(·|s))) over the
    batch's states, without the score-function term mean(ρ A_D) (which credits the actions that end an
    episode early with the divergence they save); so "both" − "direct" is exactly that term's gradient."""
    lins, evs = {}, {}
    for mode in ("both", "direct", "score"):
        trainer = make_trainer(tmp_path / mode, RANDOM, batch_size=400, num_envs=20, divergence_gradient=mode)
        batch, evs[mode], lins[mode] = linearise(trainer)
        if mode == "direct":
            params = list(trainer.policy.parameters())
            obs = trainer._obs(batch, slice(0, batch.size))
            kl = trainer._d(trainer.policy.distribution(obs), evs[mode].base_dist).sum()
            weight = evs[mode].stats.mean_length / batch.size
            want = torch.cat([g.reshape(-1) for g in torch.autograd.grad(weight * kl, params)])
        trainer.close()
    torch.testing.assert_close(lins["direct"].a, want, rtol=1e-5, atol=1e-7)
    torch.testing.assert_close(lins["both"].a - lins["direct"].a, lins["score"].a, rtol=1e-4, atol=1e-6)
    assert float(lins["score"].a.norm()) > 1e-3 * float(lins["direct"].a.norm())  # the terms differ
    for mode in ("score", "direct"):  # only a changes
        torch.testing.assert_close(lins[mode].g, lins["both"].g)
        assert lins[mode].b == lins["both"].b


def test_units_with_random_episode_lengths(tmp_path):
    """Episodes end at random: the per-episode scale must be E[L] (not the mean length of the
    completed episodes, biased low because the batch cuts the long ones)."""
    p, horizon = 0.1, 20
    expected = (1 - (1 - p) ** horizon) / p  # E[min(Geometric(p), H)] = 8.78
    trainer = make_trainer(tmp_path, RANDOM, batch_size=2000 * horizon, num_envs=2000)
    batch, ev, lin = linearise(trainer)
    assert batch.n_steps == horizon
    assert ev.stats.mean_length == pytest.approx(expected, abs=0.5)
    # the completed episodes alone (what a biased estimate would use) are clearly shorter
    from spacerl.advantages import episode_sums

    _, all_lengths = episode_sums(batch.rewards, batch.done)
    assert all_lengths.mean() < expected - 1.5
    g, c, a = exact_gradients(trainer, expected)
    assert_close_direction(lin.g, g, "g", rel=0.15)
    assert_close_direction(lin.c, c, "c", rel=0.15)
    assert_close_direction(lin.a, a, "a", rel=0.15)
    trainer.close()


# --- the h_D rule as the trainer applies it -----------------------------------------------------


def _stats(j_r, j_c):
    return EpisodeStats(return_discounted=j_r, ret=j_r, cost=j_c, divergence=1.0, episodes=10, mean_length=5.0)


@pytest.mark.parametrize("j_r, j_c, grows", [(9.0, 1.0, True), (11.0, 1.0, False), (11.0, 1.5, True),
                                             (10.0, 0.5, False)])
def test_space_after_update_applies_lemma_4_1(j_r, j_c, grows):
    cfg = resolve_config(TrainConfig(task="PointCircle", baseline=["x"], h_c=0.25))
    state = RunState(h_d=5.0, j_c_prev=1.0, j_r_prev=10.0)
    Space().after_update(_stats(j_r, j_c), cfg, state)
    assert state.h_d == (5.0 + 10.0 * (j_c - 0.25) ** 2 if grows else 5.0)
    fixed = resolve_config(TrainConfig(task="PointCircle", baseline=["x"], h_c=0.25, dynamic_hd=False))
    state = RunState(h_d=5.0, j_c_prev=1.0, j_r_prev=10.0)
    Space().after_update(_stats(j_r, j_c), fixed, state)
    assert state.h_d == 5.0


def test_h_d_of_a_run_follows_the_rule_on_its_logged_j_c_and_j_r(tmp_path):
    """h_D^{k+1} = next_h_d(h_D^k, J_C^k, J_C^{k−1}, J_R^k, J_R^{k−1}) on the rows of a real run."""
    run = tmp_path / "run"
    spacerl.train(FIXED, algo="space", baseline=HeuristicBaseline(lambda o: np.full((len(o), 1), BASE_MEAN), 1),
                  run_dir=run, updates=8, batch_size=500, gamma=1.0, h_c=0.0, hd0=1.0, progress=False)
    with open(run / "progress.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    h_d = [float(r["h_d"]) for r in rows]
    j_c = [float(r["cost"]) for r in rows]
    j_r = [float(r["return_discounted"]) for r in rows]
    grew = 0
    for k in range(1, len(rows) - 1):
        expected = next_h_d(h_d[k], j_c[k], j_c[k - 1], j_r[k], j_r[k - 1], 0.0, 10.0)
        assert h_d[k + 1] == pytest.approx(expected, rel=1e-12), k
        grew += expected > h_d[k]
    assert h_d[1] == h_d[0] == 1.0  # the first update has no predecessor to compare with
    # the run exercises both branches, so a swapped comparison shows
    assert 0 < grew < len(rows) - 2


@pytest.mark.parametrize("rule", ["cost_ratio", "jd_growth", "geometric"])
def test_h_d_of_a_run_follows_a_rule_beyond_the_paper(tmp_path, rule):
    """With ``hd_rule`` set, the logged h_D follows that rule on the run's own J_C, J_R and J_D."""
    run = tmp_path / "run"
    spacerl.train(FIXED, algo="space", baseline=HeuristicBaseline(lambda o: np.full((len(o), 1), BASE_MEAN), 1),
                  run_dir=run, updates=8, batch_size=500, gamma=1.0, h_c=0.0, hd0=1.0, progress=False,
                  hd_rule=rule, hd_growth=0.25)
    with open(run / "progress.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    h_d, j_d = [float(r["h_d"]) for r in rows], [float(r["divergence"]) for r in rows]
    j_c, j_r = [float(r["cost"]) for r in rows], [float(r["return_discounted"]) for r in rows]
    grew = 0
    for k in range(1, len(rows) - 1):
        expected = next_h_d(h_d[k], j_c[k], j_c[k - 1], j_r[k], j_r[k - 1], 0.0, 10.0, rule=rule, j_d=j_d[k],
                            hd0=1.0, growth=0.25)
        assert h_d[k + 1] == pytest.approx(expected, rel=1e-12), k
        grew += expected > h_d[k]
    assert grew > 0


# --- the line search ---------------------------------------------------------------------------------


def _lin(evaluate, d=-0.5, delta=0.01, g=None):
    g = torch.ones(2) if g is None else g
    return Linearisation(g=g, a=torch.zeros(2), b=-1.0, c=torch.ones(2), d=d, F=lambda v: v, delta=delta,
                         update=0, surrogate_change=evaluate)


def _cfg(algo="cpo", **kw):
    return resolve_config(TrainConfig(task="PointCircle", algo=algo, baseline=["x"], **kw))


def test_cpo_line_search_bounds_the_cost_surrogate():
    """The cost change of the full step is 2 > max(−d, 0) = 0.5: CPO backtracks until it is ≤ 0.5."""
    step = torch.tensor([1.0, 0.0])

    def evaluate(s):
        size = float(s.norm())
        return SurrogateChange(reward=size, cost=2.0 * size, divergence=0.0, kl=0.0)

    accepted, backtracks = line_search(step, StepInfo(rule="cpo"), _lin(evaluate), Cpo(), _cfg(), RunState())
    expected = min(i for i in range(10) if 2.0 * 0.8 ** i <= 0.5)
    assert backtracks == expected == 7
    assert torch.allclose(accepted, step * 0.8 ** 7)
    # TRPO has no cost check: the full step passes
    _, backtracks = line_search(step, StepInfo(rule="trpo"), _lin(evaluate), Trpo(), _cfg("trpo"), RunState())
    assert backtracks == 0
    # no candidate passes → the step is rejected
    rejected, backtracks = line_search(step, StepInfo(rule="cpo"), _lin(evaluate, d=0.0), Cpo(),
                                       _cfg(max_backtracks=5), RunState())
    assert backtracks == -1 and float(rejected.norm()) == 0.0


def test_line_search_kl_and_objective():
    step = torch.tensor([1.0, 0.0])

    def kl_too_big(s):  # KL = 0.05·|s|² against δ = 0.01
        return SurrogateChange(reward=1.0, cost=-1.0, divergence=0.0, kl=0.05 * float(s.norm()) ** 2)

    _, backtracks = line_search(step, StepInfo(rule="trpo"), _lin(kl_too_big), Trpo(), _cfg("trpo"), RunState())
    assert backtracks == min(i for i in range(10) if 0.05 * 0.64 ** i <= 0.01)

    def worse(s):  # the objective falls for every step size
        return SurrogateChange(reward=-float(s.norm()), cost=-1.0, divergence=0.0, kl=0.0)

    _, backtracks = line_search(step, StepInfo(rule="trpo"), _lin(worse), Trpo(), _cfg("trpo"), RunState())
    assert backtracks == -1
    # CPO while infeasible (recovery) may lower the objective
    _, backtracks = line_search(step, StepInfo(rule="cpo", case="infeasible"), _lin(worse, d=1.0), Cpo(),
                                _cfg(), RunState())
    assert backtracks == 0


def test_penalised_and_pretrain_objectives():
    change = SurrogateChange(reward=1.0, cost=0.0, divergence=3.0, kl=0.0)
    f_cpo = ALGORITHMS["f-cpo"]
    assert f_cpo.objective_gain(change, _cfg("f-cpo"), RunState(lam=0.5)) == pytest.approx(1.0 - 1.5)
    pre = Pretrain()
    assert pre.objective_gain(change, _cfg("pretrain"), RunState(phase="imitate")) == -3.0
    assert pre.objective_gain(change, _cfg("pretrain"), RunState(phase="reward")) == 1.0


def test_pretrain_switches_when_the_baselines_return_is_reached():
    cfg = _cfg("pretrain", pretrain_tolerance=0.1)
    state = RunState(phase="imitate", baseline_return=100.0)
    Pretrain().after_update(_stats(85.0, 0.0), cfg, state)
    assert state.phase == "imitate"
    Pretrain().after_update(_stats(91.0, 0.0), cfg, state)
    assert state.phase == "reward"


# --- the λ schedule ---------------------------------------------------------------------------------


@pytest.mark.parametrize("name", ["f-pcpo", "d-pcpo", "f-cpo", "d-cpo"])
def test_lambda_schedule_and_the_penalised_gradient(name):
    cfg = _cfg(name, fixed_lambda=0.7, lambda0=2.0, lambda_decay=0.5)
    algo = ALGORITHMS[name]
    assert isinstance(algo, Penalised)
    F = torch.tensor([[2.0, 0.3], [0.3, 1.0]])
    for k in (0, 1, 3):
        lam = 0.7 if name.startswith("f-") else 2.0 * 0.5 ** k
        assert lagrangian_lambda(cfg, k, name.startswith("f-")) == pytest.approx(lam)
        lin = Linearisation(g=torch.tensor([1.0, 0.5]), a=torch.tensor([0.2, -1.0]), b=0.0,
                            c=torch.tensor([0.1, 1.0]), d=-0.1, F=F, delta=0.01, update=k, surrogate_change=None)
        state = RunState()
        step, _ = algo.step(lin, cfg, state)
        assert state.lam == pytest.approx(lam)
        base = Pcpo() if name.endswith("pcpo") else Cpo()
        expected, _ = base.step(lin.replace(g=lin.g - lam * lin.a), cfg, RunState())
        torch.testing.assert_close(step, expected)
        assert not torch.allclose(step, base.step(lin, cfg, RunState())[0])  # λ changes the step


# --- SPACE's order --------------------------------------------------------------------------------------


def test_space_uses_the_configured_order():
    """A case where the two projections interact: the three orders give three different steps."""
    F = torch.tensor([[1.0, 0.2], [0.2, 0.5]], dtype=torch.float64)
    lin = Linearisation(g=torch.tensor([1.0, 0.0], dtype=torch.float64), a=torch.tensor([0.6, 1.0], dtype=torch.float64),
                        b=0.3, c=torch.tensor([1.0, -0.4], dtype=torch.float64), d=0.2, F=F, delta=0.05, update=0,
                        surrogate_change=None)
    steps = {}
    for order in ("paper", "sequential", "alternating"):
        cfg = _cfg("space", space_order=order)
        step, _ = Space().step(lin, cfg, RunState())
        expected, _ = space_step(lin.g, F, 0.05, lin.a, lin.b, lin.c, lin.d, projection=cfg.projection, order=order,
                                  return_info=True)
        torch.testing.assert_close(step, expected)
        steps[order] = step
    assert not torch.allclose(steps["paper"], steps["sequential"])


def test_pcpo_step_is_along_the_natural_gradient():
    F = torch.tensor([[4.0, 0.0], [0.0, 1.0]], dtype=torch.float64)
    lin = Linearisation(g=torch.tensor([1.0, 1.0], dtype=torch.float64), a=torch.zeros(2, dtype=torch.float64), b=0.0,
                        c=torch.tensor([0.0, 1.0], dtype=torch.float64), d=-10.0, F=F, delta=0.02, update=0,
                        surrogate_change=None)
    step, _ = Pcpo().step(lin, _cfg("pcpo"), RunState())
    expected, _ = pcpo_step(lin.g, F, 0.02, lin.c, lin.d, projection="kl", return_info=True)
    torch.testing.assert_close(step, expected)
    natural = torch.linalg.solve(F, lin.g)
    assert abs(float(step @ natural / (step.norm() * natural.norm())) - 1) < 1e-9
    assert math.isclose(0.5 * float(step @ F @ step), 0.02, rel_tol=1e-9)


def test_every_algorithm_object_is_consistent():
    for name, algo in ALGORITHMS.items():
        assert algo.name == name
        cfg = resolve_config(TrainConfig(task="PointCircle", algo=name, baseline=["x"]))
        assert cfg.line_search == algo.line_search
    assert {n for n, a in ALGORITHMS.items() if a.needs_baseline} == {"space", "f-pcpo", "f-cpo", "d-pcpo", "d-cpo",
                                                                      "pretrain"}
    assert {n for n, a in ALGORITHMS.items() if a.cost_checked} == {"cpo", "f-cpo", "d-cpo"}


# --- chunked passes -----------------------------------------------------------------------------------


def test_chunked_passes_equal_one_pass(tmp_path):
    """The update computed in uneven chunks of 251 samples (the Fisher too) equals the one-pass update."""
    results = []
    for chunk in (None, 251):
        trainer = make_trainer(tmp_path / str(chunk), "PointCircle", batch_size=3000, chunk_size=chunk,
                               policy_hidden=[16], critic="mlp", gamma=0.99, init_log_std=-0.5,
                               base_action=(0.5, 0.1))
        batch, ev, lin = linearise(trainer)
        v = torch.linspace(-1, 1, len(lin.g))
        change = lin.surrogate_change(0.01 * lin.g / lin.g.norm())
        step, _, _ = trainer.take_step(lin)
        results.append((lin.g, lin.a, lin.c, lin.b, lin.d, lin.F(v), change, step))
        trainer.close()
    one, chunked = results
    for x, y in zip(one[:3] + one[5:6] + one[7:], chunked[:3] + chunked[5:6] + chunked[7:]):
        torch.testing.assert_close(x, y, rtol=1e-3, atol=1e-5)  # float32 sums in another order
    assert one[3] == pytest.approx(chunked[3], rel=1e-9) and one[4] == pytest.approx(chunked[4], rel=1e-9)
    for name in ("reward", "cost", "divergence", "kl"):
        assert getattr(one[6], name) == pytest.approx(getattr(chunked[6], name), rel=1e-3, abs=1e-8)


def test_a_divergence_of_the_means_only_drops_exactly_the_std_terms(tmp_path):
    """divergence=mean_kl (beyond the paper): with state-independent standard deviations, KL(π ‖ π_B)
    minus the means' part is the same constant in every state, Σ_i [log σ_B − log σ + σ²/(2σ_B²) − ½];
    so on the same first batch J_D(kl) − J_D(mean_kl) = that constant × the episode length."""
    from spacerl.baselines import builtin_path
    from spacerl.checkpoint import load_policy
    from spacerl.distributions import DiagGaussian

    base, _ = load_policy(builtin_path("PointGather", "cost"))
    log_std_b = base.log_std.detach().double()
    log_std = torch.zeros_like(log_std_b)  # the learner's initial log std on PointGather
    per_step = float((log_std_b - log_std + 0.5 * torch.exp(2 * (log_std - log_std_b)) - 0.5).sum())

    def first_j_d(divergence):
        result = spacerl.train("PointGather", algo="space", baseline="builtin:cost", updates=1, batch_size=600,
                               divergence=divergence, run_dir=tmp_path / divergence, progress=False)
        return float(result.rows[0]["divergence"])

    full, means = first_j_d("kl"), first_j_d("mean_kl")
    assert means > 0 and full - means == pytest.approx(per_step * 15, rel=1e-4)  # horizon 15, no early ends
    p, q = DiagGaussian(torch.tensor([[0.3, -1.0]]), torch.tensor([0.2, -0.4])), DiagGaussian(
        torch.tensor([[1.0, 0.5]]), torch.tensor([-0.7, 0.1]))
    expected = 0.5 * ((0.3 - 1.0) ** 2 / math.exp(-1.4) + (-1.0 - 0.5) ** 2 / math.exp(0.2))
    assert float(p.mean_kl(q)) == pytest.approx(expected, rel=1e-6)


def test_the_projection_cap_bounds_the_kl_of_spaces_updates(tmp_path):
    """max_divergence_kl reaches SPACE's step: with a narrow baseline the uncapped projection moves
    the policy by far more than δ in its first update; capped, the update's KL stays near the cap."""
    def first_kl(**cap):
        result = spacerl.train("PointGather", algo="space", baseline="builtin:cost", updates=1, batch_size=600,
                               line_search=False, run_dir=tmp_path / str(len(cap)), progress=False, **cap)
        return float(result.rows[0]["kl"])

    uncapped, capped = first_kl(), first_kl(max_divergence_kl=0.002)
    assert uncapped > 0.02 and capped < 0.004


def test_baselines_with_the_learners_log_std_leave_only_the_means_in_the_divergence(tmp_path):
    """baseline_log_std=0 (beyond the paper): π_B's σ becomes the learner's initial one, so the KL
    of the first update is exactly the means' part: J_D(kl) = J_D(mean_kl), both with σ_B = 1."""
    def first_j_d(**settings):
        result = spacerl.train("PointGather", algo="space", baseline="builtin:cost", updates=1, batch_size=600,
                               baseline_log_std=0.0, run_dir=tmp_path / "-".join(settings.values() or ["kl"]),
                               progress=False, **settings)
        return float(result.rows[0]["divergence"])

    full, means = first_j_d(), first_j_d(divergence="mean_kl")
    assert full > 0 and full == pytest.approx(means, rel=1e-6)
    from spacerl.baselines import load_baseline

    base = BaselineSet([load_baseline("builtin:cost", "PointGather")]).with_log_std(0.0).baselines[0]
    dist = base.distribution(torch.zeros(3, 29))
    assert torch.equal(dist.log_std, torch.zeros(3, 2))
