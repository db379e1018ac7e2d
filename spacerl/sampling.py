"""On-policy sampling: N environments stepped together, one batched policy call per step.

Every batch starts from a fresh reset of all copies with seeds derived from (run seed,
update index), so a batch depends only on the policy and those two numbers: that is what
makes a resumed run identical to an uninterrupted one. Episodes that end inside the batch
restart automatically (each from its own seed, see :mod:`spacerl.envs.vector`); those still
running at the end are cut (their last value is bootstrapped by GAE, and they are left out of
the episode statistics).

Observations are stored in their own dtype (pixels stay uint8), and the state an episode
ended in is kept only where one ended (and at the batch's last step), not for every step.

The policy calls of sampling are small (one batch of observations per step) and run on one
torch thread: several threads there cost more in synchronisation than they save, and on a
busy machine they wait for each other (measured: 24–40 ms instead of 0.6 ms per call on the
ant tasks with two threads on a loaded 2-core machine).
"""

from __future__ import annotations

import contextlib
import math
import time
from dataclasses import dataclass
from typing import TYPE_CHECKING, Callable, Sequence

import numpy as np
import torch

from spacerl.chunks import as_float_tensor
from spacerl.distributions import Categorical
from spacerl.envs.vector import VecEnv
from spacerl.policies import CategoricalMLPPolicy, GaussianMLPPolicy, Policy

if TYPE_CHECKING:
    from spacerl.baselines import Baseline


@dataclass
class Batch:
    """Time-major samples, arrays of shape (T, N, ...).

    ``final_obs[j]`` is the state reached by step ``final_index[j] = (t, i)``, for every step
    after which the next row is not that state: where an episode ended and at the last step
    of the batch (t = T − 1). Elsewhere the state reached is ``obs[t + 1, i]``.
    """

    obs: np.ndarray
    actions: np.ndarray
    rewards: np.ndarray
    costs: np.ndarray
    terminated: np.ndarray
    truncated: np.ndarray
    final_obs: np.ndarray
    final_index: np.ndarray
    seconds: float = 0.0

    @property
    def done(self) -> np.ndarray:
        return self.terminated | self.truncated

    @property
    def n_steps(self) -> int:
        return self.rewards.shape[0]

    @property
    def num_envs(self) -> int:
        return self.rewards.shape[1]

    @property
    def size(self) -> int:
        return self.rewards.size

    def flat(self, name: str) -> np.ndarray:
        """Field ``name`` with the time and environment axes merged (row t·N + i)."""
        a = getattr(self, name)
        return a.reshape(a.shape[0] * a.shape[1], *a.shape[2:])


def plan_sampling(batch_size: int, horizon: int | None, max_envs: int) -> tuple[int, int]:
    """(num_envs, steps per env) giving at least ``batch_size`` samples.

    With a known horizon the steps per environment are a multiple of it, so that (for tasks
    that never end early) every sampled episode is complete.
    """
    if horizon:
        episodes = math.ceil(batch_size / horizon)
        rounds = math.ceil(episodes / max_envs)
        return math.ceil(episodes / rounds), rounds * horizon
    num_envs = min(max_envs, batch_size)
    return num_envs, math.ceil(batch_size / num_envs)


def batch_seeds(seed: int, update: int, n: int) -> list[int]:
    """Reset seeds of the ``n`` environments for the batch of update ``update``."""
    return [int(s) for s in np.random.SeedSequence([seed, update, 0]).generate_state(n)]


def batch_generator(seed: int, update: int, stream: int) -> torch.Generator:
    """A torch generator for randomness number ``stream`` of update ``update`` (action noise, minibatches)."""
    state = np.random.SeedSequence([seed, update, stream]).generate_state(2, dtype=np.uint32)
    return torch.Generator().manual_seed(int(state[0]) << 32 | int(state[1]))


@contextlib.contextmanager
def torch_threads(n: int):
    """Run the block with ``n`` torch threads, then restore the previous number."""
    old = torch.get_num_threads()
    if old != n:
        torch.set_num_threads(n)
    try:
        yield
    finally:
        if old != n:
            torch.set_num_threads(old)


def run_rollout(env: VecEnv, act: Callable[[np.ndarray], np.ndarray], seeds: Sequence[int], n_steps: int) -> Batch:
    """Reset ``env`` with ``seeds`` and step it ``n_steps`` times with the actions ``act(obs)``.

    The one sampling loop of the library: the sampler runs it with a batched policy call, and
    inside each worker of a :class:`~spacerl.envs.subproc.SubprocVecEnv` (one policy call per
    copy, :func:`rollout_in_workers`) so that a batch costs one message per worker instead of one
    per step.
    """
    start = time.perf_counter()
    T, N = int(n_steps), env.num_envs
    obs = env.reset(seeds)
    obs_buf = np.empty((T, N, *obs.shape[1:]), dtype=obs.dtype)
    act_buf = None
    rewards, costs = np.empty((T, N)), np.empty((T, N))
    terminated, truncated = np.empty((T, N), dtype=bool), np.empty((T, N), dtype=bool)
    finals, final_index = [], []
    for t in range(T):
        obs_buf[t] = obs
        actions = act(obs)
        if act_buf is None:
            act_buf = np.empty((T, *actions.shape), dtype=actions.dtype)
        act_buf[t] = actions
        step = env.step(actions)
        rewards[t], costs[t] = step.reward, step.cost
        terminated[t], truncated[t] = step.terminated, step.truncated
        ended = np.flatnonzero(step.terminated | step.truncated) if t < T - 1 else np.arange(N)
        if ended.size:
            finals.append(np.asarray(step.final_obs[ended], dtype=obs_buf.dtype))
            final_index.append(np.column_stack([np.full(ended.size, t), ended]))
        obs = step.obs
    return Batch(obs_buf, act_buf, rewards, costs, terminated, truncated, np.concatenate(finals),
                 np.concatenate(final_index), seconds=time.perf_counter() - start)


def per_copy_actions(policy: Policy | Baseline, generators: Sequence[torch.Generator]) -> Callable[[np.ndarray], np.ndarray]:
    """Actions for each copy from its own policy call and noise generator (no batching across
    copies), so that the rows of a copy do not depend on which copies share a process.

    An MLP policy is evaluated in numpy, one copy per call (:func:`numpy_actions`' draws, equal
    to torch's to float32 rounding): torch's per-call overhead (≈ 80 µs) was a third of a
    worker's time on Gymnasium's Hopper.
    """
    draw = _numpy_draw(policy)
    if draw is not None:
        def fast(obs: np.ndarray) -> np.ndarray:
            return np.concatenate([draw(obs[i:i + 1], g) for i, g in enumerate(generators)])
        return fast

    def act(obs: np.ndarray) -> np.ndarray:
        with torch.no_grad():
            return np.concatenate([policy.distribution(as_float_tensor(obs[i:i + 1], torch.device("cpu"))).sample(g).numpy()
                                   for i, g in enumerate(generators)])
    return act


def copy_noise_seeds(generator: torch.Generator, n: int) -> list[int]:
    """Seeds of ``n`` per-copy noise generators, drawn from ``generator``."""
    return [int(s) for s in torch.randint(0, 2**62, (n,), generator=generator, dtype=torch.int64)]


def _rollout_in_worker(vec: VecEnv, heartbeat: Callable[[], None], policy_bytes: bytes, seeds, n_steps: int,
                       noise_seeds) -> tuple:
    """In a worker process: sample ``n_steps`` of its copies ``vec`` with the pickled policy (one
    call and one noise generator per copy), telling the parent now and then that it is alive."""
    import pickle

    torch.set_num_threads(1)
    policy = pickle.loads(policy_bytes)
    act = per_copy_actions(policy, [torch.Generator().manual_seed(int(s)) for s in noise_seeds])

    def act_and_beat(obs):
        heartbeat()
        return act(obs)

    b = run_rollout(vec, act_and_beat, seeds, n_steps)
    return b.obs, b.actions, b.rewards, b.costs, b.terminated, b.truncated, b.final_obs, b.final_index


def rollout_in_workers(env, policy, seeds: Sequence[int], n_steps: int, noise_seeds: Sequence[int]) -> Batch | None:
    """A whole batch sampled inside the worker processes of ``env`` (a
    :class:`~spacerl.envs.subproc.SubprocVecEnv`, :meth:`~spacerl.envs.subproc.SubprocVecEnv.call_in_workers`):
    copy ``i`` is reset with ``seeds[i]`` and acts with ``policy`` and its own noise generator
    seeded with ``noise_seeds[i]``, so its rows do not depend on the number of workers. Returns
    ``None`` when ``policy`` cannot be pickled. A worker that dies is restarted and its copies'
    rollout done again from the start. Afterwards the copies must be reset before ``step``.
    """
    import pickle

    if len(seeds) != env.num_envs or len(noise_seeds) != env.num_envs:
        raise ValueError(f"rollout() needs {env.num_envs} seeds and noise seeds")
    if isinstance(policy, torch.nn.Module) and any(p.device.type != "cpu" for p in policy.parameters()):
        import copy

        policy = copy.deepcopy(policy).to("cpu")
    try:
        blob = pickle.dumps(policy)  # once, for every worker
    except Exception:  # e.g. a heuristic baseline holding a lambda: sampled step by step instead
        return None
    blocks = env.blocks
    args = [(blob, [int(seeds[i]) for i in b], int(n_steps), [int(noise_seeds[i]) for i in b]) for b in blocks]
    parts = env.call_in_workers(_rollout_in_worker, args)
    fields = [np.concatenate([p[k] for p in parts], axis=1) for k in range(6)]
    finals = np.concatenate([p[6] for p in parts])
    index = np.concatenate([np.column_stack([p[7][:, 0], b[p[7][:, 1]]]) for p, b in zip(parts, blocks)])
    order = np.lexsort((index[:, 1], index[:, 0]))  # by step, then copy: as the serial loop orders them
    return Batch(*fields, final_obs=finals[order], final_index=index[order])


class Sampler:
    """Collects batches of ``num_envs × n_steps`` samples from a :class:`VecEnv`.

    Without ``in_workers`` the policy is called once per step for all copies, here. With it an
    environment whose copies live in worker processes (one that has ``call_in_workers``:
    :class:`~spacerl.envs.subproc.SubprocVecEnv`) samples the whole batch there, each copy with
    its own policy call and noise generator (seeded from ``generator``): one message per worker
    and batch instead of one per step, which is what slow environments with one copy per process
    (SUMO) need; the rows are not those of sampling here, and again do not depend on the number
    of workers.
    """

    def __init__(self, env: VecEnv, n_steps: int, in_workers: bool = False):
        self.env = env
        self.n_steps = int(n_steps)
        self.in_workers = bool(in_workers)

    def collect(self, policy: Policy | Baseline, seeds: list[int], generator: torch.Generator) -> Batch:
        env = self.env
        if self.in_workers and hasattr(env, "call_in_workers"):
            start = time.perf_counter()
            batch = rollout_in_workers(env, policy, seeds, self.n_steps, copy_noise_seeds(generator, env.num_envs))
            if batch is not None:  # None: the policy cannot be sent to the workers (not picklable)
                batch.seconds = time.perf_counter() - start
                return batch
        device = next(policy.parameters()).device if isinstance(policy, torch.nn.Module) else torch.device("cpu")
        with torch.no_grad(), torch_threads(1):
            act = numpy_actions(policy, generator) if device.type == "cpu" and env.num_envs <= NUMPY_MAX_ROWS else None
            if act is None:
                def act(obs: np.ndarray) -> np.ndarray:
                    # sampled on the CPU from the run's generator, whatever the policy's device
                    return policy.distribution(as_float_tensor(obs, device)).to("cpu").sample(generator).numpy()

            return run_rollout(env, act, seeds, self.n_steps)


#: the most copies whose policy calls go through numpy (:func:`numpy_actions`): above it, numpy's
#: BLAS (OpenBLAS) takes several threads for a matrix product, and on a busy machine they wait for
#: each other (measured: 11 ms instead of 0.09 ms for PointGather's 667 × 29 × 64 at a load of 5),
#: while torch's per-call overhead, which the numpy path saves, no longer matters
NUMPY_MAX_ROWS = 64


def numpy_actions(policy, generator: torch.Generator) -> Callable[[np.ndarray], np.ndarray] | None:
    """The sampler's actions of an MLP policy with its forward pass in numpy (``None`` for others).

    The same draws as ``policy.distribution(obs).sample(generator)`` — the noise still comes from
    ``generator``, in the same order and shape — on a mean (or logits) computed by
    :func:`~spacerl.policies.numpy_mlp`, which equals torch's to float32 rounding: at the small
    batches of the ant tasks (20 copies) torch's per-call overhead was most of the policy's time.
    """
    draw = _numpy_draw(policy)
    return None if draw is None else (lambda obs: draw(obs, generator))


def _numpy_draw(policy) -> Callable[[np.ndarray, torch.Generator], np.ndarray] | None:
    """``draw(obs, generator)``: :func:`numpy_actions`' draw on one snapshot of the policy's
    weights, with the generator given per call (``None`` for policies other than MLPs)."""
    if isinstance(policy, GaussianMLPPolicy) and all(p.device.type == "cpu" for p in policy.parameters()):
        mean_fn = policy.numpy_head()
        std = torch.exp(policy.log_std.detach().to("cpu", torch.float32)).numpy()

        def gaussian(obs: np.ndarray, generator: torch.Generator) -> np.ndarray:
            mean = mean_fn(obs)
            noise = torch.randn(mean.shape, generator=generator, dtype=torch.float32).numpy()
            return mean + std * noise

        return gaussian
    if isinstance(policy, CategoricalMLPPolicy) and all(p.device.type == "cpu" for p in policy.parameters()):
        logits_fn = policy.numpy_head()

        def categorical(obs: np.ndarray, generator: torch.Generator) -> np.ndarray:
            return Categorical(torch.from_numpy(logits_fn(obs))).sample(generator).numpy()

        return categorical
    return None
