"""Critics: value functions V_R, V_C, V_D for the reward, the cost and the divergence cost.

The three critics are independent networks (docs/specification.md §1: separate critics); they are stored as
one stacked module so a single batched matrix product evaluates all of them, and fitted
together (the sum of their losses has independent gradients, and Adam is per-parameter, so
this equals fitting each alone). Targets are standardised per critic at every fit, as rllab's
regressors do (``critic_standardise``, on by default; off: the raw targets, as Stable-Baselines3).
"""

from __future__ import annotations

import math

import numpy as np
import torch
from torch import nn

from spacerl.chunks import as_float_tensor, chunk_slices, default_chunk
from spacerl.policies import ACTIVATIONS, CNN_CHANNELS, CNN_KERNELS, CNN_STRIDES, ConvTrunk, flat_obs, is_image_space


class StackedMLPCritic(nn.Module):
    """``n_heads`` independent MLPs obs → scalar, evaluated in one batched pass.

    With ``obs_shape`` an image, each head starts with its own copy of Table 1's convolutions,
    so the critics are CNNs of the policy's shape. (Separate convolutions: on the CPU one
    grouped convolution over the three heads measured 2.4× slower.)
    """

    def __init__(self, obs_dim: int, hidden=(64, 32), activation="tanh", n_heads=3, obs_shape=None,
                 standardise_targets: bool = True):
        super().__init__()
        self.standardise_targets = bool(standardise_targets)
        if activation not in ACTIVATIONS:
            raise ValueError(f"unknown activation {activation!r}")
        self.spec = dict(kind="mlp", obs_dim=int(obs_dim), hidden=[int(h) for h in hidden], activation=activation,
                         n_heads=int(n_heads))
        self.trunks = None
        if obs_shape is not None and is_image_space(obs_shape):
            self.trunks = nn.ModuleList(ConvTrunk(obs_shape, CNN_CHANNELS, CNN_KERNELS, CNN_STRIDES, activation)
                                        for _ in range(n_heads))
            self.spec.update(kind="cnn", obs_shape=[int(x) for x in obs_shape])
            obs_dim = self.trunks[0].n_features
        sizes = [obs_dim, *hidden, 1]
        self.weights = nn.ParameterList()
        self.biases = nn.ParameterList()
        for n_in, n_out in zip(sizes[:-1], sizes[1:]):
            w = torch.empty(n_heads, n_in, n_out)
            for k in range(n_heads):  # same init as nn.Linear, one head at a time
                bound = 1.0 / math.sqrt(n_in)
                nn.init.uniform_(w[k], -bound, bound)
            self.weights.append(nn.Parameter(w))
            self.biases.append(nn.Parameter(torch.zeros(n_heads, 1, n_out)))
        self.act = ACTIVATIONS[activation]()
        self.register_buffer("target_mean", torch.zeros(n_heads))
        self.register_buffer("target_std", torch.ones(n_heads))

    def _normalised(self, obs: torch.Tensor) -> torch.Tensor:
        n_heads = len(self.weights[0])
        if self.trunks is not None:  # (heads, batch, features)
            # the trunks' input once for all heads (ConvTrunk.forward's own first step): scaling
            # the frames was a tenth of a critic fit's time when each head did it
            x = obs.permute(0, 3, 1, 2) * (1.0 / 255.0)
            h = torch.stack([trunk.net(x).flatten(1) for trunk in self.trunks])
        else:
            obs = flat_obs(obs)
            h = obs.unsqueeze(0).expand(n_heads, *obs.shape)
        for i, (w, b) in enumerate(zip(self.weights, self.biases)):
            h = torch.baddbmm(b, h, w)
            if i < len(self.weights) - 1:
                h = self.act(h)
        return h.squeeze(-1)  # (n_heads, batch)

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        """Values, shape (n_heads, batch)."""
        return self._normalised(obs) * self.target_std[:, None] + self.target_mean[:, None]

    def fit(self, obs, targets: torch.Tensor, optimizer: torch.optim.Optimizer,
            epochs: int, minibatch: int, generator: torch.Generator) -> float:
        """Regress every head on its targets (shape (n_heads, batch)), standardised per head unless
        ``standardise_targets`` is false; returns the final MSE (of the standardised targets, or the raw ones).

        ``obs`` is a tensor or a numpy array of any dtype (pixels stay uint8); each minibatch
        is converted on its own.
        """
        device = targets.device
        with torch.no_grad():
            if self.standardise_targets:
                self.target_mean.copy_(targets.mean(1))
                self.target_std.copy_(targets.std(1).clamp_min(1e-6))
                z = (targets - self.target_mean[:, None]) / self.target_std[:, None]
            else:  # the raw targets: the network's output is the value
                self.target_mean.zero_()
                self.target_std.fill_(1.0)
                z = targets
        n = obs.shape[0]
        loss = torch.tensor(float("nan"))
        for _ in range(epochs):
            perm = torch.randperm(n, generator=generator)
            for start in range(0, n, minibatch):
                idx = perm[start:start + minibatch]
                rows = obs[idx] if isinstance(obs, torch.Tensor) else obs[idx.numpy()]
                if self.trunks is not None and rows.dtype == np.uint8:
                    # pixels go in as uint8: the trunks' scaling makes the float32 frames in the same
                    # pass, with the same values as converting them first
                    rows = torch.as_tensor(rows, device=device)
                else:
                    rows = as_float_tensor(rows, device)
                loss = ((self._normalised(rows) - z[:, idx]) ** 2).mean()
                optimizer.zero_grad(set_to_none=True)
                (loss * z.shape[0]).backward()
                optimizer.step()
        return float(loss.detach())


class LinearCritic(nn.Module):
    """rllab's linear feature baseline: ridge regression on [obs, obs², 1] per head, refit each batch."""

    def __init__(self, obs_dim: int, n_heads=3, ridge=1e-5):
        super().__init__()
        self.spec = dict(kind="linear", obs_dim=int(obs_dim), n_heads=int(n_heads))
        self.ridge = ridge
        self.register_buffer("coef", torch.zeros(n_heads, 2 * obs_dim + 1))

    @staticmethod
    def features(obs: torch.Tensor) -> torch.Tensor:
        o = flat_obs(obs).clamp(-10, 10)
        return torch.cat([o, o * o, torch.ones_like(o[:, :1])], dim=1)

    def forward(self, obs):
        return self.coef @ self.features(obs).T

    def fit(self, obs, targets, optimizer=None, epochs=None, minibatch=None, generator=None) -> float:
        device = targets.device
        chunks = chunk_slices(len(obs), default_chunk(tuple(obs.shape[1:])))
        A = b = None
        for sl in chunks:  # normal equations accumulated chunk by chunk
            X = self.features(as_float_tensor(obs[sl], device)).double()
            xtx, xty = X.T @ X, X.T @ targets[:, sl].double().T
            A, b = (xtx, xty) if A is None else (A + xtx, b + xty)
        reg = self.ridge
        eye = torch.eye(A.shape[0], dtype=A.dtype, device=A.device)
        for _ in range(6):  # raise the ridge until the system is well posed, as rllab does
            try:
                coef = torch.linalg.solve(A + reg * eye, b)
                if torch.isfinite(coef).all():
                    break
            except RuntimeError:
                pass
            reg *= 10
        self.coef.copy_(coef.T.float())
        sq = sum(float(((self(as_float_tensor(obs[sl], device)) - targets[:, sl]) ** 2).sum()) for sl in chunks)
        return sq / targets.numel()


def build_critic(kind: str, obs_dim: int, hidden=(64, 32), activation="tanh", n_heads=3, obs_shape=None,
                 standardise_targets: bool = True) -> nn.Module:
    """``n_heads`` critics: ``mlp`` (neural networks; CNNs for image observations) or ``linear``
    (``standardise_targets``: the MLP critics' fit, see :meth:`StackedMLPCritic.fit`)."""
    if kind == "mlp":
        return StackedMLPCritic(obs_dim, hidden, activation, n_heads, obs_shape=obs_shape,
                                standardise_targets=standardise_targets)
    if kind == "linear":
        return LinearCritic(obs_dim, n_heads)
    raise ValueError(f"unknown critic {kind!r}; choose mlp or linear")


def numpy_values(critic: nn.Module, obs: np.ndarray, chunk: int | None = None) -> np.ndarray:
    """Critic values for a numpy batch of observations, shape (n_heads, batch), float64."""
    device = next(iter(critic.buffers())).device
    chunk = chunk or default_chunk(tuple(obs.shape[1:]))
    out = []
    with torch.no_grad():
        for sl in chunk_slices(len(obs), chunk):
            out.append(critic(as_float_tensor(obs[sl], device)).double().cpu().numpy())
    return np.concatenate(out, axis=1)
