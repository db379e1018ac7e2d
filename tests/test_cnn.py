"""Table 1's CNN policy (car-racing): shapes, Fisher-vector products against the explicit KL
Hessian (also in chunks), CG, files, and training on pixels with CNN critics."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
import torch

import spacerl
from spacerl.cg import conjugate_gradient
from spacerl.checkpoint import load_policy, save_policy
from spacerl.critics import build_critic
from spacerl.errors import SpaceRLError
from spacerl.fisher import make_fisher_vector_product
from spacerl.policies import CategoricalCNNPolicy, GaussianCNNPolicy, build_policy, policy_for_spaces
from tests.test_policy_math import explicit_kl_hessian

SMALL = dict(hidden=(4,), channels=(2, 2), kernels=(4, 3), strides=(2, 2))


def small_policy(kind):
    torch.manual_seed(1)
    if kind == "gaussian":
        policy = GaussianCNNPolicy((16, 16, 3), 2, init_log_std=-0.3, **SMALL).double()
    else:
        policy = CategoricalCNNPolicy((16, 16, 3), 5, **SMALL).double()
    with torch.no_grad():
        for p in policy.parameters():
            p.add_(0.3 * torch.randn_like(p))
    return policy


def pixels(n, seed=0):
    return torch.as_tensor(np.random.default_rng(seed).integers(0, 256, (n, 16, 16, 3)), dtype=torch.float64)


def test_table1_cnn_shapes():
    policy = policy_for_spaces(gym.spaces.Box(0, 255, (96, 96, 3), np.uint8), gym.spaces.Box(-1, 1, (3,)), (32, 16))
    assert policy.spec["kind"] == "gaussian_cnn"
    convs = [m for m in policy.trunk.net if isinstance(m, torch.nn.Conv2d)]
    assert [c.out_channels for c in convs] == [24, 12]
    dense = [m for m in policy.head if isinstance(m, torch.nn.Linear)]
    assert [d.out_features for d in dense] == [32, 16, 3]
    obs = torch.zeros(5, 96, 96, 3, dtype=torch.uint8)
    dist = policy.distribution(obs.float())
    assert dist.mean.shape == (5, 3)
    cat = policy_for_spaces(gym.spaces.Box(0, 255, (96, 96, 3), np.uint8), gym.spaces.Discrete(12), (32, 16))
    assert cat.distribution(obs.float()).logits.shape == (5, 12)
    # small vectors stay MLPs
    assert policy_for_spaces(gym.spaces.Box(-1, 1, (9,)), gym.spaces.Box(-1, 1, (2,))).spec["kind"] == "gaussian_mlp"


@pytest.mark.parametrize("kind", ["gaussian", "categorical"])
def test_cnn_fisher_vector_product_equals_kl_hessian_also_in_chunks(kind):
    policy = small_policy(kind)
    obs = pixels(12)
    H = explicit_kl_hessian(policy, obs)
    params = list(policy.parameters())
    whole = make_fisher_vector_product(lambda: policy.distribution(obs), params)
    chunks = make_fisher_vector_product([lambda: policy.distribution(obs[:5]), lambda: policy.distribution(obs[5:])],
                                        params)
    for seed in range(3):
        v = torch.randn(H.shape[0], dtype=torch.float64, generator=torch.Generator().manual_seed(seed))
        torch.testing.assert_close(whole(v), H @ v, rtol=1e-8, atol=1e-10)
        torch.testing.assert_close(chunks(v), H @ v, rtol=1e-8, atol=1e-10)
    g = torch.randn(H.shape[0], dtype=torch.float64)
    damped = make_fisher_vector_product(lambda: policy.distribution(obs), params, 0.1)
    x = conjugate_gradient(damped, g, max_iter=500, tol=1e-12)
    torch.testing.assert_close(x, torch.linalg.solve(H + 0.1 * torch.eye(len(g), dtype=H.dtype), g), rtol=1e-6,
                               atol=1e-8)


def test_cnn_policy_file_round_trip_and_crafted_specs(tmp_path):
    policy = small_policy("gaussian").float()
    path = tmp_path / "p.safetensors"
    save_policy(path, policy, task="test")
    loaded, info = load_policy(path)
    obs = pixels(3).float()
    torch.testing.assert_close(loaded.distribution(obs).mean, policy.distribution(obs).mean)
    assert info["task"] == "test"
    bad = dict(policy.spec)
    for key, value in (("obs_shape", [16, 16]), ("obs_shape", [16, 16, 99]), ("channels", [2, 2, 2]),
                       ("kernels", [10**9, 3]), ("obs_dim", 5)):
        with pytest.raises(ValueError):
            build_policy({**bad, key: value})


def test_cnn_critics_are_independent_heads():
    critic = build_critic("mlp", 24 * 24 * 3, (4,), n_heads=3, obs_shape=(24, 24, 3))
    assert critic.spec["kind"] == "cnn"
    obs = torch.as_tensor(np.random.default_rng(0).integers(0, 256, (7, 24, 24, 3)), dtype=torch.float32)
    values = critic(obs)
    assert values.shape == (3, 7)
    # changing head 1's convolution weights changes head 1's values only
    with torch.no_grad():
        critic.trunks[1].net[0].weight += 1.0
    changed = critic(obs)
    assert torch.equal(changed[0], values[0]) and torch.equal(changed[2], values[2])
    assert not torch.allclose(changed[1], values[1])


class Dots(gym.Env):
    """24×24×3 pixels of a dot the action moves; reward for moving right, cost in the left half."""

    def __init__(self):
        self.observation_space = gym.spaces.Box(0, 255, (24, 24, 3), np.uint8)
        self.action_space = gym.spaces.Box(-1.0, 1.0, (1,), np.float32)

    def _obs(self):
        img = np.zeros((24, 24, 3), np.uint8)
        img[10:14, int(np.clip(self.x, 0, 23))] = 255
        return img

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.x = float(self.np_random.integers(4, 20))
        return self._obs(), {}

    def step(self, action):
        dx = float(np.clip(np.asarray(action).reshape(-1)[0], -1, 1))
        self.x = float(np.clip(self.x + 2 * dx, 0, 23))
        return self._obs(), dx, False, False, {"cost": float(self.x < 12)}


def test_training_on_pixels_with_the_cnn(tmp_path):
    env_id = "spacerl_test/Dots-v0"
    if env_id not in gym.registry:
        gym.register(id=env_id, entry_point=Dots, max_episode_steps=10, disable_env_checker=True)
    runs = []
    for name in ("a", "b"):
        policy, run_dir = spacerl.train(env_id, algo="pcpo", run_dir=tmp_path / name, updates=2, batch_size=160,
                                        policy_hidden=[8], chunk_size=48, fisher_subsample=0.5,
                                        h_c=3.0, progress=False)
        runs.append([line.rsplit(",", 3)[0] for line in (run_dir / "progress.csv").read_text().splitlines()])
    assert policy.spec["kind"] == "gaussian_cnn"
    assert runs[0] == runs[1] and len(runs[0]) == 3
    loaded, _ = load_policy(tmp_path / "a" / "policy.safetensors")
    assert loaded.spec["kind"] == "gaussian_cnn"


def test_forcing_a_cnn_on_vectors_is_a_clear_error(tmp_path):
    with pytest.raises(SpaceRLError, match="CNN policy takes"):
        spacerl.train("PointCircle", algo="pcpo", run_dir=tmp_path / "x", updates=1, batch_size=100, network="cnn",
                      progress=False)
