"""benchmarks/peer_learning.py: the episode recorder, the settings and the summary helpers (no training)."""

import importlib.util
from pathlib import Path

import gymnasium as gym
import numpy as np

from spacerl.algorithms import resolve_config
from spacerl.config import TrainConfig

_PATH = Path(__file__).resolve().parents[1] / "benchmarks" / "peer_learning.py"
_spec = importlib.util.spec_from_file_location("peer_learning", _PATH)
peer = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(peer)


class _Count(gym.Env):
    """Reward 1 per step; terminates after 3 steps."""

    observation_space = gym.spaces.Box(-1, 1, (1,))
    action_space = gym.spaces.Box(-1, 1, (1,))

    def reset(self, seed=None, options=None):
        super().reset(seed=seed)
        self.t = 0
        return np.zeros(1, dtype=np.float32), {}

    def step(self, action):
        self.t += 1
        return np.zeros(1, dtype=np.float32), 1.0, self.t >= 3, False, {}


def test_recorder_adds_a_zero_cost_and_logs_completed_episodes_only():
    log, steps = [], [0]
    env = peer.EpisodeRecorder(gym.wrappers.TimeLimit(_Count(), 10), log, steps, hide_horizon=True)
    assert env.spec is None
    env.reset(seed=0)
    for _ in range(5):
        _, _, term, trunc, info = env.step(np.zeros(1))
        assert info["cost"] == 0.0
        if term or trunc:
            env.reset()
    env.reset()  # the episode cut after 2 steps is not recorded
    assert log == [[3, 3.0, 3]] and steps == [5]


def test_spacerl_settings_are_a_valid_config_with_the_shared_values():
    cfg = resolve_config(TrainConfig(task="custom", algo="trpo", **peer.spacerl_settings()))
    assert (cfg.gamma, cfg.lam_r, cfg.delta, cfg.batch_size) == (0.99, 0.95, 0.01, 2048)
    assert (cfg.cg_iters, cfg.cg_damping, cfg.fisher_subsample) == (15, 0.1, 1.0)
    assert (cfg.critic_epochs, cfg.critic_minibatch, cfg.policy_hidden) == (10, 128, [64, 64])


def test_final_return_takes_the_episodes_of_the_last_tenth_of_the_steps():
    rec = dict(steps_done=1000, episodes=[[100, 1.0, 100], [899, 2.0, 100], [901, 4.0, 2], [1000, 6.0, 99]])
    assert peer.final_return(rec) == 5.0
    assert np.allclose(peer.binned(rec, np.array([0, 500, 1000.5])), [1.0, 4.0])


def test_the_raw_critic_diagnosis_patch_is_the_library_setting_critic_standardise_false(monkeypatch):
    """The committed `raw_critic` runs (a benchmark-side patch) are what `critic_standardise=False` computes."""
    import torch

    from spacerl.critics import StackedMLPCritic

    monkeypatch.setattr(StackedMLPCritic, "fit", StackedMLPCritic.fit)  # restored after the test
    obs = torch.as_tensor(np.random.default_rng(0).normal(size=(300, 4)), dtype=torch.float32)
    targets = torch.as_tensor(np.random.default_rng(1).normal(50.0, 20.0, size=(3, 300)), dtype=torch.float32)

    def fitted(**kwargs):
        torch.manual_seed(3)
        critic = StackedMLPCritic(4, (8, 8), **kwargs)
        opt = torch.optim.Adam(critic.parameters(), lr=1e-3)
        for k in range(3):  # warm-started fits, as in training
            critic.fit(obs, targets + 10.0 * k, opt, 2, 64, torch.Generator().manual_seed(k))
        return critic

    library = fitted(standardise_targets=False)
    standardised = fitted()
    peer.apply_patches(["raw_critic"])
    patched = fitted()
    for a, b, c in zip(library.state_dict().values(), patched.state_dict().values(), standardised.state_dict().values()):
        assert torch.equal(a, b)
    assert not all(torch.equal(a, c) for a, c in zip(library.state_dict().values(), standardised.state_dict().values()))
    assert torch.equal(library.target_mean, torch.zeros(3)) and torch.equal(library.target_std, torch.ones(3))
