"""Baseline policies π_B (docs/specification.md §4) and the divergence cost D(s) = KL(π(·|s) ‖ π_B(·|s)).

A baseline is anything that gives an action distribution for a batch of observations:

* a policy file or checkpoint of this library (``path.safetensors``, or a run directory);
* a shipped one, ``builtin:cost``, ``builtin:reward`` or ``builtin:near`` — the paper's three
  kinds (J_C ≈ 0, J_C > h_C, J_C ≈ h_C) pre-trained for each point task — or ``builtin:demo``,
  learned from demonstrations (car-racing, docs/specification.md §5.9; :mod:`spacerl.demos`), and
  ``builtin:demo-v1``, the first such baseline, kept for the results made with it (as are the
  ants' first trained baselines, ``builtin:cost-v1``, ``builtin:reward-v1`` and ``builtin:near-v1``);
* a heuristic controller, any callable obs → action, wrapped as a Gaussian around its action.

With several baselines (the paper's "multiple baseline policies"), the update uses the
nearest one: the baseline with the smallest J_D for the current batch.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from importlib import resources
from pathlib import Path
from typing import ClassVar

import gymnasium as gym
import numpy as np
import torch

from spacerl.checkpoint import load_policy
from spacerl.distributions import DiagGaussian, Distribution
from spacerl.errors import SpaceRLError
from spacerl.policies import Policy

BUILTIN_KINDS = ("cost", "reward", "near", "demo", "demo-v1", "cost-v1", "reward-v1", "near-v1")
#: builtin:demo-v1 is car-racing's first demonstration baseline (the committed quick results used it);
#: builtin:{cost,reward,near}-v1 are the ants' first baselines (short trainings that stood still), kept for
#: the results made with them
#: the kinds ``spacerl baseline train`` makes; ``demo`` comes from ``spacerl baseline from-demos``
TRAINED_KINDS = ("cost", "reward", "near")


class Baseline:
    """A baseline policy: ``distribution(obs)`` for a batch of float32 observations."""

    name: str = "baseline"
    info: ClassVar[dict] = {}

    def distribution(self, obs: torch.Tensor) -> Distribution:
        raise NotImplementedError

    def check_spaces(self, observation_space: gym.Space, action_space: gym.Space) -> None:
        pass


class PolicyBaseline(Baseline):
    """A policy of this library used as a baseline (its weights frozen)."""

    def __init__(self, policy: Policy, name: str, info: dict | None = None):
        self.policy = policy.eval()
        for p in self.policy.parameters():
            p.requires_grad_(False)
        self.name = name
        self.info = info or {}

    def distribution(self, obs):
        with torch.no_grad():
            return self.policy.distribution(obs)

    def check_spaces(self, observation_space, action_space):
        check_policy_fits(self.policy, observation_space, action_space, f"baseline {self.name}")


def check_policy_fits(policy: Policy, observation_space: gym.Space, action_space: gym.Space, what: str) -> None:
    """Fail (naming ``what``, e.g. ``"policy FILE"``) if ``policy`` does not fit the task's spaces."""
    spec = policy.spec
    task_obs = tuple(observation_space.shape)
    base_obs = (spec["obs_dim"],)
    if isinstance(action_space, gym.spaces.Discrete):
        task_act, base_act = ("discrete", int(action_space.n)), ("discrete", spec.get("n_actions"))
    else:
        task_act, base_act = tuple(action_space.shape), (spec.get("act_dim"),)
    if (int(np.prod(task_obs)),) != base_obs or task_act != base_act:
        raise SpaceRLError(
            f"{what} does not fit the task: it takes observations of shape {base_obs} "
            f"and gives actions of shape {base_act}, the task has observations {task_obs} and actions {task_act}"
        )


class HeuristicBaseline(Baseline):
    """A rule-based controller ``fn(obs batch (B, obs_dim) numpy) → actions (B, act_dim)`` as N(fn(obs), σ²)."""

    def __init__(self, fn: Callable[[np.ndarray], np.ndarray], act_dim: int, log_std: float = 0.0,
                 name: str = "heuristic"):
        self.fn, self.act_dim, self.name = fn, int(act_dim), name
        self.log_std = torch.full((self.act_dim,), float(log_std))

    def distribution(self, obs):
        actions = np.asarray(self.fn(obs.detach().cpu().numpy()), dtype=np.float32)
        if actions.shape != (obs.shape[0], self.act_dim):
            raise SpaceRLError(f"heuristic baseline {self.name} returned actions of shape {actions.shape}, "
                               f"expected {(obs.shape[0], self.act_dim)}")
        return DiagGaussian(torch.from_numpy(actions), self.log_std)

    def check_spaces(self, observation_space, action_space):
        if not isinstance(action_space, gym.spaces.Box) or int(np.prod(action_space.shape)) != self.act_dim:
            raise SpaceRLError(f"heuristic baseline {self.name} gives {self.act_dim}-d actions, "
                               f"the task's action space is {action_space}")


def builtin_path(task: str, kind: str) -> Path:
    """Where the shipped baseline of ``kind`` for ``task`` lives inside the package."""
    if kind not in BUILTIN_KINDS:
        raise SpaceRLError(f"unknown builtin baseline {kind!r}; choose builtin:cost, builtin:reward, builtin:near, "
                           "builtin:demo, builtin:demo-v1 or (the ants) builtin:cost-v1, builtin:reward-v1, builtin:near-v1")
    return Path(str(resources.files("spacerl") / "data" / "baselines" / f"{task}-{kind}.safetensors"))


def baseline_path(spec: str, task: str | None) -> Path:
    """The policy file a baseline name of the command line stands for: ``builtin:KIND`` (for
    ``task``), a policy file, or a run directory (its final policy, else its last checkpoint)."""
    if spec.startswith("builtin:"):
        kind = spec.split(":", 1)[1]
        if kind not in BUILTIN_KINDS:
            builtin_path(task or "", kind)  # the error listing the kinds
        if not task:
            raise SpaceRLError(f"{spec} is shipped for each task: pass --task ({', '.join(shipped_tasks(kind))})")
        path = builtin_path(task, kind)
        if not path.is_file():
            if kind.startswith("demo"):
                raise SpaceRLError(f"no builtin demo baseline ships for task {task} (it ships for "
                                   f"{', '.join(shipped_tasks(kind)) or 'no task'}); learn one from demonstrations "
                                   "with 'spacerl baseline from-demos DIR --algo ddpg --updates N --out FILE'")
            shipped = [f"builtin:{k}" for k in BUILTIN_KINDS if builtin_path(task, k).is_file()]
            use = f"use --baseline {shipped[0]} (shipped for {task}: {', '.join(shipped)}), or " if shipped else ""
            raise SpaceRLError(f"no builtin {kind} baseline ships for task {task}; {use}train one with "
                               f"'spacerl baseline train --task {task} --kind {kind} --out FILE'")
        return path
    path = Path(spec)
    if path.is_dir():  # a run directory: its final policy, or its last checkpoint while it runs
        from spacerl.rundir import policy_path

        path = policy_path(path)
    return path


def shipped_tasks(kind: str | None = None) -> list[str]:
    """The tasks with shipped baselines (of ``kind``, or of any kind)."""
    from spacerl.tasks import TASKS

    kinds = BUILTIN_KINDS if kind is None else (kind,)
    return [t for t in TASKS if any(builtin_path(t, k).is_file() for k in kinds)]


def load_baseline(spec: str | Baseline | Callable, task: str) -> Baseline:
    """A baseline from its command-line form (``builtin:KIND``, a file, a run directory) or an object."""
    if isinstance(spec, Baseline):
        return spec
    if isinstance(spec, Policy):
        return PolicyBaseline(spec, "policy")
    if callable(spec):
        raise SpaceRLError("wrap a heuristic controller as HeuristicBaseline(fn, act_dim) to use it as a baseline")
    if not isinstance(spec, str) or not spec:
        raise SpaceRLError(f"invalid baseline {spec!r}")
    path = baseline_path(spec, task)
    policy, info = load_policy(path)
    return PolicyBaseline(policy, spec, info)


class WithLogStd(Baseline):
    """A Gaussian baseline with its standard deviation replaced: N(μ_B(s), exp(log_std)²) (an
    option beyond the paper, e.g. the learner's initial log std, so that the divergence does not
    pull the policy's σ towards a narrow baseline's)."""

    def __init__(self, base: Baseline, log_std: float):
        self.base, self.name, self.info = base, f"{base.name} (log std {log_std:g})", getattr(base, "info", {})
        self.log_std = float(log_std)

    def distribution(self, obs):
        dist = self.base.distribution(obs)
        if not isinstance(dist, DiagGaussian):
            raise SpaceRLError(f"baseline_log_std needs Gaussian baselines; {self.base.name} is {type(dist).__name__}")
        return DiagGaussian(dist.mean, torch.full_like(dist.mean[0], self.log_std))

    def check_spaces(self, observation_space, action_space):
        self.base.check_spaces(observation_space, action_space)


class BaselineSet:
    """One or more baselines; :meth:`divergences` gives D(s) to each, :meth:`nearest` picks one."""

    def __init__(self, baselines: Sequence[Baseline]):
        self.baselines = list(baselines)

    def with_log_std(self, log_std: float | None) -> "BaselineSet":
        """The same baselines with their Gaussian log std replaced by ``log_std`` (``None``: as they are)."""
        if log_std is None:
            return self
        return BaselineSet([WithLogStd(b, log_std) for b in self.baselines])

    def __len__(self):
        return len(self.baselines)

    def __bool__(self):
        return bool(self.baselines)

    def check_spaces(self, observation_space, action_space):
        for b in self.baselines:
            b.check_spaces(observation_space, action_space)

    def distributions(self, obs: torch.Tensor) -> list[Distribution]:
        return [b.distribution(obs) for b in self.baselines]
