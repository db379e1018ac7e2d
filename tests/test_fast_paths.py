"""The faster paths of issue 24 against the reference implementations they replace."""

import mujoco
import numpy as np
import pytest
import torch

from spacerl.envs.ant import SubtreeCom, ant_xml
from spacerl.policies import CategoricalMLPPolicy, GaussianMLPPolicy, numpy_mlp
from spacerl.sampling import Sampler, batch_generator, batch_seeds, numpy_actions
from spacerl.tasks import make_vec_env


@pytest.mark.parametrize("activation", ["tanh", "relu"])
def test_numpy_mlp_equals_torch(activation):
    torch.manual_seed(0)
    policy = GaussianMLPPolicy(32, 8, hidden=(64, 32), activation=activation)
    with torch.no_grad():  # weights of a trained size, so that every layer matters
        for p in policy.parameters():
            p.mul_(3.0).add_(0.1)
    x = np.random.default_rng(0).normal(scale=2.0, size=(20, 32))
    ref = policy.mean_net(torch.as_tensor(x, dtype=torch.float32)).detach().numpy()
    out = numpy_mlp(policy.mean_net)(x)
    assert out.dtype == np.float32 and out.shape == (20, 8)
    np.testing.assert_allclose(out, ref, rtol=1e-5, atol=1e-6 * np.abs(ref).max())


def test_numpy_actions_are_the_torch_samples():
    torch.manual_seed(1)
    gauss = GaussianMLPPolicy(9, 2)
    with torch.no_grad():
        gauss.log_std.fill_(-0.7)
    obs = np.random.default_rng(1).normal(size=(200, 9))
    fast = numpy_actions(gauss, torch.Generator().manual_seed(5))
    ref_gen = torch.Generator().manual_seed(5)
    for _ in range(3):  # the generator advances the same way
        with torch.no_grad():
            ref = gauss.distribution(torch.as_tensor(obs, dtype=torch.float32)).sample(ref_gen).numpy()
        np.testing.assert_allclose(fast(obs), ref, rtol=0, atol=1e-5)
    cat = CategoricalMLPPolicy(9, 5)
    with torch.no_grad():
        for p in cat.parameters():
            p.mul_(20.0)
    fast = numpy_actions(cat, torch.Generator().manual_seed(5))
    ref_gen = torch.Generator().manual_seed(5)
    with torch.no_grad():
        ref = cat.distribution(torch.as_tensor(obs, dtype=torch.float32)).sample(ref_gen).numpy()
    assert (fast(obs) == ref).mean() > 0.99  # float32 rounding may move a draw that sits on a boundary


def test_per_copy_actions_in_numpy_are_the_torch_per_copy_samples(monkeypatch):
    import spacerl.sampling as sampling

    torch.manual_seed(2)
    gauss = GaussianMLPPolicy(9, 3)
    with torch.no_grad():
        gauss.log_std.fill_(-0.4)
    obs = np.random.default_rng(2).normal(size=(5, 9))
    fast = sampling.per_copy_actions(gauss, [torch.Generator().manual_seed(s) for s in range(5)])
    monkeypatch.setattr(sampling, "_numpy_draw", lambda policy: None)
    ref = sampling.per_copy_actions(gauss, [torch.Generator().manual_seed(s) for s in range(5)])
    for _ in range(3):  # each copy's generator advances as torch's does
        a, b = fast(obs), ref(obs)
        assert a.shape == b.shape == (5, 3)
        np.testing.assert_allclose(a, b, rtol=0, atol=1e-5)
    # one copy's draws do not depend on the others: copy 2 alone, from the same seed
    alone = sampling.per_copy_actions(gauss, [torch.Generator().manual_seed(2)])
    again = sampling.per_copy_actions(gauss, [torch.Generator().manual_seed(s) for s in range(5)])
    np.testing.assert_array_equal(alone(obs[2:3])[0], again(obs)[2])


def test_sampler_batch_with_numpy_policy_equals_torch_policy(monkeypatch):
    import spacerl.sampling as sampling

    env = make_vec_env("AntCircle", 4)
    torch.manual_seed(0)
    policy = GaussianMLPPolicy(env.observation_space.shape[0], env.action_space.shape[0])
    sampler = Sampler(env, 30)
    fast = sampler.collect(policy, batch_seeds(0, 0, 4), batch_generator(0, 0, 1))
    monkeypatch.setattr(sampling, "numpy_actions", lambda policy, generator: None)
    ref = sampler.collect(policy, batch_seeds(0, 0, 4), batch_generator(0, 0, 1))
    np.testing.assert_allclose(fast.actions, ref.actions, rtol=0, atol=1e-5)
    np.testing.assert_allclose(fast.obs, ref.obs, rtol=1e-6, atol=1e-6)
    np.testing.assert_allclose(fast.rewards, ref.rewards, rtol=1e-5, atol=1e-6)


def test_compiled_subtree_com_equals_numpy():
    sc = SubtreeCom(mujoco.MjModel.from_xml_string(ant_xml()))
    rng = np.random.default_rng(11)
    for n in (1, 3, 20, 257):
        qpos = np.column_stack([rng.uniform(-5, 5, (n, 3)), rng.normal(size=(n, 4)), rng.uniform(-4, 4, (n, 8))])
        qvel = rng.normal(scale=3.0, size=(n, 14))
        c, v, c_ref, v_ref = (np.empty((n, 3)) for _ in range(4))
        sc(qpos, qvel, c, v)
        sc.numpy_com(qpos, qvel, c_ref, v_ref)
        np.testing.assert_allclose(c, c_ref, rtol=0, atol=1e-13)
        np.testing.assert_allclose(v, v_ref, rtol=0, atol=1e-12)


def _policies():
    from spacerl.policies import GaussianCNNPolicy

    torch.manual_seed(3)
    mlp = GaussianMLPPolicy(12, 3, activation="tanh")
    relu = GaussianMLPPolicy(12, 2, activation="relu")
    cnn = GaussianCNNPolicy((40, 40, 3), 3)
    for p in (mlp, relu, cnn):
        with torch.no_grad():
            p.log_std.copy_(torch.linspace(-0.8, 0.3, p.log_std.numel()))
            for q in p.parameters():  # away from the small output layer of a fresh policy
                q.add_(0.05 * torch.randn(q.shape))
    g = torch.Generator().manual_seed(0)
    return [(mlp, torch.randn(300, 12, generator=g)), (relu, torch.randn(300, 12, generator=g)),
            (cnn, torch.randint(0, 256, (70, 40, 40, 3), generator=g, dtype=torch.uint8).float())]


@pytest.mark.parametrize("which,conv_jacobian", [(0, True), (1, True), (2, True), (2, False)])
def test_jacobian_fisher_vector_product_equals_double_backward(which, conv_jacobian):
    from spacerl.fisher import make_fisher_vector_product, make_gaussian_fisher_vector_product, supports_jvp_fisher

    policy, obs = _policies()[which]
    assert supports_jvp_fisher(policy)
    chunks = [slice(0, 45), slice(45, None)]  # chunks of unequal size are weighted by their states
    params = list(policy.parameters())
    ref = make_fisher_vector_product([lambda s=s: policy.distribution(obs[s]) for s in chunks], params, 1e-3)
    fast = make_gaussian_fisher_vector_product(policy, [lambda s=s: obs[s] for s in chunks], 1e-3, conv_jacobian)
    g = torch.Generator().manual_seed(1)
    for _ in range(3):
        v = torch.randn(sum(p.numel() for p in params), generator=g)
        a, b = ref(v), fast(v)
        assert float((a - b).norm() / a.norm()) < 1e-6
    # the same step: conjugate gradient on either product
    from spacerl.updates import trpo_step

    grad = torch.randn(sum(p.numel() for p in params), generator=g)
    s_ref, s_fast = trpo_step(grad, ref, 0.01, cg_iters=10), trpo_step(grad, fast, 0.01, cg_iters=10)
    assert float((s_ref - s_fast).norm() / s_ref.norm()) < 1e-4


def test_cnn_critics_share_their_input_and_equal_each_trunk_alone():
    from spacerl.critics import StackedMLPCritic

    torch.manual_seed(0)
    critic = StackedMLPCritic(40 * 40 * 3, hidden=(16,), obs_shape=(40, 40, 3))
    obs = torch.randint(0, 256, (9, 40, 40, 3), dtype=torch.uint8).float()
    h = torch.stack([trunk(obs) for trunk in critic.trunks])  # each ConvTrunk on its own
    for i, (w, b) in enumerate(zip(critic.weights, critic.biases)):
        h = torch.baddbmm(b, h, w)
        if i < len(critic.weights) - 1:
            h = torch.tanh(h)
    assert torch.equal(critic._normalised(obs), h.squeeze(-1))


def test_cnn_critics_take_uint8_frames_with_the_values_of_float_frames():
    from spacerl.critics import StackedMLPCritic

    torch.manual_seed(0)
    critic = StackedMLPCritic(40 * 40 * 3, hidden=(16,), obs_shape=(40, 40, 3))
    frames = torch.randint(0, 256, (9, 40, 40, 3), dtype=torch.uint8)
    assert torch.equal(critic._normalised(frames), critic._normalised(frames.float()))
