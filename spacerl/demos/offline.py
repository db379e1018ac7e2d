"""Learning a baseline π_B from demonstrations (docs/specification.md §5.9, offline learners).

* ``algo="ddpg"`` — the paper's: DDPG on the recorded transitions (replay = the demonstrations;
  reward, termination from the files), actor lr 1e-4, Q lr 1e-3, Adam, target networks updated
  softly (τ = 0.005), γ from Table 1 (0.99). The actor is the mean of Table 1's CNN policy
  (:class:`~spacerl.policies.GaussianCNNPolicy`), a deterministic action in R³ (steer, gas,
  brake) that the environment snaps to the 12 combinations; Q(s, a) is the same CNN with the
  action joined to the convolutions' features before the dense layers (32, 16, tanh). Two
  choices of ours (the paper gives none): the actor's loss is −Q(s, μ(s)) divided by the batch's
  mean |Q| (a scale-free gradient), plus the squared distance of μ(s) from the box the recorded
  actions span ([−1, 1] × [0, 1] × [0, 0.2]), so that the actor stays where Q has data.
  ``bc_weight`` > 0 adds that weight times the behaviour-cloning loss (TD3+BC's regulariser; 0,
  plain DDPG, by default).
* ``algo="bc"`` — behaviour cloning: least squares of the actor's μ(s) onto the recorded actions'
  (steer, gas, brake) values (Adam, lr 1e-3).

π_B is the actor with a state-independent standard deviation ``std`` (its ``log_std``
parameter), saved with :func:`spacerl.checkpoint.save_policy` — an ordinary spacerl policy file,
so KL(π ‖ π_B) stays closed form and ``--baseline FILE`` takes it. The costs in the files are
not used by either learner (the paper's demonstrated baseline ignores the braking constraint).
"""

from __future__ import annotations

import copy
import math
import shlex
import time
from pathlib import Path

import numpy as np
import torch
from torch import nn

from spacerl.chunks import as_float_tensor
from spacerl.demos.format import Demos, load_demos
from spacerl.errors import SpaceRLError
from spacerl.policies import CNN_CHANNELS, CNN_HIDDEN, CNN_KERNELS, CNN_STRIDES, ConvTrunk, GaussianCNNPolicy, mlp

ALGOS = ("ddpg", "bc")
#: the box the 12 combinations span: (steer, gas, brake)
ACTION_LOW = (-1.0, 0.0, 0.0)
ACTION_HIGH = (1.0, 1.0, 0.2)


class QNetwork(nn.Module):
    """Q(s, a): Table 1's convolutions, then (features ‖ action) → dense (32, 16) → scalar, tanh."""

    def __init__(self, obs_shape, act_dim: int = 3, hidden=CNN_HIDDEN, activation="tanh"):
        super().__init__()
        self.trunk = ConvTrunk(obs_shape, CNN_CHANNELS, CNN_KERNELS, CNN_STRIDES, activation)
        self.head = mlp([self.trunk.n_features + act_dim, *hidden, 1], activation)

    def value(self, features: torch.Tensor, action: torch.Tensor) -> torch.Tensor:
        return self.head(torch.cat([features, action], dim=1)).squeeze(1)

    def forward(self, obs, action):
        return self.value(self.trunk(obs), action)


def _soft_update(target: nn.Module, source: nn.Module, tau: float) -> None:
    with torch.no_grad():
        for t, s in zip(target.parameters(), source.parameters()):
            t.mul_(1.0 - tau).add_(s, alpha=tau)


def _box_penalty(mu: torch.Tensor, low: torch.Tensor, high: torch.Tensor) -> torch.Tensor:
    return ((mu - torch.maximum(torch.minimum(mu, high), low)) ** 2).sum(1).mean()


def _actor(shape, std) -> GaussianCNNPolicy:
    """The actor of π_B with its fixed standard deviation: one for every action dimension or one per
    dimension (steer, gas, brake). Neither loss reads it, so the actor trains the same whatever it is."""
    stds = [float(std)] * 3 if np.isscalar(std) else [float(x) for x in std]
    actor = GaussianCNNPolicy(shape, 3, init_log_std=math.log(stds[0]))
    with torch.no_grad():
        actor.log_std.copy_(torch.log(torch.tensor(stds)))
    actor.log_std.requires_grad_(False)
    return actor


def check_std(std) -> float | list[float]:
    """``std`` as π_B's file records it: a positive number, or three (steer, gas, brake)."""
    values = [std] if np.isscalar(std) else list(std)
    if len(values) not in (1, 3) or not all(isinstance(v, (int, float)) and v > 0 and math.isfinite(v)
                                            for v in values):
        raise SpaceRLError(f"--std must be a positive number or three (steer, gas, brake), got {std}")
    return float(values[0]) if np.isscalar(std) else [float(v) for v in values]


def bc_loss(actor: GaussianCNNPolicy, obs: torch.Tensor, actions: torch.Tensor) -> torch.Tensor:
    return ((actor.features(obs) - actions) ** 2).sum(1).mean()


def fit_bc(demos: Demos, updates: int, batch_size: int, seed: int, std, lr: float = 1e-3,
           progress: bool = True) -> tuple[GaussianCNNPolicy, dict]:
    """Behaviour cloning: the actor's mean regressed onto the recorded (steer, gas, brake)."""
    from tqdm import tqdm

    torch.manual_seed(seed)
    rng = np.random.default_rng(seed)
    actor = _actor(demos.obs.shape[1:], std)
    opt = torch.optim.Adam([p for p in actor.parameters() if p.requires_grad], lr=lr)
    values = torch.from_numpy(demos.action_values)
    probe = rng.choice(len(demos), size=min(len(demos), 2048), replace=False)

    def probe_loss():
        with torch.no_grad():
            return float(bc_loss(actor, as_float_tensor(demos.obs[probe]), values[probe]))

    first = probe_loss()
    bar = tqdm(total=updates, disable=not progress, unit="update", desc="behaviour cloning")
    for _ in range(updates):
        idx = rng.integers(0, len(demos), size=batch_size)
        loss = bc_loss(actor, as_float_tensor(demos.obs[idx]), values[idx])
        opt.zero_grad()
        loss.backward()
        opt.step()
        bar.set_postfix(loss=f"{loss.item():.4f}", refresh=False)  # this update's batch
        bar.update(1)
    end = probe_loss()
    bar.set_postfix(loss=f"{first:.4f} → {end:.4f}")  # the probe's, as the policy file records them
    bar.close()
    return actor, {"bc_loss_start": first, "bc_loss_end": end}


def fit_ddpg(demos: Demos, updates: int, batch_size: int, seed: int, std, gamma: float,
             actor_lr: float = 1e-4, q_lr: float = 1e-3, tau: float = 0.005, bc_weight: float = 0.0,
             progress: bool = True) -> tuple[GaussianCNNPolicy, dict]:
    """DDPG on the demonstrations' transitions (see the module's description)."""
    from tqdm import tqdm

    trans = demos.transitions()
    if len(trans) == 0:
        raise SpaceRLError("the demonstrations hold no complete transition (every episode is one step long "
                           "or cut short): DDPG needs (s, a, r, s') — record longer episodes, or use --algo bc")
    torch.manual_seed(seed)
    rng = np.random.default_rng(seed)
    shape = demos.obs.shape[1:]
    actor = _actor(shape, std)
    q = QNetwork(shape)
    actor_t, q_t = copy.deepcopy(actor), copy.deepcopy(q)
    for p in (*actor_t.parameters(), *q_t.parameters()):
        p.requires_grad_(False)
    actor_opt = torch.optim.Adam([p for p in actor.parameters() if p.requires_grad], lr=actor_lr)
    q_opt = torch.optim.Adam(q.parameters(), lr=q_lr)
    values = torch.from_numpy(demos.action_values)
    reward = torch.from_numpy(demos.reward)
    term = torch.from_numpy(demos.terminated.astype(np.float32))
    low, high = torch.tensor(ACTION_LOW), torch.tensor(ACTION_HIGH)
    last = len(demos) - 1
    stats = {"q_loss": float("nan"), "q_mean": float("nan"), "actor_box": float("nan")}
    bar = tqdm(range(updates), disable=not progress, unit="update", desc="DDPG")
    for u in bar:
        idx = trans[rng.integers(0, len(trans), size=batch_size)]
        s = as_float_tensor(demos.obs[idx])
        s2 = as_float_tensor(demos.obs[np.minimum(idx + 1, last)])  # unused (× 0) where terminated
        a = values[idx]
        with torch.no_grad():
            y = reward[idx] + gamma * (1.0 - term[idx]) * q_t(s2, actor_t.features(s2))
        feats = q.trunk(s)
        q_sa = q.value(feats, a)
        q_loss = ((q_sa - y) ** 2).mean()
        mu = actor.features(s)
        q_mu = q.value(feats.detach(), mu)
        box = _box_penalty(mu, low, high)
        actor_loss = -q_mu.mean() / (q_mu.detach().abs().mean() + 1e-6) + box
        if bc_weight:
            actor_loss = actor_loss + bc_weight * ((mu - a) ** 2).sum(1).mean()
        actor_opt.zero_grad()
        actor_loss.backward()
        q_opt.zero_grad()  # the actor's loss also reached Q's head: only q_loss trains Q
        q_loss.backward()
        q_opt.step()
        actor_opt.step()
        _soft_update(q_t, q, tau)
        _soft_update(actor_t, actor, tau)
        if u % 50 == 0 or u == updates - 1:
            stats = {"q_loss": q_loss.item(), "q_mean": q_sa.mean().item(), "actor_box": box.item()}
            bar.set_postfix(q_loss=f"{stats['q_loss']:.3g}", q=f"{stats['q_mean']:.3g}")
    bar.close()
    with torch.no_grad():
        probe = rng.choice(len(demos), size=min(len(demos), 2048), replace=False)
        agree = _agreement(actor, demos, probe)
    return actor, {**stats, "transitions": int(len(trans)), "agreement": agree}


def _agreement(actor: GaussianCNNPolicy, demos: Demos, rows) -> float:
    """The share of ``rows`` whose snapped actor action is the recorded combination."""
    from spacerl.envs.car_racing.env import snap_index

    with torch.no_grad():
        mu = actor.features(as_float_tensor(demos.obs[rows])).numpy()
    return float(np.mean([snap_index(m) == a for m, a in zip(mu, demos.action[rows])]))


def train_from_demos(dirs, algo: str, updates: int, out, seed: int = 0, batch_size: int = 64, std=0.05,
                     eval_episodes: int = 0, progress: bool = True, bc_weight: float = 0.0,
                     command: str | None = None, skip_damaged: bool = False) -> dict:
    """Learn π_B from the demonstration directories ``dirs`` and write it to ``out``; returns its info.
    ``skip_damaged``: leave damaged or missing chunks out (one warning each) instead of stopping."""
    from spacerl.checkpoint import save_policy
    from spacerl.tasks import registered_preset

    if algo not in ALGOS:
        raise SpaceRLError(f"unknown algorithm {algo!r} for demonstrations; choose ddpg or bc")
    std = check_std(std)
    dirs = [dirs] if isinstance(dirs, (str, Path)) else list(dirs)
    demos = load_demos(*dirs, skip_damaged=skip_damaged)
    task = demos.manifest["task"]
    preset = registered_preset(task)
    gamma = preset.gamma if preset else 0.99
    start = time.perf_counter()
    if algo == "bc":
        actor, stats = fit_bc(demos, updates, batch_size, seed, std, progress=progress)
    else:
        actor, stats = fit_ddpg(demos, updates, batch_size, seed, std, gamma, bc_weight=bc_weight, progress=progress)
    seconds = time.perf_counter() - start
    sources = demos.manifest.get("sources", [demos.manifest["source"]])
    info = {"task": task, "kind": "demo", "algo": algo, "updates": updates, "batch_size": batch_size, "seed": seed,
            "std": std, "demos": [str(d) for d in dirs], "demo_source": ",".join(sorted(set(sources))),
            "demo_steps": len(demos), "demo_episodes": int(len(np.unique(demos.episode))),
            "train_seconds": round(seconds, 1), "h_c": preset.h_c if preset else None, **stats}
    if algo == "ddpg":
        info["bc_weight"] = bc_weight
    if eval_episodes:
        from spacerl.evaluate import evaluate

        ev = evaluate(actor, task, eval_episodes, seed=seed + 1, gamma=gamma).summary()
        info.update({"J_R": ev["return_discounted"][0], "J_R_std": ev["return_discounted"][1],
                     "J_C": ev["cost"][0], "J_C_std": ev["cost"][1], "undiscounted_return": ev["return"][0],
                     "undiscounted_return_std": ev["return"][1], "eval_episodes": eval_episodes})
    info["command"] = command or (f"spacerl baseline from-demos {' '.join(shlex.quote(str(d)) for d in dirs)} "
                                  f"--algo {algo} --updates {updates} --batch-size {batch_size} --seed {seed} "
                                  f"--std {std if np.isscalar(std) else ','.join(f'{v:g}' for v in std)} "
                                  f"--out {shlex.quote(str(out))}")
    save_policy(out, actor, **info)
    return info
