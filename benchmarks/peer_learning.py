"""Learning parity of spacerl's TRPO with sb3-contrib's TRPO on MuJoCo locomotion (issue 30).

One call of ``run`` is one run (one library, one task, one seed), so that a shared machine's
job slots (``cpuslot``) can interleave other work between runs::

    cpuslot python benchmarks/peer_learning.py run --lib spacerl --task Hopper-v5 --seed 0
    cpuslot python benchmarks/peer_learning.py run --lib sb3 --task Hopper-v5 --seed 0
    python benchmarks/peer_learning.py todo      # the run commands of the grid not yet finished
    python benchmarks/peer_learning.py report    # figure, table (markdown) and summary JSON

Both libraries see the same environment: ``gym.make(task)`` in a wrapper that adds
``info["cost"] = 0`` (spacerl trains on any environment reporting a cost) and records every
completed episode's return against the number of environment steps taken so far. The curve
of a run is that list of training episodes (sampled actions, as each library trains). Each run
is written to ``results/peer/runs/TASK/LIB[-VARIANT]/sSEED.json`` atomically after every chunk
of updates (with its wall time and the load average at the chunk's start) and resumes from its
last chunk: spacerl from its own checkpoint, sb3-contrib from a saved model (its random
streams are not restored, so a resumed sb3 run is not the run an uninterrupted one would be).
Checkpoints live in ``runs/peer/`` (not committed); a fresh clone reruns unfinished runs from
the start.

Settings are the same wherever both libraries have one (:data:`SHARED`, :func:`spacerl_settings`,
:func:`sb3_settings`); docs/benchmarks.md lists them side by side with what each does by default.
sb3-contrib is a benchmark dependency only (``pip install -e ".[bench]"``).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import shlex
import sys
import time
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("MKL_NUM_THREADS", "1")

import gymnasium as gym  # noqa: E402
import numpy as np  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "results" / "peer"
STATE = ROOT / "runs" / "peer"

#: the grid of issue 30: task -> environment steps per run
BUDGET = {"Hopper-v5": 300_000, "HalfCheetah-v5": 300_000, "Ant-v5": 1_000_000}
SEEDS = (0, 1, 2)
LIBS = ("spacerl", "sb3")

#: settings both libraries have, at the values of the comparison (sb3-contrib's defaults)
SHARED = dict(n_steps=2048, gamma=0.99, gae_lambda=0.95, target_kl=0.01, cg_iters=15, cg_damping=0.1,
              backtrack_ratio=0.8, max_backtracks=10, critic_lr=1e-3, critic_epochs=10, critic_minibatch=128,
              hidden=[64, 64], log_std_init=0.0, fisher_subsample=1.0)


def spacerl_settings(extra: dict | None = None) -> dict:
    """TrainConfig fields of the spacerl runs: :data:`SHARED` in spacerl's names (plus ``extra``)."""
    s = SHARED
    out = dict(batch_size=s["n_steps"], num_envs=1, gamma=s["gamma"], lam_r=s["gae_lambda"], delta=s["target_kl"],
               cg_iters=s["cg_iters"], cg_damping=s["cg_damping"], backtrack_ratio=s["backtrack_ratio"],
               max_backtracks=s["max_backtracks"], critic_lr=s["critic_lr"], critic_epochs=s["critic_epochs"],
               critic_minibatch=s["critic_minibatch"], policy_hidden=list(s["hidden"]), init_log_std=s["log_std_init"],
               fisher_subsample=s["fisher_subsample"], torch_threads=1)
    out.update(extra or {})
    return out


def sb3_settings() -> dict:
    """Keyword arguments of ``sb3_contrib.TRPO`` (all equal to its defaults, written out)."""
    s = SHARED
    return dict(n_steps=s["n_steps"], batch_size=s["critic_minibatch"], gamma=s["gamma"], gae_lambda=s["gae_lambda"],
                target_kl=s["target_kl"], cg_max_steps=s["cg_iters"], cg_damping=s["cg_damping"],
                line_search_shrinking_factor=s["backtrack_ratio"], line_search_max_iter=s["max_backtracks"],
                learning_rate=s["critic_lr"], n_critic_updates=s["critic_epochs"], sub_sampling_factor=1,
                normalize_advantage=True,
                policy_kwargs=dict(net_arch=dict(pi=list(s["hidden"]), vf=list(s["hidden"])),
                                   log_std_init=s["log_std_init"]))


class EpisodeRecorder(gym.Wrapper):
    """Adds ``info["cost"] = 0`` and records (steps so far, return, length) of each completed episode.

    ``hide_horizon``: report no ``spec``, so that spacerl does not size its batches to whole
    horizons (it would take 3 × 1,000 steps for a batch of 2,048) but takes exactly
    ``batch_size`` steps from one environment per update, as sb3-contrib's ``n_steps`` does.
    An episode cut by a reset before it ends (spacerl resets at the start of every batch) is
    not recorded.
    """

    def __init__(self, env: gym.Env, log: list, steps: list, hide_horizon: bool = False):
        super().__init__(env)
        self.log, self.steps, self.hide_horizon = log, steps, hide_horizon
        self._ret, self._len = 0.0, 0

    @property
    def spec(self):
        return None if self.hide_horizon else self.env.spec

    def reset(self, **kwargs):
        self._ret, self._len = 0.0, 0
        return self.env.reset(**kwargs)

    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(action)
        self.steps[0] += 1
        self._ret += float(reward)
        self._len += 1
        if terminated or truncated:
            self.log.append([self.steps[0], round(self._ret, 4), self._len])
            self._ret, self._len = 0.0, 0
        info = dict(info)
        info["cost"] = 0.0
        return obs, reward, terminated, truncated, info


def run_name(lib: str, variant: str | None) -> str:
    return lib if not variant else f"{lib}-{variant}"


def result_path(task: str, lib: str, seed: int, variant: str | None = None, out: Path = OUT) -> Path:
    return out / "runs" / task / run_name(lib, variant) / f"s{seed}.json"


def atomic_write(path: Path, data: dict) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(path.suffix + f".tmp{os.getpid()}")
    tmp.write_text(json.dumps(data, indent=None, separators=(",", ":")) + "\n")
    os.replace(tmp, path)


def parse_sets(items: list[str]) -> dict:
    out = {}
    for item in items:
        key, _, value = item.partition("=")
        try:
            out[key] = json.loads(value)
        except json.JSONDecodeError:
            out[key] = value
    return out


# --- one run ----------------------------------------------------------------------------------


def run(args) -> int:
    import torch

    torch.set_num_threads(1)
    task, lib, seed = args.task, args.lib, args.seed
    steps = args.steps or BUDGET.get(task, 300_000)
    n_steps = SHARED["n_steps"]
    total_updates = math.ceil(steps / n_steps)
    chunk = max(1, args.chunk // n_steps)
    extra = parse_sets(args.set)
    if extra and lib != "spacerl":
        raise SystemExit("--set applies to spacerl runs only")
    path = result_path(task, lib, seed, args.variant, Path(args.out))
    state_root = STATE if Path(args.out).resolve() == OUT else Path(args.out) / "state"
    state_dir = state_root / task / run_name(lib, args.variant) / f"s{seed}"
    record = json.loads(path.read_text()) if path.is_file() else None
    if record is not None and record.get("done"):
        print(f"{path}: done already", file=sys.stderr)
        return 0
    if record is None or not state_dir.exists():
        record = dict(library=lib, task=task, seed=seed, variant=args.variant, budget_steps=steps,
                      updates=total_updates, steps_done=0, updates_done=0, done=False,
                      settings=spacerl_settings(extra) if lib == "spacerl" else sb3_settings(),
                      versions=versions(), episodes=[], chunks=[], patches=list(args.patch),
                      command=" ".join(shlex.quote(a) for a in sys.argv))
        if state_dir.exists():
            import shutil

            shutil.rmtree(state_dir)
    state_dir.mkdir(parents=True, exist_ok=True)
    log, counter = record["episodes"], [record["steps_done"]]
    chunks_run = 0
    while record["updates_done"] < total_updates:
        if args.chunks and chunks_run >= args.chunks:
            print(f"{path}: stopped after {chunks_run} chunk(s), {record['updates_done']}/{total_updates} updates; "
                  "run the same command again to go on", file=sys.stderr)
            return 0
        chunks_run += 1
        end = min(total_updates, record["updates_done"] + chunk)
        load = os.getloadavg()
        t0 = time.perf_counter()
        if lib == "spacerl":
            _spacerl_chunk(task, seed, record, end, state_dir, log, counter)
        else:
            _sb3_chunk(task, seed, record, end, state_dir, log, counter)
        wall = time.perf_counter() - t0
        record["chunks"].append(dict(from_update=record["updates_done"], to_update=end, wall_s=round(wall, 2),
                                     load_at_start=[round(x, 2) for x in load],
                                     started=time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime(time.time() - wall))))
        record["updates_done"], record["steps_done"] = end, counter[0]
        record["done"] = end >= total_updates
        record["wall_s"] = round(sum(c["wall_s"] for c in record["chunks"]), 2)
        atomic_write(path, record)
        recent = [e[1] for e in log[-10:]]
        print(f"{lib} {task} s{seed}: update {end}/{total_updates}, {counter[0]:,} steps, "
              f"last 10 episodes {np.mean(recent) if recent else float('nan'):.1f}, chunk {wall:.0f} s, "
              f"load {load[0]:.2f}", file=sys.stderr, flush=True)
    if record["done"] and "final_eval" not in record:
        _evaluate_into(record, path, state_dir, args.episodes)
    return 0


def _final_actor(lib: str, state_dir: Path):
    """``act(obs, deterministic, generator)`` of a finished run's final policy."""
    import torch

    if lib == "spacerl":
        from spacerl.checkpoint import load_policy

        policy, _ = load_policy(state_dir / "policy.safetensors")

        def act(obs, deterministic, gen):
            with torch.no_grad():
                dist = policy.distribution(torch.as_tensor(obs, dtype=torch.float32)[None])
                return (dist.mode() if deterministic else dist.sample(gen)).numpy()[0]
        return act
    from sb3_contrib import TRPO

    model = TRPO.load(state_dir / "model.zip", device="cpu")

    def act(obs, deterministic, gen):
        return model.predict(obs, deterministic=deterministic)[0]
    return act


def evaluate_policy(task: str, act, episodes: int, seed: int, deterministic: bool) -> list[float]:
    """Returns of ``episodes`` fresh episodes (reset seeds 10⁶ + 1000·seed + i), actions clipped to the box."""
    import torch

    env = gym.make(task)
    low, high = env.action_space.low, env.action_space.high
    gen = torch.Generator().manual_seed(10**6 + seed)
    if not deterministic:  # sb3 samples from torch's global generator
        torch.manual_seed(10**6 + seed)
    out = []
    for i in range(episodes):
        obs, _ = env.reset(seed=10**6 + 1000 * seed + i)
        total, done = 0.0, False
        while not done:
            obs, r, term, trunc, _ = env.step(np.clip(act(obs, deterministic, gen), low, high))
            total += float(r)
            done = term or trunc
        out.append(round(total, 3))
    env.close()
    return out


def _evaluate_into(record: dict, path: Path, state_dir: Path, episodes: int) -> None:
    import torch

    torch.set_num_threads(1)
    load = os.getloadavg()
    t0 = time.perf_counter()
    act = _final_actor(record["library"], state_dir)
    record["final_eval"] = dict(
        episodes=episodes, load_at_start=[round(x, 2) for x in load],
        sampled=evaluate_policy(record["task"], act, episodes, record["seed"], False),
        deterministic=evaluate_policy(record["task"], act, episodes, record["seed"], True))
    record["final_eval"]["wall_s"] = round(time.perf_counter() - t0, 2)
    atomic_write(path, record)
    ev = record["final_eval"]
    print(f"{record['library']} {record['task']} s{record['seed']}: final policy, {episodes} episodes: sampled "
          f"{np.mean(ev['sampled']):.1f}, deterministic {np.mean(ev['deterministic']):.1f}", file=sys.stderr)


def evaluate_cmd(args) -> int:
    """Evaluate the final policy of finished runs that have no evaluation yet (``--missing``: all of them)."""
    out = Path(args.out)
    state_root = STATE if out.resolve() == OUT else out / "state"
    if args.missing:
        paths = sorted((out / "runs").glob("*/*/s*.json"))
    else:
        if not (args.lib and args.task and args.seed is not None):
            raise SystemExit("give --lib, --task and --seed, or --missing")
        paths = [result_path(args.task, args.lib, args.seed, args.variant, out)]
    for path in paths:
        record = json.loads(path.read_text())
        if not record.get("done") or "final_eval" in record:
            continue
        state_dir = state_root / record["task"] / path.parent.name / path.stem
        if not state_dir.is_dir():
            print(f"{path}: no final policy in {state_dir}", file=sys.stderr)
            continue
        _evaluate_into(record, path, state_dir, args.episodes)
    return 0


def versions() -> dict:
    import importlib.metadata as md

    out = {}
    for name in ("spacerl", "sb3_contrib", "stable_baselines3", "torch", "gymnasium", "mujoco"):
        try:
            out[name] = md.version(name)
        except md.PackageNotFoundError:
            pass
    return out


#: diagnosis only (``run --patch NAME``): benchmark-side changes of spacerl's internals, to find the
#: cause of a gap before anything is changed in the library
PATCHES = {
    "sb3_init": "initialise as SB3 does: orthogonal hidden layers with gain sqrt(2) in the policy (spacerl: "
                "5/3, tanh's gain) and orthogonal critics (hidden gain sqrt(2), output 1; spacerl: uniform "
                "±1/sqrt(fan_in))",
    "raw_critic": "fit the critic on the raw targets (spacerl standardises them at every fit)",
}


def apply_patches(names: list[str]) -> None:
    import torch
    from torch import nn

    import spacerl.trainer as tr

    unknown = sorted(set(names) - set(PATCHES))
    if unknown:
        raise SystemExit(f"unknown patch(es) {unknown}; known: {sorted(PATCHES)}")
    if "sb3_init" in names:
        make_policy, make_critic = tr.policy_for_spaces, tr.build_critic

        def policy_for_spaces(*a, **k):
            policy = make_policy(*a, **k)
            linears = [m for m in policy.modules() if isinstance(m, nn.Linear)]
            for lin in linears[:-1]:
                nn.init.orthogonal_(lin.weight, gain=math.sqrt(2))
            return policy

        def build_critic(*a, **k):
            critic = make_critic(*a, **k)
            with torch.no_grad():
                for i, w in enumerate(critic.weights):
                    gain = 1.0 if i == len(critic.weights) - 1 else math.sqrt(2)
                    for h in range(w.shape[0]):
                        nn.init.orthogonal_(w[h].T, gain=gain)  # weights are (in, out): init as (out, in)
            return critic

        tr.policy_for_spaces, tr.build_critic = policy_for_spaces, build_critic
    if "raw_critic" in names:
        from spacerl.critics import StackedMLPCritic

        def fit_unstandardised(self, obs, targets, optimizer, epochs, minibatch, generator):
            from spacerl.chunks import as_float_tensor

            self.target_mean.zero_()
            self.target_std.fill_(1.0)
            n = obs.shape[0]
            loss = torch.tensor(float("nan"))
            for _ in range(epochs):
                perm = torch.randperm(n, generator=generator)
                for start in range(0, n, minibatch):
                    idx = perm[start:start + minibatch]
                    rows = obs[idx] if isinstance(obs, torch.Tensor) else obs[idx.numpy()]
                    loss = ((self._normalised(as_float_tensor(rows, targets.device)) - targets[:, idx]) ** 2).mean()
                    optimizer.zero_grad(set_to_none=True)
                    (loss * targets.shape[0]).backward()
                    optimizer.step()
            return float(loss.detach())

        StackedMLPCritic.fit = fit_unstandardised


def _spacerl_chunk(task, seed, record, end, state_dir, log, counter):
    import spacerl

    apply_patches(record.get("patches", []))

    def factory():
        return EpisodeRecorder(gym.make(task), log, counter, hide_horizon=True)

    resume = (state_dir / "config.json").is_file()
    common = dict(env=factory, algo="trpo", run_dir=state_dir, updates=end, resume=resume, progress=False,
                  verbose=False, tensorboard=False)
    if resume:
        spacerl.train(**common)
    else:
        settings = dict(record["settings"])
        spacerl.train(**common, seed=seed, checkpoint_every=10**9, **settings)


def _sb3_chunk(task, seed, record, end, state_dir, log, counter):
    from sb3_contrib import TRPO
    from stable_baselines3.common.vec_env import DummyVecEnv

    env = DummyVecEnv([lambda: EpisodeRecorder(gym.make(task), log, counter)])
    model_path = state_dir / "model.zip"
    if model_path.is_file():
        model = TRPO.load(model_path, env=env, device="cpu")
        model.set_random_seed(seed + 1000 * record["updates_done"])
    else:
        model = TRPO("MlpPolicy", env, seed=seed, device="cpu", verbose=0, **record["settings"])
    n = (end - record["updates_done"]) * SHARED["n_steps"]
    model.learn(total_timesteps=n, reset_num_timesteps=False)
    tmp = state_dir / "model.tmp.zip"
    model.save(tmp)
    os.replace(tmp, model_path)
    env.close()


# --- the update rule on the same data ------------------------------------------------------------


def step_check(args) -> int:
    """sb3-contrib's TRPO step and spacerl's on the same batch, from the same policy.

    Trains sb3-contrib's TRPO for ``--updates`` updates; at the last one, copies its actor into
    a spacerl :class:`~spacerl.policies.GaussianMLPPolicy` and computes spacerl's step on the
    same observations, actions, old log-probabilities and advantages with spacerl's own pieces
    (surrogate gradient, Fisher-vector product, :func:`~spacerl.updates.trpo_step`, the line
    search of :mod:`spacerl.algorithms`). Prints the cosine and norm ratio of the two steps and
    each step's KL; writes them to ``--json``.
    """
    import types

    import torch
    from sb3_contrib import TRPO
    from stable_baselines3.common.vec_env import DummyVecEnv
    from torch.nn.utils import parameters_to_vector, vector_to_parameters

    from spacerl.algorithms import Linearisation, SurrogateChange, Trpo, line_search
    from spacerl.fisher import flat_grad, make_fisher_vector_product
    from spacerl.policies import GaussianMLPPolicy
    from spacerl.updates import trpo_step

    torch.set_num_threads(1)
    env = DummyVecEnv([lambda: gym.make(args.task)])
    model = TRPO("MlpPolicy", env, seed=args.seed, device="cpu", verbose=0, **sb3_settings())
    # spacerl's parameter names -> sb3-contrib's
    sb3_name = {"log_std": "log_std", "mean_net.0.weight": "mlp_extractor.policy_net.0.weight",
                "mean_net.0.bias": "mlp_extractor.policy_net.0.bias",
                "mean_net.2.weight": "mlp_extractor.policy_net.2.weight",
                "mean_net.2.bias": "mlp_extractor.policy_net.2.bias", "mean_net.4.weight": "action_net.weight",
                "mean_net.4.bias": "action_net.bias"}
    obs_dim, act_dim = env.observation_space.shape[0], env.action_space.shape[0]
    policy = GaussianMLPPolicy(obs_dim, act_dim, SHARED["hidden"], "tanh", 0.0)
    names = [sb3_name[n] for n, _ in policy.named_parameters()]  # in the order of policy.parameters()
    captured = {}
    train = model.train

    def capturing_train():
        if model._n_updates == args.updates - 1:
            named = dict(model.policy.named_parameters())
            buf = model.rollout_buffer
            captured["before"] = [named[n].detach().clone() for n in names]
            captured["obs"] = torch.as_tensor(buf.observations.reshape(-1, buf.observations.shape[-1])).float()
            captured["actions"] = torch.as_tensor(buf.actions.reshape(-1, buf.actions.shape[-1])).float()
            captured["adv"] = torch.as_tensor(buf.advantages.reshape(-1)).float()
            train()
            captured["after"] = [named[n].detach().clone() for n in names]
        else:
            train()

    model.train = capturing_train
    model.learn(total_timesteps=args.updates * SHARED["n_steps"])

    params = list(policy.parameters())
    with torch.no_grad():
        for p, v in zip(params, captured["before"]):
            p.copy_(v)
    theta0 = parameters_to_vector(params).detach().clone()
    sb3_step = torch.cat([(a - b).reshape(-1) for a, b in zip(captured["after"], captured["before"])])
    obs, actions = captured["obs"], captured["actions"]
    adv = captured["adv"] - captured["adv"].mean()
    with torch.no_grad():
        old = policy.distribution(obs)
        old_logp = old.log_prob(actions)

    def surrogate():
        return (torch.exp(policy.distribution(obs).log_prob(actions) - old_logp) * adv).mean()

    base = surrogate()
    g = flat_grad(base, params)
    F = make_fisher_vector_product(lambda: policy.distribution(obs), params, SHARED["cg_damping"])

    def surrogate_change(step):
        with torch.no_grad():
            vector_to_parameters(theta0 + step, params)
            new = policy.distribution(obs)
            change = SurrogateChange(float(surrogate() - base), 0.0, 0.0, float(old.kl(new).mean()))
            vector_to_parameters(theta0, params)
        return change

    step, info = trpo_step(g, F, SHARED["target_kl"], cg_iters=SHARED["cg_iters"], cg_tol=1e-12, return_info=True)
    zero = torch.zeros_like(g)
    lin = Linearisation(g=g, a=zero, b=0.0, c=zero, d=0.0, F=F, delta=SHARED["target_kl"], update=0,
                        surrogate_change=surrogate_change)
    cfg = types.SimpleNamespace(backtrack_ratio=SHARED["backtrack_ratio"], max_backtracks=SHARED["max_backtracks"])
    accepted, backtracks = line_search(step, info, lin, Trpo(), cfg, {})
    cos = float(torch.nn.functional.cosine_similarity(accepted, sb3_step, dim=0))
    out = dict(task=args.task, seed=args.seed, update=args.updates, cosine=cos,
               norm_ratio_spacerl_over_sb3=float(accepted.norm() / sb3_step.norm()),
               kl_spacerl=surrogate_change(accepted).kl, kl_sb3=surrogate_change(sb3_step).kl,
               gain_spacerl=surrogate_change(accepted).reward, gain_sb3=surrogate_change(sb3_step).reward,
               backtracks_spacerl=backtracks, params=int(g.numel()))
    print(json.dumps(out, indent=1))
    if args.json:
        atomic_write(Path(args.json), out)
    return 0


# --- grid, report -------------------------------------------------------------------------------


def todo(args) -> int:
    tasks = args.tasks or list(BUDGET)
    for task in tasks:
        for seed in SEEDS:
            for lib in LIBS:
                path = result_path(task, lib, seed)
                rec = json.loads(path.read_text()) if path.is_file() else {}
                if not rec.get("done"):
                    print(f"cpuslot python benchmarks/peer_learning.py run --lib {lib} --task {task} --seed {seed}")
    return 0


def binned(record: dict, bins: np.ndarray) -> np.ndarray:
    """Mean return of the episodes that end in each bin of environment steps (NaN where none)."""
    ep = np.asarray(record["episodes"], dtype=float).reshape(-1, 3)
    out = np.full(len(bins) - 1, np.nan)
    if not len(ep):
        return out
    idx = np.digitize(ep[:, 0], bins) - 1
    for b in range(len(out)):
        sel = ep[idx == b, 1]
        if len(sel):
            out[b] = sel.mean()
    return out


def final_return(record: dict, frac: float = 0.1) -> float:
    """Mean return of the training episodes that end in the last ``frac`` of the run's steps."""
    ep = np.asarray(record["episodes"], dtype=float).reshape(-1, 3)
    total = record["steps_done"]
    sel = ep[ep[:, 0] > (1 - frac) * total, 1]
    return float(sel.mean()) if len(sel) else float("nan")


def first_return(record: dict, n: int = 10) -> float:
    ep = np.asarray(record["episodes"], dtype=float).reshape(-1, 3)
    return float(ep[:n, 1].mean()) if len(ep) else float("nan")


def load_group(task: str, name: str, out: Path) -> list[dict]:
    d = out / "runs" / task / name
    return [json.loads(p.read_text()) for p in sorted(d.glob("s*.json"))] if d.is_dir() else []


def report(args) -> int:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out = Path(args.out)
    tasks = [t for t in BUDGET if (out / "runs" / t).is_dir()]
    summary = {}
    fig, axes = plt.subplots(1, max(1, len(tasks)), figsize=(5.2 * max(1, len(tasks)), 3.8), squeeze=False)
    for ax, task in zip(axes[0], tasks):
        names = sorted(p.name for p in (out / "runs" / task).iterdir() if p.is_dir())
        names = [n for n in ("spacerl", "sb3") if n in names] + [n for n in names if n not in ("spacerl", "sb3")]
        budget = BUDGET[task]
        width = 20_480 if budget <= 300_000 else 51_200
        bins = np.arange(0, budget + width, width)
        summary[task] = {}
        for name in names:
            recs = load_group(task, name, out)
            done = [r for r in recs if r.get("done")]
            if args.variants is not None and name not in ("spacerl", "sb3") and name not in args.variants:
                continue
            curves = np.array([binned(r, bins) for r in done]) if done else None
            finals = [final_return(r) for r in done]
            summary[task][name] = dict(
                seeds_done=[r["seed"] for r in done], seeds_partial=[(r["seed"], r["steps_done"]) for r in recs
                                                                     if not r.get("done")],
                first=[first_return(r) for r in done], final=finals,
                final_mean=float(np.mean(finals)) if finals else None,
                final_std=float(np.std(finals, ddof=1)) if len(finals) > 1 else None,
                eval_sampled=[float(np.mean(r["final_eval"]["sampled"])) if "final_eval" in r else None for r in done],
                eval_deterministic=[float(np.mean(r["final_eval"]["deterministic"])) if "final_eval" in r else None
                                    for r in done],
                wall_s=[r.get("wall_s") for r in done],
                loads=[[c["load_at_start"][0] for c in r["chunks"]] for r in done],
                steps=[r["steps_done"] for r in done])
            if curves is not None and len(curves):
                x = (bins[:-1] + bins[1:]) / 2
                with np.errstate(all="ignore"):
                    import warnings

                    with warnings.catch_warnings():
                        warnings.simplefilter("ignore", RuntimeWarning)
                        m, s = np.nanmean(curves, 0), np.nanstd(curves, 0)
                label = {"spacerl": "spacerl TRPO", "sb3": "sb3-contrib TRPO"}.get(name, f"spacerl TRPO, {name}")
                line, = ax.plot(x, m, label=f"{label} (n={len(done)})")
                ax.fill_between(x, m - s, m + s, alpha=0.2, color=line.get_color())
        ax.set_title(task)
        ax.set_xlabel("environment steps")
        ax.set_ylabel("training episode return")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    fig.tight_layout()
    fig_path = out / (args.figure or "learning.png")
    fig.savefig(fig_path, dpi=110)
    atomic_write(out / "summary.json", summary)
    print(table(summary))
    print(f"wrote {fig_path} and {out / 'summary.json'}", file=sys.stderr)
    return 0


def _fmt(x):
    return "–" if x is None or (isinstance(x, float) and math.isnan(x)) else f"{x:,.0f}"


def _mean_std(values) -> str:
    v = [x for x in values if x is not None]
    if not v:
        return "–"
    missing = f" (n={len(v)})" if len(v) < len(values) else ""
    return f"{np.mean(v):,.0f} ± {np.std(v, ddof=1):,.0f}{missing}" if len(v) > 1 else f"{v[0]:,.0f}{missing}"


def table(summary: dict) -> str:
    rows = ["| task | run | seeds | first 10 episodes | training episodes in the last 10% of steps: mean ± std over "
            "seeds (per seed) | final policy, 10 episodes, sampled / mean action: mean ± std over seeds | "
            "wall s per run (load at chunk starts) |", "|---|---|---|---|---|---|---|"]
    for task, groups in summary.items():
        for name, g in groups.items():
            per_seed = ", ".join(_fmt(v) for v in g["final"])
            std = f" ± {g['final_std']:,.0f}" if g["final_std"] is not None else ""
            walls = ", ".join(f"{w:,.0f} ({min(ld):.1f}–{max(ld):.1f})" for w, ld in zip(g["wall_s"], g["loads"]))
            first = _fmt(float(np.mean(g["first"]))) if g["first"] else "–"
            partial = f" (+ partial: {g['seeds_partial']})" if g["seeds_partial"] else ""
            rows.append(f"| {task} | {name} | {len(g['final'])}{partial} | {first} | {_fmt(g['final_mean'])}{std} "
                        f"({per_seed}) | {_mean_std(g['eval_sampled'])} / {_mean_std(g['eval_deterministic'])} | "
                        f"{walls} |")
    return "\n".join(rows)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    sub = p.add_subparsers(dest="cmd", required=True)
    r = sub.add_parser("run", help="one run: one library, one task, one seed (resumes; skips a finished run)")
    r.add_argument("--lib", choices=LIBS, required=True)
    r.add_argument("--task", required=True)
    r.add_argument("--seed", type=int, required=True)
    r.add_argument("--steps", type=int, help="environment steps (default: the task's budget)")
    r.add_argument("--chunk", type=int, default=102_400, help="steps between saves of the curve and checkpoint")
    r.add_argument("--variant", help="a name for a spacerl run with other settings (with --set)")
    r.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="a spacerl TrainConfig field")
    r.add_argument("--patch", action="append", default=[], choices=sorted(PATCHES),
                   help="diagnosis: a benchmark-side change of spacerl (with --variant): "
                        + "; ".join(f"{k}: {v}" for k, v in PATCHES.items()))
    r.add_argument("--out", default=str(OUT))
    r.add_argument("--episodes", type=int, default=10, help="episodes of the final policy's evaluation")
    r.add_argument("--chunks", type=int, help="stop after this many chunks (a long run as several short calls, so "
                                              "that a machine's job slots can go to others in between)")
    e = sub.add_parser("evaluate", help="evaluate a finished run's final policy (sampled and mean actions)")
    e.add_argument("--missing", action="store_true", help="every finished run without an evaluation")
    e.add_argument("--lib", choices=LIBS)
    e.add_argument("--task")
    e.add_argument("--seed", type=int)
    e.add_argument("--variant")
    e.add_argument("--episodes", type=int, default=10)
    e.add_argument("--out", default=str(OUT))
    sc = sub.add_parser("step-check", help="sb3-contrib's TRPO step and spacerl's on the same batch")
    sc.add_argument("--task", default="HalfCheetah-v5")
    sc.add_argument("--seed", type=int, default=0)
    sc.add_argument("--updates", type=int, default=20, help="compare at this sb3 update")
    sc.add_argument("--json")
    t = sub.add_parser("todo", help="the commands of the grid's unfinished runs")
    t.add_argument("tasks", nargs="*")
    rep = sub.add_parser("report", help="figure, table and summary of the finished runs")
    rep.add_argument("--out", default=str(OUT))
    rep.add_argument("--figure")
    rep.add_argument("--variants", nargs="*", help="the variants to include (default: all)")
    args = p.parse_args(argv)
    return {"run": run, "evaluate": evaluate_cmd, "step-check": step_check, "todo": todo,
            "report": report}[args.cmd](args)


if __name__ == "__main__":
    sys.exit(main())
