"""The training loop: collect a batch with π^k, then turn it into π^{k+1} (SB3's on-policy template).

One update k:

1. **collect** — ``batch_size`` samples from fresh resets seeded by (seed, k);
2. **evaluate** — D(s) = KL(π^k ‖ π_B) for each baseline (the nearest is used), values of the
   three critics, GAE-λ advantages with each stream's (γ, λ) (bootstrapping the batch's cut
   episodes, and time-limit truncations of the discounted reward; see
   :func:`~spacerl.advantages.terminal_flags`), J_R, J_C, J_D from the completed episodes;
3. **linearise** — g, a, c (gradients of the importance-sampled surrogates, in per-episode
   units), b = J_D − h_D^k, d = J_C − h_C, F (damped Fisher on a subsample);
4. **step** — the algorithm's rule (:mod:`spacerl.algorithms`), a line search for TRPO/CPO;
5. **bookkeeping** — fit the critics, h_D^{k+1} by Lemma 4.1's rule, log a row, checkpoint.

Everything random in update k is drawn from generators seeded by (seed, k), and the
checkpoint written after each update holds all that the next update needs, so a run resumed
after a crash produces exactly the rows an uninterrupted run would.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np
import torch
from torch.nn.utils import parameters_to_vector, vector_to_parameters

from spacerl.advantages import episode_sums, gae, terminal_flags
from spacerl.algorithms import ALGORITHMS, Linearisation, SurrogateChange, line_search
from spacerl.baselines import BaselineSet
from spacerl.checkpoint import load_checkpoint, save_checkpoint
from spacerl.config import TrainConfig
from spacerl.critics import build_critic, numpy_values
from spacerl.errors import SpaceRLError
from spacerl.fisher import flat_grad, make_fisher_vector_product
from spacerl.logger import RunLogger
from spacerl.policies import Policy, policy_for_spaces
from spacerl.sampling import Batch, Sampler, batch_generator, batch_seeds, plan_sampling
from spacerl.tasks import make_vec_env
from spacerl.updates import NotPositiveDefiniteError, next_h_d

CHECKPOINT = "checkpoint.safetensors"
POLICY_FILE = "policy.safetensors"

#: Columns of progress.csv, in order.
COLUMNS = [
    "update", "env_steps", "episodes", "return_discounted", "return", "cost", "divergence", "h_d",
    "cumulative_cost", "kl", "entropy", "nu_a", "nu_c", "step_case", "backtracks", "baseline", "lambda",
    "phase", "critic_loss", "sample_seconds", "train_seconds", "update_seconds",
]
TIMING_COLUMNS = ("sample_seconds", "train_seconds", "update_seconds")


@dataclass
class EpisodeStats:
    return_discounted: float
    ret: float
    cost: float
    divergence: float
    episodes: int
    mean_length: float


class Trainer:
    """Runs one training run in ``run_dir`` (see the module docstring)."""

    def __init__(self, config: TrainConfig, env_source, baselines: BaselineSet, run_dir: str | Path,
                 max_envs: int | None = None):
        self.cfg = cfg = config
        self.run_dir = Path(run_dir)
        if cfg.torch_threads:
            torch.set_num_threads(cfg.torch_threads)
        horizon_env = make_vec_env(env_source, 1)
        horizon = horizon_env.horizon
        native = type(horizon_env).__name__ != "SerialVecEnv"
        horizon_env.close()
        if max_envs is None:
            max_envs = cfg.num_envs or (1000 if native else 16)
        num_envs, n_steps = plan_sampling(cfg.batch_size, horizon, max_envs)
        self.env = make_vec_env(env_source, num_envs)
        self.sampler = Sampler(self.env, n_steps)
        self.horizon = horizon

        obs_space, act_space = self.env.observation_space, self.env.action_space
        if len(obs_space.shape) != 1:
            raise SpaceRLError(f"observations of shape {obs_space.shape} need a CNN policy, not available yet")
        self.baselines = baselines
        baselines.check_spaces(obs_space, act_space)

        torch.manual_seed(cfg.seed)
        self.policy: Policy = policy_for_spaces(obs_space, act_space, cfg.policy_hidden, "tanh", cfg.init_log_std)
        obs_dim = int(np.prod(obs_space.shape))
        self.critic = build_critic(cfg.critic, obs_dim, cfg.policy_hidden, "tanh", n_heads=3)
        self.critic_opt = torch.optim.Adam(self.critic.parameters(), lr=cfg.critic_lr) if cfg.critic == "mlp" else None
        self.algorithm = ALGORITHMS[cfg.algo]
        self.state = dict(update=0, env_steps=0, h_d=float(cfg.hd0), j_c_prev=None, j_r_prev=None,
                          cumulative_cost=0.0, phase="imitate" if cfg.algo == "pretrain" else "",
                          baseline_return=None)
        self.logger = RunLogger(self.run_dir, COLUMNS)

    # ------------------------------------------------------------------------------------
    def resume(self) -> None:
        """Restore the last checkpoint of ``run_dir`` and drop log rows written after it."""
        path = self.run_dir / CHECKPOINT
        if not path.exists():
            return
        self.state = load_checkpoint(path, self.policy, self.critic, self.critic_opt)
        self.logger.restore(self.state["update"])

    def save(self) -> None:
        save_checkpoint(self.run_dir / CHECKPOINT, self.policy, self.critic, self.critic_opt,
                        self.cfg.to_dict(), self.state)

    def close(self) -> None:
        self.logger.close()
        self.env.close()

    # ------------------------------------------------------------------------------------
    def learn(self, total_updates: int, progress: bool = True, on_update: Callable[[dict], None] | None = None):
        """Run updates until ``total_updates`` have been done; returns the rows of this call."""
        from tqdm import tqdm

        rows = []
        if self.cfg.algo == "pretrain" and self.state.get("baseline_return") is None:
            self.state["baseline_return"] = self._baseline_return()
        bar = tqdm(total=total_updates, initial=self.state["update"], disable=not progress, unit="update",
                   dynamic_ncols=True)
        try:
            while self.state["update"] < total_updates:
                row = self.update()
                rows.append(row)
                self.logger.log(row)
                if self.state["update"] % self.cfg.checkpoint_every == 0 or self.state["update"] == total_updates:
                    self.save()
                bar.update(1)
                bar.set_postfix(J_R=f"{row['return_discounted']:.3g}", J_C=f"{row['cost']:.3g}",
                                J_D=f"{row['divergence']:.3g}", refresh=False)
                if on_update is not None:
                    on_update(row)
        finally:
            bar.close()
        return rows

    def _baseline_return(self) -> float:
        """J_R of the (first) baseline, measured on one batch (for the pre-training switch)."""
        batch = self.sampler.collect(self.baselines.baselines[0], batch_seeds(self.cfg.seed, 2**31 - 1, self.env.num_envs),
                                     batch_generator(self.cfg.seed, 2**31 - 1, 1))
        disc, _ = episode_sums(batch.rewards, batch.done, self.cfg.gamma)
        return float(disc.mean()) if len(disc) else 0.0

    # ------------------------------------------------------------------------------------
    def update(self) -> dict:
        cfg, st = self.cfg, self.state
        k = st["update"]
        batch = self.sampler.collect(self.policy, batch_seeds(cfg.seed, k, self.env.num_envs),
                                     batch_generator(cfg.seed, k, 1))
        t0 = time.perf_counter()
        row = self._train(batch, k)
        train_seconds = time.perf_counter() - t0
        row.update(sample_seconds=batch.seconds, train_seconds=train_seconds,
                   update_seconds=batch.seconds + train_seconds)
        return row

    def _divergence(self, batch: Batch, obs: torch.Tensor, dist):
        """D(s_t) to the nearest baseline (by J_D), the baseline's index and its distributions."""
        if not self.baselines:
            return np.zeros(batch.rewards.shape), -1, None
        with torch.no_grad():
            base_dists = self.baselines.distributions(obs)
            per_base = [dist.kl(bd).double().numpy().reshape(batch.rewards.shape) for bd in base_dists]
        j_d = [episode_sums(d, batch.done)[0].mean() if batch.done.any() else d.sum(0).mean() for d in per_base]
        i = int(np.argmin(j_d))
        return per_base[i], i, base_dists[i]

    def _values(self, batch: Batch) -> tuple[np.ndarray, np.ndarray]:
        """Critic values V(s_t) and V(s_{t+1}), shape (3, T, N); V(s_{t+1}) is V(s_{t+1}) of the next
        row except where the episode ended or the batch ends, where the final state is evaluated."""
        shape = batch.rewards.shape
        values = numpy_values(self.critic, batch.flat("obs")).reshape(3, *shape)
        next_values = np.empty_like(values)
        next_values[:, :-1] = values[:, 1:]
        fresh = batch.done.copy()
        fresh[-1] = True
        t_idx, e_idx = np.nonzero(fresh)
        next_values[:, t_idx, e_idx] = numpy_values(self.critic, batch.next_obs[t_idx, e_idx])
        return values, next_values

    def _stats(self, batch: Batch, div: np.ndarray) -> EpisodeStats:
        done = batch.done
        if not done.any():
            raise SpaceRLError(
                f"no episode finished within the batch of {batch.n_steps} steps per environment: "
                "increase --batch-size or lower the number of environments")
        disc, lengths = episode_sums(batch.rewards, done, self.cfg.gamma)
        ret, _ = episode_sums(batch.rewards, done)
        cost, _ = episode_sums(batch.costs, done)
        dsum, _ = episode_sums(div, done)
        return EpisodeStats(float(disc.mean()), float(ret.mean()), float(cost.mean()), float(dsum.mean()),
                            int(len(disc)), float(lengths.mean()))

    def _train(self, batch: Batch, k: int) -> dict:
        cfg, st = self.cfg, self.state
        obs = torch.as_tensor(batch.flat("obs"), dtype=torch.float32)
        actions = torch.as_tensor(batch.flat("actions"))
        params = [p for p in self.policy.parameters()]
        dist = self.policy.distribution(obs)  # π^k, with its graph for the gradients below
        old_dist = dist.detach()
        with torch.no_grad():
            old_logp = old_dist.log_prob(actions)
        div, base_index, base_dist = self._divergence(batch, obs, old_dist)
        ep = self._stats(batch, div)

        # --- advantages (GAE-λ per stream) and critic targets ---------------------------------
        values, next_values = self._values(batch)
        streams = ((batch.rewards, cfg.gamma, cfg.lam_r), (batch.costs, cfg.gamma_c, cfg.lam_c), (div, cfg.gamma_d, cfg.lam_d))
        advs = np.stack([gae(r, values[i], next_values[i], terminal_flags(batch.terminated, batch.truncated, g),
                             batch.done, g, lam) for i, (r, g, lam) in enumerate(streams)])
        targets = torch.as_tensor((advs + values).reshape(3, -1), dtype=torch.float32)
        adv_t = torch.as_tensor(advs.reshape(3, -1), dtype=torch.float32)
        adv_t = adv_t - adv_t.mean(1, keepdim=True)  # baseline subtraction; the scale is kept (units matter)

        # --- linearise at θ^k ----------------------------------------------------------------
        scale = ep.mean_length  # per-sample means → per-episode sums
        direct = base_dist is not None and cfg.divergence_gradient == "both"

        def surrogates(dist):
            ratio = torch.exp(dist.log_prob(actions) - old_logp)
            l_r = scale * (ratio * adv_t[0]).mean()
            l_c = scale * (ratio * adv_t[1]).mean()
            l_d = scale * (ratio * adv_t[2]).mean()
            if direct:
                l_d = l_d + scale * dist.kl(base_dist).mean()
            return l_r, l_c, l_d

        l_r, l_c, l_d = surrogates(dist)
        g = flat_grad(l_r, params, retain_graph=True)
        c = flat_grad(l_c, params, retain_graph=True)
        a = flat_grad(l_d, params) if base_dist is not None else torch.zeros_like(g)
        base_values = torch.stack([l_r, l_c, l_d]).detach()
        stride = max(1, round(1 / cfg.fisher_subsample))
        obs_sub = obs[::stride]
        F = make_fisher_vector_product(lambda: self.policy.distribution(obs_sub), params, cfg.cg_damping)
        theta_k = parameters_to_vector(params).detach().clone()

        def evaluate(step: torch.Tensor) -> SurrogateChange:
            with torch.no_grad():
                vector_to_parameters(theta_k + step, params)
                new = self.policy.distribution(obs)
                ch = torch.stack(surrogates(new)) - base_values
                kl = old_dist.kl(new).mean()
                vector_to_parameters(theta_k, params)
            return SurrogateChange(float(ch[0]), float(ch[1]), float(ch[2]), float(kl))

        lin = Linearisation(g=g, a=a, b=ep.divergence - st["h_d"], c=c, d=ep.cost - cfg.h_c, F=F,
                            delta=cfg.delta, update=k, evaluate=evaluate)

        # --- the step ------------------------------------------------------------------------
        backtracks = 0
        try:
            step, info = self.algorithm(lin, cfg, st)
            case, nu_a, nu_c = info.case, info.nu_a, info.nu_c
            if cfg.algo == "cpo" or cfg.algo.endswith("-cpo"):
                nu_c = info.nu if math.isfinite(info.nu) else 0.0
            if cfg.line_search:
                step, backtracks = line_search(step, info, lin, cfg, st)
        except NotPositiveDefiniteError:
            step, case, nu_a, nu_c, backtracks = torch.zeros_like(g), "fisher-not-pd", 0.0, 0.0, -1
        if not torch.isfinite(step).all():
            raise RuntimeError(f"update {k + 1}: the {cfg.algo} step is not finite (this is a bug)")
        with torch.no_grad():
            vector_to_parameters(theta_k + step.to(theta_k.dtype), params)
            new_dist = self.policy.distribution(obs)
            kl = float(old_dist.kl(new_dist).mean())
            entropy = float(new_dist.entropy().mean())

        # --- critics -------------------------------------------------------------------------
        critic_loss = self.critic.fit(obs, targets, self.critic_opt, cfg.critic_epochs, cfg.critic_minibatch,
                                      batch_generator(cfg.seed, k, 2))

        # --- bookkeeping ---------------------------------------------------------------------
        h_d = st["h_d"]
        lam = st.get("lambda", float("nan")) if cfg.algo.startswith(("f-", "d-")) else float("nan")
        phase = st.get("phase", "")
        if cfg.algo == "space" and cfg.dynamic_hd:  # only SPACE has a divergence threshold
            st["h_d"] = next_h_d(h_d, ep.cost, st["j_c_prev"], ep.return_discounted, st["j_r_prev"], cfg.h_c,
                                 cfg.hd_scale)
        if cfg.algo == "pretrain" and phase == "imitate":
            target = st["baseline_return"]
            if ep.return_discounted >= target - cfg.pretrain_tolerance * max(abs(target), 1.0):
                st["phase"] = "reward"
        st["j_c_prev"], st["j_r_prev"] = ep.cost, ep.return_discounted
        st["env_steps"] += batch.size
        st["cumulative_cost"] += float(batch.costs.sum())
        st["update"] = k + 1
        return {
            "update": k + 1, "env_steps": st["env_steps"], "episodes": ep.episodes,
            "return_discounted": ep.return_discounted, "return": ep.ret, "cost": ep.cost,
            "divergence": ep.divergence if self.baselines else float("nan"),
            "h_d": h_d if cfg.algo == "space" else float("nan"),
            "cumulative_cost": st["cumulative_cost"], "kl": kl, "entropy": entropy, "nu_a": nu_a, "nu_c": nu_c,
            "step_case": case, "backtracks": backtracks, "baseline": base_index, "lambda": lam, "phase": phase,
            "critic_loss": critic_loss,
        }
