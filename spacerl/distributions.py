"""Action distributions of the policies and their closed-form KL divergences.

The per-step divergence cost of docs/specification.md §1, D(s) = KL(π(·|s) ‖ π_B(·|s)), is
:meth:`Distribution.kl` of the policy's distribution against the baseline's.
"""

from __future__ import annotations

import math

import torch

LOG_2PI = math.log(2.0 * math.pi)


def kl_diag_gaussian(mean_p, log_std_p, mean_q, log_std_q):
    """KL(N(μ_p, σ_p²) ‖ N(μ_q, σ_q²)) for diagonal Gaussians, summed over the last axis.

    Σ_i [log σ_q − log σ_p + (σ_p² + (μ_p − μ_q)²) / (2σ_q²) − ½].
    """
    var_ratio = torch.exp(2.0 * (log_std_p - log_std_q))
    mean_term = (mean_p - mean_q) ** 2 * torch.exp(-2.0 * log_std_q)
    return (log_std_q - log_std_p + 0.5 * (var_ratio + mean_term) - 0.5).sum(-1)


def kl_categorical(logits_p, logits_q):
    """KL(p ‖ q) = Σ_a p(a) (log p(a) − log q(a)) for categorical distributions given by logits."""
    log_p = torch.log_softmax(logits_p, dim=-1)
    log_q = torch.log_softmax(logits_q, dim=-1)
    return (log_p.exp() * (log_p - log_q)).sum(-1)


class Distribution:
    """A batch of action distributions, one per state."""

    def log_prob(self, actions: torch.Tensor) -> torch.Tensor:
        raise NotImplementedError

    def entropy(self) -> torch.Tensor:
        raise NotImplementedError

    def sample(self, generator: torch.Generator | None = None) -> torch.Tensor:
        raise NotImplementedError

    def mode(self) -> torch.Tensor:
        raise NotImplementedError

    def kl(self, other: "Distribution") -> torch.Tensor:
        """Per-state KL(self ‖ other)."""
        raise NotImplementedError

    def mean_kl(self, other: "Distribution") -> torch.Tensor:
        """Per-state divergence of the action means only (an option beyond the paper); defined
        for Gaussians."""
        raise TypeError(f"a divergence of the action means is defined for Gaussian policies, not {type(self).__name__}")

    def detach(self) -> "Distribution":
        raise NotImplementedError

    def __getitem__(self, index) -> "Distribution":
        """The distributions of the states ``index`` (a slice or an index tensor)."""
        raise NotImplementedError

    def to(self, device) -> "Distribution":
        raise NotImplementedError

    @staticmethod
    def cat(parts: "list[Distribution]") -> "Distribution":
        """One batch from the batches ``parts`` (of one kind), in order."""
        return type(parts[0])._cat(parts)


class DiagGaussian(Distribution):
    """Diagonal Gaussian N(mean, exp(log_std)²); ``log_std`` broadcasts against ``mean``."""

    def __init__(self, mean: torch.Tensor, log_std: torch.Tensor):
        self.mean = mean
        self.log_std = log_std.expand_as(mean)

    def log_prob(self, actions):
        z = (actions - self.mean) * torch.exp(-self.log_std)
        return (-0.5 * z**2 - self.log_std - 0.5 * LOG_2PI).sum(-1)

    def entropy(self):
        return (self.log_std + 0.5 * (1.0 + LOG_2PI)).sum(-1)

    def sample(self, generator=None):
        noise = torch.randn(self.mean.shape, generator=generator, dtype=self.mean.dtype, device=self.mean.device)
        return self.mean + torch.exp(self.log_std) * noise

    def mode(self):
        return self.mean

    def kl(self, other):
        if not isinstance(other, DiagGaussian):
            raise TypeError(f"KL between a Gaussian and a {type(other).__name__} is not defined")
        return kl_diag_gaussian(self.mean, self.log_std, other.mean, other.log_std)

    def mean_kl(self, other):
        """KL(N(μ, σ_B²) ‖ N(μ_B, σ_B²)) = Σ_i (μ_i − μ_B,i)² / (2σ_B,i²): the KL the two would have
        with the other's standard deviations, so it pulls the means together and leaves σ alone."""
        if not isinstance(other, DiagGaussian):
            raise TypeError(f"a divergence of the action means needs a Gaussian baseline, not {type(other).__name__}")
        return 0.5 * ((self.mean - other.mean) ** 2 * torch.exp(-2.0 * other.log_std)).sum(-1)

    def detach(self):
        return DiagGaussian(self.mean.detach(), self.log_std.detach())

    def __getitem__(self, index):
        return DiagGaussian(self.mean[index], self.log_std[index])

    def to(self, device):
        return DiagGaussian(self.mean.to(device), self.log_std.to(device))

    @staticmethod
    def _cat(parts):
        return DiagGaussian(torch.cat([p.mean for p in parts]), torch.cat([p.log_std for p in parts]))


class Categorical(Distribution):
    """Categorical distribution over ``logits.shape[-1]`` actions."""

    def __init__(self, logits: torch.Tensor):
        self.logits = torch.log_softmax(logits, dim=-1)

    def log_prob(self, actions):
        return self.logits.gather(-1, actions.long().unsqueeze(-1)).squeeze(-1)

    def entropy(self):
        return -(self.logits.exp() * self.logits).sum(-1)

    def sample(self, generator=None):
        probs = self.logits.exp().reshape(-1, self.logits.shape[-1])
        out = torch.multinomial(probs, 1, generator=generator).squeeze(-1)
        return out.reshape(self.logits.shape[:-1])

    def mode(self):
        return self.logits.argmax(-1)

    def kl(self, other):
        if not isinstance(other, Categorical):
            raise TypeError(f"KL between a categorical and a {type(other).__name__} is not defined")
        return kl_categorical(self.logits, other.logits)

    def detach(self):
        return Categorical(self.logits.detach())

    def __getitem__(self, index):
        return Categorical(self.logits[index])

    def to(self, device):
        return Categorical(self.logits.to(device))

    @staticmethod
    def _cat(parts):
        return Categorical(torch.cat([p.logits for p in parts]))
