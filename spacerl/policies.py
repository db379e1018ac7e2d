"""Policies: Gaussian and categorical MLPs (docs/specification.md §4 and §5.1, Table 1: tanh hidden layers).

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


def numpy_mlp(net: nn.Sequential):
    """The function ``x ↦ net(x)`` of an :func:`mlp` in numpy float32, on a snapshot of its weights.

    For the sampler's small batches (20 ant copies per step) torch's per-call overhead is most of
    a forward pass; this one is a few matrix products. Its results equal torch's to float32
    rounding (tests/test_policy_math.py), not bit for bit (the libraries sum in other orders).
    The snapshot is not updated when the parameters change: take a new one per batch.
    """
    layers = []
    for module in net:
        if isinstance(module, nn.Linear):
            w = module.weight.detach().to("cpu", torch.float32).numpy().T.copy()
            b = module.bias.detach().to("cpu", torch.float32).numpy().copy()
            layers.append(("linear", w, b))
        elif isinstance(module, nn.Tanh):
            layers.append(("tanh", None, None))
        elif isinstance(module, nn.ReLU):
            layers.append(("relu", None, None))
        else:
            raise TypeError(f"numpy_mlp: unsupported layer {type(module).__name__}")

    def forward(x: np.ndarray) -> np.ndarray:
        h = np.asarray(x, dtype=np.float32)
        if h.ndim > 2:
            h = h.reshape(len(h), -1)
        for kind, w, b in layers:
            if kind == "linear":
                h = h @ w
                h += b
            elif kind == "tanh":
                np.tanh(h, out=h)
            else:
                np.maximum(h, 0.0, out=h)
        return h

    return forward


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

    def numpy_head(self):
        """``obs ↦ mean`` in numpy float32 (:func:`numpy_mlp`), for sampling."""
        return numpy_mlp(self.mean_net)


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

    def numpy_head(self):
        """``obs ↦ logits`` in numpy float32 (:func:`numpy_mlp`), for sampling."""
        return numpy_mlp(self.logits_net)


#: The CNN of Table 1 (docs/specification.md §5.8, car-racing): two convolutions of 24 and 12 channels, then dense
#: layers of 32 and 16 units, tanh. Kernels and strides are not in the paper; these are ours.
CNN_CHANNELS = (24, 12)
CNN_KERNELS = (8, 4)
CNN_STRIDES = (4, 2)
CNN_HIDDEN = (32, 16)


def is_image_space(shape: Sequence[int]) -> bool:
    """An (H, W, C) observation with 1 to 4 channels: what the CNN policy takes."""
    return len(shape) == 3 and 1 <= shape[2] <= 4 and shape[0] >= 16 and shape[1] >= 16


class ConvTrunk(nn.Module):
    """Pixels (batch, H, W, C), uint8 or float in [0, 255], → features (batch, n_features).

    Convolutions (tanh after each), then a flatten; each image is scaled to [0, 1] first.
    """

    def __init__(self, obs_shape: Sequence[int], channels=CNN_CHANNELS, kernels=CNN_KERNELS, strides=CNN_STRIDES,
                 activation="tanh"):
        super().__init__()
        h, w, c = (int(x) for x in obs_shape)
        layers: list[nn.Module] = []
        n_in = c
        for ch, k, st in zip(channels, kernels, strides):
            conv = nn.Conv2d(n_in, ch, k, st)
            nn.init.orthogonal_(conv.weight, gain=nn.init.calculate_gain(activation))
            nn.init.zeros_(conv.bias)
            layers += [conv, ACTIVATIONS[activation]()]
            n_in = ch
            h, w = (h - k) // st + 1, (w - k) // st + 1
            if h < 1 or w < 1:
                raise ValueError(f"observations of shape {tuple(obs_shape)} are too small for the CNN")
        self.net = nn.Sequential(*layers)
        self.n_features = channels[-1] * h * w

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        return self.net(obs.permute(0, 3, 1, 2) * (1.0 / 255.0)).flatten(1)


class _CNNPolicy(Policy):
    def _build(self, obs_shape, n_out, hidden, activation, channels, kernels, strides):
        self.trunk = ConvTrunk(obs_shape, channels, kernels, strides, activation)
        self.head = mlp([self.trunk.n_features, *hidden, n_out], activation, out_gain=0.01)

    def features(self, obs):
        return self.head(self.trunk(obs))


class GaussianCNNPolicy(_CNNPolicy):
    """Table 1's CNN policy with a Gaussian head (state-independent log-std)."""

    def __init__(self, obs_shape, act_dim: int, hidden=CNN_HIDDEN, activation="tanh", init_log_std=0.0,
                 channels=CNN_CHANNELS, kernels=CNN_KERNELS, strides=CNN_STRIDES):
        super().__init__()
        obs_shape = [int(x) for x in obs_shape]
        self.spec = dict(kind="gaussian_cnn", obs_shape=obs_shape, obs_dim=int(np.prod(obs_shape)), act_dim=int(act_dim),
                         hidden=[int(h) for h in hidden], activation=activation, init_log_std=float(init_log_std),
                         channels=[int(c) for c in channels], kernels=[int(k) for k in kernels],
                         strides=[int(s) for s in strides])
        self._build(obs_shape, act_dim, hidden, activation, channels, kernels, strides)
        self.log_std = nn.Parameter(torch.full((act_dim,), float(init_log_std)))

    def distribution(self, obs):
        return DiagGaussian(self.features(obs), self.log_std)


class CategoricalCNNPolicy(_CNNPolicy):
    """Table 1's CNN policy with a categorical head (car-racing's 12 discrete actions)."""

    def __init__(self, obs_shape, n_actions: int, hidden=CNN_HIDDEN, activation="tanh",
                 channels=CNN_CHANNELS, kernels=CNN_KERNELS, strides=CNN_STRIDES):
        super().__init__()
        obs_shape = [int(x) for x in obs_shape]
        self.spec = dict(kind="categorical_cnn", obs_shape=obs_shape, obs_dim=int(np.prod(obs_shape)),
                         n_actions=int(n_actions), hidden=[int(h) for h in hidden], activation=activation,
                         channels=[int(c) for c in channels], kernels=[int(k) for k in kernels],
                         strides=[int(s) for s in strides])
        self._build(obs_shape, n_actions, hidden, activation, channels, kernels, strides)

    def distribution(self, obs):
        return Categorical(self.features(obs))


POLICY_KINDS = {"gaussian_mlp": GaussianMLPPolicy, "categorical_mlp": CategoricalMLPPolicy,
                "gaussian_cnn": GaussianCNNPolicy, "categorical_cnn": CategoricalCNNPolicy}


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
    if kind.endswith("_cnn"):
        shape = spec.get("obs_shape")
        if not isinstance(shape, (list, tuple)) or len(shape) != 3 or not all(size(x) for x in shape) \
                or not 1 <= shape[2] <= 4 or shape[0] * shape[1] > 4096 * 4096:
            raise ValueError(f"invalid {kind} policy description: obs_shape={shape!r}")
        if spec.get("obs_dim") != int(np.prod(shape)):
            raise ValueError(f"invalid {kind} policy description: obs_dim={spec.get('obs_dim')!r} for obs_shape {shape}")
        for key in ("channels", "kernels", "strides"):
            v = spec.get(key, [])
            if not isinstance(v, (list, tuple)) or not 1 <= len(v) <= 8 or not all(size(x) and x <= 4096 for x in v):
                raise ValueError(f"invalid {kind} policy description: {key}={v!r}")
        if not len(spec["channels"]) == len(spec["kernels"]) == len(spec["strides"]):
            raise ValueError(f"invalid {kind} policy description: channels, kernels and strides differ in length")


def build_policy(spec: dict) -> Policy:
    """Rebuild a policy from its ``spec`` (a dict of plain values); unknown kinds are errors."""
    if not isinstance(spec, dict):
        raise ValueError(f"invalid policy description {spec!r}")
    spec = dict(spec)
    kind = spec.pop("kind", None)
    if kind not in POLICY_KINDS:
        raise ValueError(f"unknown policy kind {kind!r}; known kinds: {', '.join(POLICY_KINDS)}")
    _check_spec(kind, spec)
    if kind.endswith("_cnn"):
        spec.pop("obs_dim")  # derived from obs_shape
    try:
        return POLICY_KINDS[kind](**spec)
    except (TypeError, ValueError, RuntimeError) as exc:
        raise ValueError(f"invalid {kind} policy description {spec}: {exc}") from None


def policy_for_spaces(observation_space, action_space, hidden=(64, 32), activation="tanh", init_log_std=0.0,
                      network: str = "auto") -> Policy:
    """The policy that fits a task's observation and action spaces: Table 1's CNN for images
    ((H, W, C) with up to 4 channels), an MLP otherwise (``network`` = ``"cnn"`` / ``"mlp"`` forces one;
    ``hidden`` is the MLP's layers, or the CNN's dense layers)."""
    import gymnasium as gym

    shape = tuple(observation_space.shape)
    cnn = network == "cnn" or (network == "auto" and is_image_space(shape))
    if cnn:
        if not is_image_space(shape):
            raise ValueError(f"the CNN policy takes (H, W, C) images, not observations of shape {shape}")
        if isinstance(action_space, gym.spaces.Discrete):
            return CategoricalCNNPolicy(shape, int(action_space.n), hidden, activation)
        if isinstance(action_space, gym.spaces.Box):
            return GaussianCNNPolicy(shape, int(np.prod(action_space.shape)), hidden, activation, init_log_std)
    obs_dim = int(np.prod(shape))
    if isinstance(action_space, gym.spaces.Discrete):
        return CategoricalMLPPolicy(obs_dim, int(action_space.n), hidden, activation)
    if isinstance(action_space, gym.spaces.Box):
        return GaussianMLPPolicy(obs_dim, int(np.prod(action_space.shape)), hidden, activation, init_log_std)
    raise ValueError(f"unsupported action space {action_space}: use a Box or Discrete space")
