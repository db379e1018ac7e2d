"""Advantage estimation (GAE-λ, Schulman et al. 2016) and per-episode sums.

Arrays are time-major, shape (T, N): T steps of N environments. ``done`` marks the last step
of an episode (terminated or truncated), ``terminated`` a true end of the task, after which
nothing is bootstrapped; at a truncation (the horizon, or the end of the batch) the value of
the next state is bootstrapped.
"""

from __future__ import annotations

import numpy as np


def terminal_flags(terminated, truncated, gamma: float) -> np.ndarray:
    """Steps after which a stream bootstraps nothing.

    A true termination always ends the return. A time-limit truncation ends it too for an
    undiscounted stream (γ = 1: J_C and J_D are sums over the episode's horizon, and a critic
    that does not see the time has no fixed point if the horizon is bootstrapped); a
    discounted stream bootstraps V(final state) there. The cut at the end of a batch is not a
    flag at all: GAE always bootstraps it.
    """
    terminated = np.asarray(terminated, dtype=bool)
    return terminated | np.asarray(truncated, dtype=bool) if gamma >= 1.0 else terminated


def gae(rewards, values, next_values, terminated, done, gamma: float, lam: float) -> np.ndarray:
    """GAE-λ advantages.

    δ_t = r_t + γ·V(s_{t+1})·(1 − terminated_t) − V(s_t),  A_t = δ_t + γλ·(1 − done_t)·A_{t+1},
    with ``next_values[t]`` = V(s_{t+1}) of the state reached by step t (the episode's final
    state when it ended there) and A_T = 0 after the last step of the batch.
    """
    rewards = np.asarray(rewards, dtype=np.float64)
    not_terminal = 1.0 - np.asarray(terminated, dtype=np.float64)
    carry = gamma * lam * (1.0 - np.asarray(done, dtype=np.float64))
    deltas = rewards + gamma * np.asarray(next_values) * not_terminal - np.asarray(values)
    adv = np.empty_like(deltas)
    last = np.zeros(deltas.shape[1:])
    for t in range(deltas.shape[0] - 1, -1, -1):
        last = deltas[t] + carry[t] * last
        adv[t] = last
    return adv


def episode_sums(values, done, gamma: float = 1.0, max_start: int | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Σ_t γ^t v_t over every episode that ends inside the batch, and those episodes' lengths.

    Episodes are assumed to start at t = 0 of the batch (the sampler resets every environment
    at the start of a batch); an episode still running at the end is not counted. With
    ``max_start``, only episodes that start at a step t ≤ ``max_start`` are counted: with
    ``max_start = T − horizon`` these are exactly the episodes that complete whatever their
    length, an unbiased sample of episodes (the completed ones alone are biased towards short
    episodes, since the long ones are the ones cut by the batch end).
    """
    values = np.asarray(values, dtype=np.float64)
    done = np.asarray(done, dtype=bool)
    n = values.shape[1]
    acc, disc, length = np.zeros(n), np.ones(n), np.zeros(n, dtype=np.int64)
    start = np.zeros(n, dtype=np.int64)
    sums, lengths = [], []
    for t in range(values.shape[0]):
        acc += disc * values[t]
        disc *= gamma
        length += 1
        ended = done[t]
        if ended.any():
            keep = ended if max_start is None else ended & (start <= max_start)
            sums.append(acc[keep].copy())
            lengths.append(length[keep].copy())
            acc[ended], disc[ended], length[ended], start[ended] = 0.0, 1.0, 0, t + 1
    if not sums:
        return np.zeros(0), np.zeros(0, dtype=np.int64)
    return np.concatenate(sums), np.concatenate(lengths)
