"""The training loop: collect a batch with π^k, then turn it into π^{k+1} (SB3's on-policy template).

One update k (:meth:`Trainer.update`):

1. **collect** — ``batch_size`` samples from fresh resets seeded by (seed, k); episode j of
   copy i is seeded from (the copy's seed, j);
2. **evaluate** (:meth:`Trainer.evaluate`) — D(s) = KL(π^k ‖ π_B) for each baseline (the
   nearest is used), values of the three critics, GAE-λ advantages with each stream's (γ, λ)
   (bootstrapping the batch's cut episodes, and time-limit truncations of the discounted
   reward; see :func:`~spacerl.advantages.terminal_flags`), and J_R, J_C, J_D and the mean
   episode length from the episodes that start early enough to complete whatever their length
   (an unbiased sample, :func:`~spacerl.advantages.episode_sums`);
3. **linearise** (:meth:`Trainer.linearise`) — g, a, c (gradients of the importance-sampled
   surrogates, in per-episode units: per-sample means × the mean episode length),
   b = J_D − h_D^k, d = J_C − h_C, F (damped Fisher on a subsample);
4. **step** (:meth:`Trainer.take_step`) — the algorithm's rule (:mod:`spacerl.algorithms`),
   and its line search where it has one;
5. **bookkeeping** — fit the critics, the algorithm's after-update hook (h_D^{k+1} by
   Lemma 4.1's rule, the pre-training switch), log a row, checkpoint.

Every pass over the batch runs in chunks (:mod:`spacerl.chunks`), so image batches fit in
memory. Everything random in update k is drawn from generators seeded by (seed, k), and the
checkpoint written after each update holds all that the next update needs, so a run resumed
after a crash produces exactly the rows an uninterrupted run would.
"""

from __future__ import annotations

import os
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np
import torch
from torch.nn.utils import parameters_to_vector, vector_to_parameters

from spacerl.advantages import episode_sums, gae, terminal_flags
from spacerl.algorithms import (
    OPTIONAL_COLUMNS,
    Algorithm,
    EpisodeStats,
    Linearisation,
    SurrogateChange,
    get_algorithm,
    line_search,
)
from spacerl.baselines import BaselineSet
from spacerl.checkpoint import load_checkpoint, save_checkpoint
from spacerl.chunks import as_float_tensor, chunk_slices, default_chunk
from spacerl.config import TrainConfig
from spacerl.critics import build_critic, numpy_values
from spacerl.distributions import Distribution
from spacerl.errors import SpaceRLError
from spacerl.fisher import flat_grad, make_fisher_vector_product, make_gaussian_fisher_vector_product, supports_jvp_fisher
from spacerl.heap import keep_freed_memory
from spacerl.logger import RunLogger
from spacerl.policies import Policy, policy_for_spaces
from spacerl.rundir import CHECKPOINT, POLICY_FILE  # the run directory's names, re-exported
from spacerl.sampling import Batch, Sampler, batch_generator, batch_seeds, plan_sampling
from spacerl.state import RunState
from spacerl.tasks import get_task
from spacerl.updates import NotPositiveDefiniteError, StepInfo

#: Columns of progress.csv, in order: every algorithm's, with those that only some algorithms
#: fill (h_d, lambda, phase: :data:`~spacerl.algorithms.OPTIONAL_COLUMNS`) at their places.
COLUMNS = [
    "update", "env_steps", "episodes", "episode_length", "return_discounted", "return", "cost", "divergence", "h_d",
    "cumulative_cost", "kl", "entropy", "nu_a", "nu_c", "step_case", "backtracks", "baseline", "lambda",
    "phase", "critic_loss", "sample_seconds", "train_seconds", "update_seconds",
]
TIMING_COLUMNS = ("sample_seconds", "train_seconds", "update_seconds")


def progress_columns(algorithm: Algorithm) -> list[str]:
    """progress.csv's columns for ``algorithm``: :data:`COLUMNS`, and before the timings any
    column it declares (:attr:`~spacerl.algorithms.Algorithm.columns`) that they lack."""
    extra = [c for c in algorithm.columns if c not in COLUMNS]
    return COLUMNS[:-len(TIMING_COLUMNS)] + extra + list(TIMING_COLUMNS)


__all__ = ["Trainer", "Evaluation", "EpisodeStats", "COLUMNS", "TIMING_COLUMNS", "CHECKPOINT", "POLICY_FILE",
           "progress_columns"]


#: Environment variables that set torch's (OpenMP's, MKL's) thread count; when one is set, the
#: default thread policy leaves torch's count as it is.
THREAD_ENV_VARS = ("OMP_NUM_THREADS", "MKL_NUM_THREADS")


def usable_cores() -> int:
    """The CPUs this process may run on."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except (AttributeError, OSError):
        return max(1, os.cpu_count() or 1)


def _busy_jiffies(cpus) -> int | None:
    """Time spent running processes (user + nice + system, in clock ticks) on ``cpus``, from
    /proc/stat; ``None`` where there is no /proc/stat. (Interrupt time is left out: it belongs
    to no job that a thread of ours would compete with.)"""
    try:
        with open("/proc/stat") as f:
            lines = f.read().splitlines()
    except OSError:
        return None
    total = 0
    for line in lines:
        name, *vals = line.split()
        if name.startswith("cpu") and name[3:].isdigit() and int(name[3:]) in cpus:
            v = [int(x) for x in vals[:8]] + [0] * 8
            total += v[0] + v[1] + v[2]
    return total


class ThreadPolicy:
    """How many torch threads a run's updates use (sampling always uses one).

    * ``requested`` (the ``torch_threads`` setting, ``--set torch_threads=N``): that many;
    * else, when ``OMP_NUM_THREADS`` or ``MKL_NUM_THREADS`` is set: torch's own count (which
      follows them);
    * else (the default) a measured rule, decided once per run: the cores the rest of the
      machine leaves free while the run starts (from the policy's creation to the end of the
      first update's sampling, at least :attr:`MIN_WINDOW` seconds), at least 1:
      ``floor(cores − load + 0.2)`` threads, where ``load`` is the busy CPU time of the machine
      (/proc/stat) less this process's own, per second. A run alone on an idle machine so uses
      every core (as torch's default does), two runs started together on a 2-core machine one
      each: torch's OpenMP threads on busy cores wait for each other and make an update many
      times slower (docs/benchmarks.md, "Thread policy").

    The count is kept for the whole run and recorded in its checkpoint (a resumed run uses it
    again, :meth:`fix`), because large torch reductions give different last bits with
    different thread counts: with one count a run is reproducible, resumed or not.
    Where /proc/stat cannot be read the default is one thread.
    """

    #: shortest window (seconds) the load is measured on
    MIN_WINDOW = 0.3
    #: margin of the rule: all cores only when the others use less than 0.2 of one
    MARGIN = 0.2

    def __init__(self, requested: int | None = None):
        self.cores = usable_cores()
        self.decided = True
        self.last_load: float | None = None  # the others' load (cores) that decided the count
        #: the count was asked for (the setting, or OMP_NUM_THREADS / MKL_NUM_THREADS), not decided here
        self.explicit = bool(requested) or any(os.environ.get(v, "").strip() for v in THREAD_ENV_VARS)
        if requested:
            self.threads = int(requested)
        elif self.explicit:
            self.threads = torch.get_num_threads()
        else:
            self.threads = 1
            try:
                self._cpus = os.sched_getaffinity(0)
            except (AttributeError, OSError):
                self._cpus = set(range(self.cores))
            busy = _busy_jiffies(self._cpus) if self.cores > 1 else None
            if busy is not None:
                self.decided = False
                self._ticks = os.sysconf("SC_CLK_TCK") if hasattr(os, "sysconf") else 100
                self._window = (time.perf_counter(), time.process_time(), busy)
        self._before = torch.get_num_threads()

    def fix(self, threads: int) -> None:
        """Use ``threads`` from now on (a resumed run's recorded count)."""
        self.threads, self.decided = int(threads), True

    def restore(self) -> None:
        """Give torch back the thread count it had before (the run ended)."""
        if torch.get_num_threads() != self._before:
            torch.set_num_threads(self._before)

    def begin(self) -> int:
        """An update's training phase starts: decide the count if not yet done, and use it."""
        if not self.decided:
            wall0, cpu0, busy0 = self._window
            wait = self.MIN_WINDOW - (time.perf_counter() - wall0)
            if wait > 0:
                time.sleep(wait)
            busy = _busy_jiffies(self._cpus)
            wall = time.perf_counter() - wall0
            if busy is not None and wall > 0:
                own = time.process_time() - cpu0
                self.last_load = load = max(0.0, ((busy - busy0) / self._ticks - own) / wall)
                self.threads = max(1, min(self.cores, int(self.cores - load + self.MARGIN)))
            self.decided = True
        if torch.get_num_threads() != self.threads:
            torch.set_num_threads(self.threads)
        return self.threads


@dataclass
class Evaluation:
    """What step 2 of an update knows about π^k on its batch (flat arrays, row t·N + i)."""

    stats: EpisodeStats
    old_dist: Distribution  # π^k(·|s), detached
    old_logp: torch.Tensor  # log π^k(a|s)
    divergence: np.ndarray  # D(s_t) to the nearest baseline, (T, N)
    base_index: int  # the nearest baseline (−1: none)
    base_dist: Distribution | None  # π_B(·|s) of the nearest baseline
    advantages: torch.Tensor  # (3, T·N): reward, cost, divergence, mean-subtracted
    targets: torch.Tensor  # (3, T·N): critic targets (advantage + value)


class Trainer:
    """Runs one training run in ``run_dir`` (see the module docstring)."""

    def __init__(self, config: TrainConfig, env_source, baselines: BaselineSet, run_dir: str | Path,
                 max_envs: int | None = None):
        self.cfg = cfg = config
        self.run_dir = Path(run_dir)
        self.threads = ThreadPolicy(cfg.torch_threads)
        keep_freed_memory()  # large tensors reuse freed memory instead of faulting in fresh pages (spacerl.heap)
        self.device = torch.device(cfg.device)
        if self.device.type == "cuda" and not torch.cuda.is_available():
            raise SpaceRLError(f"device {cfg.device!r} asked for, but torch sees no CUDA device; use --set device=cpu")
        self.task = task = get_task(env_source)
        self.horizon = task.resolve_horizon()
        num_envs, n_steps = plan_sampling(cfg.batch_size, self.horizon, cfg.num_envs or max_envs or task.max_envs)
        self.env = task.make_vec(num_envs, workers=cfg.env_workers, **(cfg.env_kwargs or {}))
        # auto: in the workers wherever there are worker processes (measured faster, docs/benchmarks.md)
        self.sampler = Sampler(self.env, n_steps, in_workers=cfg.sampling != "parent")

        obs_space, act_space = self.env.observation_space, self.env.action_space
        self.baselines = baselines = baselines.with_log_std(cfg.baseline_log_std)
        baselines.check_spaces(obs_space, act_space)
        self.chunk = cfg.chunk_size or default_chunk(tuple(obs_space.shape))

        torch.manual_seed(cfg.seed)
        try:
            self.policy: Policy = policy_for_spaces(obs_space, act_space, cfg.policy_hidden, "tanh", cfg.init_log_std,
                                                    network=cfg.network)
        except ValueError as exc:
            raise SpaceRLError(str(exc)) from None
        obs_dim = int(np.prod(obs_space.shape))
        cnn = self.policy.spec["kind"].endswith("_cnn")
        self.critic = build_critic(cfg.critic, obs_dim, cfg.policy_hidden, "tanh", n_heads=3,
                                   obs_shape=tuple(obs_space.shape) if cnn else None,
                                   standardise_targets=cfg.critic_standardise)
        self.policy.to(self.device)
        self.critic.to(self.device)
        self.critic_opt = torch.optim.Adam(self.critic.parameters(), lr=cfg.critic_lr) if cfg.critic == "mlp" else None
        self.algorithm = get_algorithm(cfg.algo)
        self.algorithm.check(cfg)
        self.state = RunState(h_d=float(cfg.hd0))
        self.algorithm.init_state(self.state)
        self.columns = progress_columns(self.algorithm)
        self.logger = RunLogger(self.run_dir, self.columns)

    # ------------------------------------------------------------------------------------
    def resume(self) -> None:
        """Restore the last checkpoint of ``run_dir`` and drop log rows written after it."""
        path = self.run_dir / CHECKPOINT
        if not path.exists():
            return
        self.state = RunState.from_dict(load_checkpoint(path, self.policy, self.critic, self.critic_opt), path)
        recorded = self.state.torch_threads
        if recorded is not None and not self.threads.explicit:
            self.threads.fix(recorded)  # the count the run was trained with: the same rows
        elif recorded is not None and recorded != self.threads.threads:
            change = [self.state.update + 1, recorded, self.threads.threads]
            self.state.thread_changes = [*(self.state.thread_changes or []), change]  # in the next checkpoint
            # an explicit request (the setting, OMP_NUM_THREADS) beats the record; said, because from
            # here on the run's last bits differ from those of a run that kept one count throughout
            print(f"spacerl: {self.run_dir.name}: torch threads {self.threads.threads} from update "
                  f"{self.state.update + 1} (it was trained with {recorded}); large reductions' last bits, "
                  f"and so the run's later numbers, differ from an uninterrupted run's", file=sys.stderr)
        self.logger.restore(self.state.update)

    def save(self) -> None:
        save_checkpoint(self.run_dir / CHECKPOINT, self.policy, self.critic, self.critic_opt,
                        self.cfg.to_dict(), self.state.to_dict())

    def close(self) -> None:
        self.logger.close()
        self.env.close()
        self.threads.restore()

    # ------------------------------------------------------------------------------------
    def learn(self, total_updates: int, progress: bool = True, on_update: Callable[[dict], None] | None = None):
        """Run updates until ``total_updates`` have been done; returns the rows of this call."""
        from tqdm import tqdm

        rows = []
        if self.state.update >= total_updates:  # nothing to do: no bar, no sampling
            return rows
        if self.algorithm.needs_baseline_return and self.state.baseline_return is None:
            self.state.baseline_return = self._baseline_return()
        bar = tqdm(total=total_updates, initial=self.state.update, disable=not progress, unit="update",
                   dynamic_ncols=True)
        try:
            while self.state.update < total_updates:
                row = self.update()
                rows.append(row)
                self.logger.log(row)
                if self.state.update % self.cfg.checkpoint_every == 0 or self.state.update == total_updates:
                    self.save()
                bar.set_postfix(J_R=f"{row['return_discounted']:.3g}", J_C=f"{row['cost']:.3g}",
                                J_D=f"{row['divergence']:.3g}", refresh=False)
                bar.update(1)
                bar.refresh()  # every update drawn with its own values (update() skips draws within mininterval)
                if on_update is not None:
                    on_update(row)
        finally:
            bar.close()
        return rows

    def _baseline_return(self) -> float:
        """J_R of the (first) baseline, measured on one batch (for the pre-training switch)."""
        batch = self.sampler.collect(self.baselines.baselines[0], batch_seeds(self.cfg.seed, 2**31 - 1, self.env.num_envs),
                                     batch_generator(self.cfg.seed, 2**31 - 1, 1))
        disc, _ = episode_sums(batch.rewards, batch.done, self.cfg.gamma, self._max_start(batch))
        return float(disc.mean()) if len(disc) else 0.0

    # ------------------------------------------------------------------------------------
    def collect(self, k: int) -> Batch:
        """Step 1: the batch of update ``k``, sampled with π^k."""
        return self.sampler.collect(self.policy, batch_seeds(self.cfg.seed, k, self.env.num_envs),
                                    batch_generator(self.cfg.seed, k, 1))

    def update(self) -> dict:
        """One update k → k+1; returns its progress row."""
        k = self.state.update
        batch = self.collect(k)
        self.state.torch_threads = self.threads.begin()  # recorded: a resumed run uses the same
        t0 = time.perf_counter()
        ev = self.evaluate(batch)
        lin = self.linearise(batch, ev, k)
        step, info, backtracks = self.take_step(lin)
        kl, entropy = self._apply(step, batch, ev)
        critic_loss = self.critic.fit(batch.flat("obs"), ev.targets, self.critic_opt, self.cfg.critic_epochs,
                                      self.cfg.critic_minibatch, batch_generator(self.cfg.seed, k, 2))
        row = self._bookkeeping(batch, ev, info, backtracks, kl, entropy, critic_loss)
        train_seconds = time.perf_counter() - t0
        row.update(sample_seconds=batch.seconds, train_seconds=train_seconds,
                   update_seconds=batch.seconds + train_seconds)
        return row

    # --- passes over the batch, in chunks ----------------------------------------------------
    def _slices(self, n: int) -> list[slice]:
        return chunk_slices(n, self.chunk)

    def _obs(self, batch: Batch, sl: slice) -> torch.Tensor:
        return as_float_tensor(batch.flat("obs")[sl], self.device)

    def _actions(self, batch: Batch) -> torch.Tensor:
        return torch.as_tensor(batch.flat("actions"), device=self.device)

    def _policy_dist(self, batch: Batch) -> Distribution:
        """π(·|s) of the whole batch at the current parameters, detached."""
        with torch.no_grad():
            return Distribution.cat([self.policy.distribution(self._obs(batch, sl)) for sl in self._slices(batch.size)])

    # --- step 2 ------------------------------------------------------------------------------
    def _max_start(self, batch: Batch) -> int | None:
        """Episodes that start at t ≤ T − horizon complete whatever their length (None: unknown horizon)."""
        if not self.horizon or batch.n_steps < self.horizon:
            return None
        return batch.n_steps - self.horizon

    def _d(self, dist: Distribution, base: Distribution) -> torch.Tensor:
        """D(s) per state: KL(π ‖ π_B) (docs/specification.md §1), or with ``divergence=mean_kl`` that of the means only."""
        return dist.mean_kl(base) if self.cfg.divergence == "mean_kl" else dist.kl(base)

    def _divergence(self, batch: Batch, old_dist: Distribution):
        """D(s_t) to the nearest baseline (by J_D), the baseline's index and its distributions."""
        if not self.baselines:
            return np.zeros(batch.rewards.shape), -1, None
        slices = self._slices(batch.size)
        with torch.no_grad():
            per_chunk = [self.baselines.distributions(self._obs(batch, sl)) for sl in slices]
            base_dists = [Distribution.cat([chunk[b].to(self.device) for chunk in per_chunk])
                          for b in range(len(self.baselines))]
            per_base = [self._d(old_dist, bd).double().cpu().numpy().reshape(batch.rewards.shape) for bd in base_dists]
        max_start = self._max_start(batch)
        j_d = [episode_sums(d, batch.done, 1.0, max_start)[0].mean() if batch.done.any() else d.sum(0).mean()
               for d in per_base]
        i = int(np.argmin(j_d))
        return per_base[i], i, base_dists[i]

    def _values(self, batch: Batch) -> tuple[np.ndarray, np.ndarray]:
        """Critic values V(s_t) and V(s_{t+1}), shape (3, T, N); V(s_{t+1}) is V(s_{t+1}) of the next
        row except where the episode ended or the batch ends, where the final state is evaluated."""
        shape = batch.rewards.shape
        values = numpy_values(self.critic, batch.flat("obs"), self.chunk).reshape(3, *shape)
        next_values = np.empty_like(values)
        next_values[:, :-1] = values[:, 1:]
        t_idx, e_idx = batch.final_index[:, 0], batch.final_index[:, 1]
        next_values[:, t_idx, e_idx] = numpy_values(self.critic, batch.final_obs, self.chunk)
        return values, next_values

    def _stats(self, batch: Batch, div: np.ndarray) -> EpisodeStats:
        done = batch.done
        max_start = self._max_start(batch)
        disc, lengths = episode_sums(batch.rewards, done, self.cfg.gamma, max_start)
        if not len(disc):
            raise SpaceRLError(
                f"no episode finished within the batch of {batch.n_steps} steps per environment: "
                "increase --batch-size or lower the number of environments")
        ret, _ = episode_sums(batch.rewards, done, 1.0, max_start)
        cost, _ = episode_sums(batch.costs, done, 1.0, max_start)
        dsum, _ = episode_sums(div, done, 1.0, max_start)
        return EpisodeStats(float(disc.mean()), float(ret.mean()), float(cost.mean()), float(dsum.mean()),
                            int(len(disc)), float(lengths.mean()))

    def evaluate(self, batch: Batch) -> Evaluation:
        """Step 2: π^k, the divergence, the statistics and the advantages of ``batch``."""
        cfg = self.cfg
        old_dist = self._policy_dist(batch)
        with torch.no_grad():
            old_logp = old_dist.log_prob(self._actions(batch))
        div, base_index, base_dist = self._divergence(batch, old_dist)
        stats = self._stats(batch, div)
        values, next_values = self._values(batch)
        streams = ((batch.rewards, cfg.gamma, cfg.lam_r), (batch.costs, cfg.gamma_c, cfg.lam_c),
                   (div, cfg.gamma_d, cfg.lam_d))
        advs = np.stack([gae(r, values[i], next_values[i], terminal_flags(batch.terminated, batch.truncated, g),
                             batch.done, g, lam) for i, (r, g, lam) in enumerate(streams)])
        targets = torch.as_tensor((advs + values).reshape(3, -1), dtype=torch.float32, device=self.device)
        adv = torch.as_tensor(advs.reshape(3, -1), dtype=torch.float32, device=self.device)
        adv = adv - adv.mean(1, keepdim=True)  # baseline subtraction; the scale is kept (units matter)
        return Evaluation(stats, old_dist, old_logp, div, base_index, base_dist, adv, targets)

    # --- step 3 ------------------------------------------------------------------------------
    def _surrogates(self, dist: Distribution, actions: torch.Tensor, ev: Evaluation, sl: slice, weight: float):
        """Sums over the chunk ``sl`` of the reward, cost and divergence surrogates, × ``weight``."""
        ratio = torch.exp(dist.log_prob(actions[sl]) - ev.old_logp[sl])
        l_r = weight * (ratio * ev.advantages[0, sl]).sum()
        l_c = weight * (ratio * ev.advantages[1, sl]).sum()
        mode = self.cfg.divergence_gradient
        l_d = weight * (ratio * ev.advantages[2, sl]).sum() if mode != "direct" else l_r.new_zeros(())
        if ev.base_dist is not None and mode in ("both", "direct"):  # the direct ∇KL term of a
            l_d = l_d + weight * self._d(dist, ev.base_dist[sl]).sum()
        return l_r, l_c, l_d

    def linearise(self, batch: Batch, ev: Evaluation, k: int) -> Linearisation:
        """Step 3: g, a, c, b, d and F at θ^k (docs/specification.md §2), in per-episode units."""
        cfg, st = self.cfg, self.state
        params = list(self.policy.parameters())
        actions = self._actions(batch)
        n = batch.size
        scale = ev.stats.mean_length  # per-sample means → per-episode sums
        weight = scale / n
        g = torch.zeros(sum(p.numel() for p in params), device=self.device)
        a, c = torch.zeros_like(g), torch.zeros_like(g)
        base = torch.zeros(3, dtype=torch.float64)
        for sl in self._slices(n):
            l_r, l_c, l_d = self._surrogates(self.policy.distribution(self._obs(batch, sl)), actions, ev, sl, weight)
            g += flat_grad(l_r, params, retain_graph=True)
            c += flat_grad(l_c, params, retain_graph=ev.base_dist is not None)
            if ev.base_dist is not None:
                a += flat_grad(l_d, params)
            base += torch.stack([l_r, l_c, l_d]).detach().double().cpu()

        stride = max(1, round(1 / cfg.fisher_subsample))
        sub = np.arange(0, n, stride)
        fisher_chunks = [sub[sl] for sl in self._slices(len(sub))]
        flat_obs = batch.flat("obs")
        if supports_jvp_fisher(self.policy):  # Jᵀ Σ⁻¹ J v: the same F, 2–3× cheaper than the double backward
            F = make_gaussian_fisher_vector_product(
                self.policy, [lambda rows=rows: as_float_tensor(flat_obs[rows], self.device) for rows in fisher_chunks],
                cfg.cg_damping)
        else:
            F = make_fisher_vector_product(
                [lambda rows=rows: self.policy.distribution(as_float_tensor(flat_obs[rows], self.device))
                 for rows in fisher_chunks], params, cfg.cg_damping)
        theta_k = parameters_to_vector(params).detach().clone()

        def surrogate_change(step: torch.Tensor) -> SurrogateChange:
            """Surrogate changes and mean KL(π^k ‖ π) of θ^k + step, over the whole batch."""
            with torch.no_grad():
                vector_to_parameters(theta_k + step, params)
                total = torch.zeros(3, dtype=torch.float64)
                kl = 0.0
                for sl in self._slices(n):
                    new = self.policy.distribution(self._obs(batch, sl))
                    total += torch.stack(self._surrogates(new, actions, ev, sl, weight)).double().cpu()
                    kl += float(ev.old_dist[sl].kl(new).sum())
                vector_to_parameters(theta_k, params)
            ch = total - base
            return SurrogateChange(float(ch[0]), float(ch[1]), float(ch[2]), kl / n)

        return Linearisation(g=g, a=a, b=ev.stats.divergence - st.h_d, c=c, d=ev.stats.cost - cfg.h_c, F=F,
                             delta=cfg.delta, update=k, surrogate_change=surrogate_change)

    # --- step 4 ------------------------------------------------------------------------------
    def take_step(self, lin: Linearisation) -> tuple[torch.Tensor, StepInfo, int]:
        """Step 4: the algorithm's step (and line search); a non-PD Fisher gives no step."""
        cfg, st, algo = self.cfg, self.state, self.algorithm
        backtracks = 0
        try:
            step, info = algo.step(lin, cfg, st)
            if cfg.line_search:
                step, backtracks = line_search(step, info, lin, algo, cfg, st)
        except NotPositiveDefiniteError:
            step, info, backtracks = torch.zeros_like(lin.g), StepInfo(rule=algo.name, case="fisher-not-pd"), -1
        if not torch.isfinite(step).all():
            raise RuntimeError(f"update {lin.update + 1}: the {algo.name} step is not finite (this is a bug)")
        return step, info, backtracks

    def _apply(self, step: torch.Tensor, batch: Batch, ev: Evaluation) -> tuple[float, float]:
        """θ^{k+1} = θ^k + step; returns the mean KL(π^k ‖ π^{k+1}) and π^{k+1}'s mean entropy."""
        params = list(self.policy.parameters())
        with torch.no_grad():
            vector_to_parameters(parameters_to_vector(params) + step.to(params[0].dtype), params)
            kl = entropy = 0.0
            for sl in self._slices(batch.size):
                new = self.policy.distribution(self._obs(batch, sl))
                kl += float(ev.old_dist[sl].kl(new).sum())
                entropy += float(new.entropy().sum())
        return kl / batch.size, entropy / batch.size

    # --- step 5 ------------------------------------------------------------------------------
    def _bookkeeping(self, batch: Batch, ev: Evaluation, info: StepInfo, backtracks: int, kl: float,
                     entropy: float, critic_loss: float) -> dict:
        cfg, st, algo, ep = self.cfg, self.state, self.algorithm, ev.stats
        k = st.update
        declared = algo.progress(st, info)  # update k's h_D, λ, phase: before the algorithm moves on
        algo.after_update(ep, cfg, st)
        st.j_c_prev, st.j_r_prev = ep.cost, ep.return_discounted
        st.env_steps += batch.size
        st.cumulative_cost += float(batch.costs.sum())
        st.update = k + 1
        values = {
            **OPTIONAL_COLUMNS, "update": k + 1, "env_steps": st.env_steps, "episodes": ep.episodes,
            "episode_length": ep.mean_length, "return_discounted": ep.return_discounted, "return": ep.ret, "cost": ep.cost,
            "divergence": ep.divergence if self.baselines else float("nan"),
            "cumulative_cost": st.cumulative_cost, "kl": kl, "entropy": entropy,
            "nu_a": info.nu_a, "nu_c": info.nu_c, "step_case": info.case, "backtracks": backtracks,
            "baseline": ev.base_index, "critic_loss": critic_loss, **declared,
        }
        if info.case == "fisher-not-pd":
            values["nu_a"] = values["nu_c"] = 0.0
        return {c: values[c] for c in self.columns if c in values}
