"""Policies: Gaussian and categorical MLPs (SPEC §4 and Table 1: tanh hidden layers).

Every policy is described by a plain ``spec`` dict (kind, shapes, sizes) so that a saved
policy can be rebuilt from data alone: :func:`build_policy` knows a fixed list of kinds and
never runs code from a file.
"""

from __future__ import annotations

from typing import Sequence

import numpy as np
import torch
from torch import nn

from spacerl.distributions import Categorical, DiagGaussian, Distribution

ACTIVATIONS = {"tanh": nn.Tanh, "relu": nn.ReLU}


def mlp(sizes: Sequence[int], activation: str = "tanh", out_gain: float = 1.0) -> nn.Sequential:
    """Linear layers of the given sizes with ``activation`` between them (none after the last)."""
    if activation not in ACTIVATIONS:
        raise ValueError(f"unknown activation {activation!r}; choose one of {', '.join(ACTIVATIONS)}")
    layers: list[nn.Module] = []
    for i, (n_in, n_out) in enumerate(zip(sizes[:-1], sizes[1:])):
        lin = nn.Linear(n_in, n_out)
        last = i == len(sizes) - 2
        nn.init.orthogonal_(lin.weight, gain=out_gain if last else nn.init.calculate_gain(activation))
        nn.init.zeros_(lin.bias)
        layers.append(lin)
        if not last:
            layers.append(ACTIVATIONS[activation]())
    return nn.Sequential(*layers)


def flat_obs(obs: torch.Tensor) -> torch.Tensor:
    """A batch of observations as (batch, features): images and other arrays are flattened."""
    return obs if obs.dim() <= 2 else obs.flatten(1)


class Policy(nn.Module):
    """A stochastic policy: observations (batch, ...) → a batch of action distributions.

    The MLP policies flatten each observation (an image becomes a vector of obs_dim values).
    """

    spec: dict

    def distribution(self, obs: torch.Tensor) -> Distribution:
        raise NotImplementedError

    @torch.no_grad()
    def act(self, obs, generator: torch.Generator | None = None, deterministic: bool = False) -> np.ndarray:
        """Actions for a batch of observations (numpy in, numpy out)."""
        dist = self.distribution(torch.as_tensor(np.asarray(obs), dtype=torch.float32))
        return (dist.mode() if deterministic else dist.sample(generator)).numpy()

    @property
    def obs_dim(self) -> int:
        return int(self.spec["obs_dim"])


class GaussianMLPPolicy(Policy):
    """Diagonal Gaussian whose mean is an MLP of the observation; the log-std is a free vector."""

    def __init__(self, obs_dim: int, act_dim: int, hidden=(64, 32), activation="tanh", init_log_std=0.0):
        super().__init__()
        self.spec = dict(
            kind="gaussian_mlp", obs_dim=int(obs_dim), act_dim=int(act_dim), hidden=[int(h) for h in hidden],
            activation=activation, init_log_std=float(init_log_std),
        )
        self.mean_net = mlp([obs_dim, *hidden, act_dim], activation, out_gain=0.01)
        self.log_std = nn.Parameter(torch.full((act_dim,), float(init_log_std)))

    def distribution(self, obs):
        return DiagGaussian(self.mean_net(flat_obs(obs)), self.log_std)


class CategoricalMLPPolicy(Policy):
    """Categorical distribution over ``n_actions`` with MLP logits."""

    def __init__(self, obs_dim: int, n_actions: int, hidden=(64, 32), activation="tanh"):
        super().__init__()
        self.spec = dict(
            kind="categorical_mlp", obs_dim=int(obs_dim), n_actions=int(n_actions),
            hidden=[int(h) for h in hidden], activation=activation,
        )
        self.logits_net = mlp([obs_dim, *hidden, n_actions], activation, out_gain=0.01)

    def distribution(self, obs):
        return Categorical(self.logits_net(flat_obs(obs)))


POLICY_KINDS = {"gaussian_mlp": GaussianMLPPolicy, "categorical_mlp": CategoricalMLPPolicy}


MAX_UNITS = 100_000  # bounds on sizes read from files, so a crafted file cannot exhaust memory


def _check_spec(kind: str, spec: dict) -> None:
    def size(v):
        return isinstance(v, int) and not isinstance(v, bool) and 0 < v <= MAX_UNITS

    for key in ("obs_dim", "act_dim", "n_actions"):
        if key in spec and not size(spec[key]):
            raise ValueError(f"invalid {kind} policy description: {key}={spec[key]!r}")
    hidden = spec.get("hidden", [])
    if not isinstance(hidden, (list, tuple)) or len(hidden) > 16 or not all(size(h) for h in hidden):
        raise ValueError(f"invalid {kind} policy description: hidden={hidden!r}")
    if spec.get("activation", "tanh") not in ACTIVATIONS:
        raise ValueError(f"invalid {kind} policy description: activation={spec.get('activation')!r}")
    log_std = spec.get("init_log_std", 0.0)
    if not isinstance(log_std, (int, float)) or isinstance(log_std, bool) or not abs(log_std) <= 20:
        raise ValueError(f"invalid {kind} policy description: init_log_std={log_std!r}")


def build_policy(spec: dict) -> Policy:
    """Rebuild a policy from its ``spec`` (a dict of plain values); unknown kinds are errors."""
    if not isinstance(spec, dict):
        raise ValueError(f"invalid policy description {spec!r}")
    spec = dict(spec)
    kind = spec.pop("kind", None)
    if kind not in POLICY_KINDS:
        raise ValueError(f"unknown policy kind {kind!r}; known kinds: {', '.join(POLICY_KINDS)}")
    _check_spec(kind, spec)
    try:
        return POLICY_KINDS[kind](**spec)
    except (TypeError, ValueError, RuntimeError) as exc:
        raise ValueError(f"invalid {kind} policy description {spec}: {exc}") from None


def policy_for_spaces(observation_space, action_space, hidden=(64, 32), activation="tanh", init_log_std=0.0) -> Policy:
    """The MLP policy that fits a task's (flat) observation and action spaces."""
    import gymnasium as gym

    obs_dim = int(np.prod(observation_space.shape))
    if isinstance(action_space, gym.spaces.Discrete):
        return CategoricalMLPPolicy(obs_dim, int(action_space.n), hidden, activation)
    if isinstance(action_space, gym.spaces.Box):
        return GaussianMLPPolicy(obs_dim, int(np.prod(action_space.shape)), hidden, activation, init_log_std)
    raise ValueError(f"unsupported action space {action_space}: use a Box or Discrete space")
