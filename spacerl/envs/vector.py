"""Vectorised environments: the interface the sampler drives.

A :class:`VecEnv` steps ``num_envs`` copies of one task at once and resets each copy
automatically when its episode ends (terminated or truncated by the horizon), handing back
the episode's last observation in ``final_obs`` so the sampler can bootstrap the value at a
truncation. Costs are first-class: every step returns one per environment.

**Seeded episodes**: ``reset(seeds)`` seeds copy ``i``; its episode ``j`` (counting from 0 at
that reset, automatic resets included) is started with :func:`episode_seed` ``(seeds[i], j)``,
so any episode of a batch can be replayed alone (episode 0 uses ``seeds[i]`` itself).

Two kinds of implementation exist: native batched tasks (:mod:`spacerl.envs.mujoco.task`, whose
physics for all copies is computed in one call) and :class:`SerialVecEnv`, which drives any
Gymnasium environment that reports its cost in ``info["cost"]`` or returns the
safety-gymnasium 6-tuple ``(obs, reward, cost, terminated, truncated, info)``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Sequence

import gymnasium as gym
import numpy as np

from spacerl.errors import SpaceRLError


def episode_seed(seed: int, episode: int) -> int:
    """The reset seed of episode ``episode`` of a copy reset with ``seed`` (``seed`` itself for episode 0)."""
    if episode == 0:
        return int(seed)
    return int(np.random.SeedSequence([int(seed), int(episode)]).generate_state(1, dtype=np.uint64)[0])


@dataclass
class VecStep:
    """The result of one step of all environments (arrays with a leading ``num_envs`` axis).

    ``obs`` is the next observation; for an environment whose episode ended in this step it
    is already the first observation of its next episode, and ``final_obs`` holds the last
    observation of the finished episode (elsewhere ``final_obs`` equals ``obs``).
    """

    obs: np.ndarray
    reward: np.ndarray
    cost: np.ndarray
    terminated: np.ndarray
    truncated: np.ndarray
    final_obs: np.ndarray


class VecEnv:
    """Base class of vectorised environments with automatic reset in the same step.

    Subclasses set ``num_envs``, ``observation_space`` and ``action_space`` (the spaces of a
    single copy), ``horizon`` (the time limit of an episode, or ``None`` when unknown) and
    implement :meth:`reset` and :meth:`step`.
    """

    num_envs: int
    observation_space: gym.Space
    action_space: gym.Space
    horizon: int | None = None

    def reset(self, seeds: Sequence[int]) -> np.ndarray:
        """Seed copy ``i`` with ``seeds[i]``, start a new episode in every copy, return obs."""
        raise NotImplementedError

    def step(self, actions: np.ndarray) -> VecStep:
        raise NotImplementedError

    def close(self) -> None:
        pass

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def split_step_result(result: tuple) -> tuple:
    """Normalise one Gymnasium ``step`` result to ``(obs, reward, cost, terminated, truncated, info)``.

    Accepts the Gymnasium 5-tuple with the cost in ``info["cost"]`` and the safety-gymnasium
    6-tuple with the cost in third place. Raises :class:`SpaceRLError` when no cost is reported.
    """
    if len(result) == 6:
        obs, reward, cost, terminated, truncated, info = result
    elif len(result) == 5:
        obs, reward, terminated, truncated, info = result
        if not isinstance(info, dict) or "cost" not in info:
            raise SpaceRLError(
                "the environment does not report a cost: its step() must put it in "
                "info['cost'] or return the 6-tuple (obs, reward, cost, terminated, truncated, info)"
            )
        cost = info["cost"]
    else:
        raise SpaceRLError(f"step() returned a {len(result)}-tuple; expected 5 or 6 entries")
    return obs, float(reward), float(cost), bool(terminated), bool(truncated), info


class SerialVecEnv(VecEnv):
    """Any Gymnasium environments with a cost, stepped one after another in this process."""

    def __init__(self, env_fns: Sequence[Callable[[], gym.Env]]):
        if not env_fns:
            raise ValueError("SerialVecEnv needs at least one environment")
        self.envs = [fn() for fn in env_fns]
        first = self.envs[0]
        self.num_envs = len(self.envs)
        self.observation_space = first.observation_space
        self.action_space = first.action_space
        spec = getattr(first, "spec", None)
        self.horizon = getattr(spec, "max_episode_steps", None) if spec is not None else None
        box = isinstance(self.action_space, gym.spaces.Box)
        self._low = self.action_space.low if box else None
        self._high = self.action_space.high if box else None
        # integer observations (pixels) keep their dtype; everything else is float64
        dtype = getattr(self.observation_space, "dtype", None)
        self._obs_dtype = dtype if dtype is not None and np.issubdtype(dtype, np.integer) else np.float64
        self._seeds: list[int] | None = None
        self._episode = [0] * self.num_envs

    def _flat(self, obs) -> np.ndarray:
        return np.asarray(obs, dtype=self._obs_dtype)

    def _reset_copy(self, i: int) -> np.ndarray:
        seed = episode_seed(self._seeds[i], self._episode[i])
        self.envs[i].action_space.seed(seed)
        obs, _ = self.envs[i].reset(seed=seed)
        return self._flat(obs)

    def reset(self, seeds: Sequence[int]) -> np.ndarray:
        if len(seeds) != self.num_envs:
            raise ValueError(f"reset() got {len(seeds)} seeds for {self.num_envs} environments")
        self._seeds = [int(s) for s in seeds]
        self._episode = [0] * self.num_envs
        return np.stack([self._reset_copy(i) for i in range(self.num_envs)])

    def replay(self, seeds: Sequence[int], episodes: Sequence[int], actions: Sequence[Sequence[np.ndarray]]) -> None:
        """Bring every copy to where it was: copy ``i`` starts episode ``episodes[i]`` of
        ``seeds[i]`` again and takes ``actions[i]`` (what a restarted worker does)."""
        self._seeds = [int(s) for s in seeds]
        self._episode = [int(e) for e in episodes]
        for i, env in enumerate(self.envs):
            self._reset_copy(i)
            for a in actions[i]:
                a = np.clip(a, self._low, self._high) if self._low is not None else a
                env.step(a)

    def step(self, actions: np.ndarray) -> VecStep:
        if self._seeds is None:
            raise RuntimeError("call reset(seeds) before step()")
        n = self.num_envs
        obs_l, final_l = [], []
        reward = np.zeros(n)
        cost = np.zeros(n)
        terminated = np.zeros(n, dtype=bool)
        truncated = np.zeros(n, dtype=bool)
        if self._low is not None:  # Box actions: clip the Gaussian sample to the bounds (as SB3 does)
            actions = np.clip(actions, self._low, self._high)
        for i, env in enumerate(self.envs):
            o, r, c, te, tr, _ = split_step_result(env.step(actions[i]))
            reward[i], cost[i], terminated[i], truncated[i] = r, c, te, tr
            o = self._flat(o)
            final_l.append(o)
            if te or tr:
                self._episode[i] += 1
                o = self._reset_copy(i)
            obs_l.append(o)
        return VecStep(np.stack(obs_l), reward, cost, terminated, truncated, np.stack(final_l))

    def close(self) -> None:
        for env in self.envs:
            env.close()
