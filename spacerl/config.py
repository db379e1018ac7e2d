"""Typed configuration: the paper's Table 1 as named task presets, and the training config.

A :class:`TrainConfig` is built from a task preset plus overrides; every value is checked
when it is built, and a saved ``config.json`` is read back through the same checks, so a
malformed file gives a clear :class:`~spacerl.errors.SpaceRLError`.

This module is a leaf: it knows neither the tasks nor the algorithms. :data:`TABLE1` is the
data :mod:`spacerl.tasks` builds its task specs from (everything else asks the spec), and
:func:`spacerl.algorithms.resolve_config` resolves a config with its task's preset and its
algorithm's defaults and checks.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field, fields
from typing import Any

from spacerl.errors import SpaceRLError


@dataclass(frozen=True)
class TaskPreset:
    """One column of the paper's Table 1 (docs/specification.md §5.1)."""

    name: str
    gamma: float
    delta: float
    lam_r: float
    lam_c: float
    lam_d: float
    batch_size: int
    horizon: int
    h_c: float
    hd0: float
    updates: int
    policy_hidden: tuple[int, ...]
    critic: str
    projection: str
    gamma_c: float = 1.0
    gamma_d: float = 1.0
    #: Not in Table 1: the initial log standard deviation of a Gaussian policy. The ant's action
    #: is the raw torque in ±150 (docs/specification.md §5.2); the CPO code's rllab ``normalize()`` gave its policy
    #: a standard deviation of 1 in units of the half-range, i.e. 150 torque units, log 150.
    init_log_std: float = 0.0


#: Table 1, all seven columns. Which tasks this release ships is :mod:`spacerl.tasks`' business.
TABLE1: dict[str, TaskPreset] = {
    "PointCircle": TaskPreset("PointCircle", 0.995, 1e-4, 0.95, 1.0, 0.95,
                              50_000, 50, 5.0, 5.0, 1000, (64, 32), "mlp", "kl"),
    "PointGather": TaskPreset("PointGather", 0.995, 1e-4, 0.95, 1.0, 0.95,
                              50_000, 15, 0.5, 3.0, 1200, (64, 32), "mlp", "kl"),
    "AntCircle": TaskPreset("AntCircle", 0.995, 1e-4, 0.95, 0.5, 0.95,
                            100_000, 500, 5.0, 5.0, 2500, (64, 32), "mlp", "kl", init_log_std=math.log(150.0)),
    "AntGather": TaskPreset("AntGather", 0.995, 1e-4, 0.95, 0.5, 0.95,
                            100_000, 500, 0.2, 3.0, 1500, (64, 32), "mlp", "kl", init_log_std=math.log(150.0)),
    "Grid": TaskPreset("Grid", 0.999, 1e-4, 0.97, 0.5, 0.90,
                       10_000, 400, 0.0, 10.0, 200, (16, 16), "linear", "l2"),
    "Bottleneck": TaskPreset("Bottleneck", 0.999, 1e-4, 0.97, 1.0, 0.90,
                             25_000, 500, 0.0, 10.0, 300, (50, 25), "linear", "l2"),
    "CarRacing": TaskPreset("CarRacing", 0.990, 5e-4, 0.95, 1.0, 0.95,
                            10_000, 1000, 5.0, 5.0, 600, (32, 16), "mlp", "kl"),
}

#: Defaults for an environment that is not one of Table 1's tasks (the point tasks' values).
GENERIC_PRESET = dataclasses.replace(TABLE1["PointCircle"], name="custom", horizon=0, updates=100)


def _help(text: str, default=None, factory=None):
    """A dataclass field with its meaning in ``metadata["help"]`` (``spacerl train --list-settings``)."""
    if factory is not None:
        return field(default_factory=factory, metadata={"help": text})
    return field(default=default, metadata={"help": text})


@dataclass
class TrainConfig:
    """Everything that defines a training run. ``None`` fields take the task preset's value."""

    task: str = _help("Table 1 task name, a Gymnasium id, or 'custom' for a Python factory", "PointCircle")
    algo: str = _help("algorithm: a name of spacerl.algorithms.ALGORITHMS ('spacerl train --help' lists them)",
                      "space")
    baseline: list[str] = _help("baseline policies: builtin:KIND, files or run directories (several: the nearest "
                                "is used)", factory=list)
    seed: int = _help("random seed; the same seed on the same machine gives the same run", 0)
    updates: int | None = _help("policy updates in all (Table 1)")
    batch_size: int | None = _help("samples per update, rounded up to whole horizons (Table 1)")
    # SPACE / PCPO
    projection: str | None = _help("kl or l2: the metric of the projections (Table 1)")
    space_order: str = _help("SPACE's projection order: paper (Eq. 10), sequential, alternating (Thm 5.1)", "paper")
    dynamic_hd: bool = _help("grow h_D by Lemma 4.1's rule (false: fixed h_D ablation)", True)
    hd0: float | None = _help("initial divergence threshold h_D^0 (Table 1)")
    hd_scale: float = _help("the constant of Lemma 4.1's rule: h_D += hd_scale * (J_C - h_C)^2", 10.0)
    hd_rule: str = _help("how the dynamic rule grows h_D when J_C rose or J_R fell: paper (+ hd_scale*(J_C - h_C)^2); "
                         "beyond the paper: cost_ratio (+ hd_scale*h_D^0*((J_C - h_C)/(|J_C| + |h_C|))^2, free of the "
                         "cost's units), jd_growth (h_D = max(h_D, (1 + hd_growth)*J_D)) or geometric (h_D *= 1 + hd_growth)",
                         "paper")
    hd_growth: float = _help("beyond the paper: hd_rule=jd_growth's margin over J_D, geometric's factor less 1", 0.1)
    h_c: float | None = _help("constraint threshold h_C on J_C (Table 1)")
    divergence: str = _help("D(s): kl, KL(π ‖ π_B) (the paper's); mean_kl, beyond the paper: the KL of the "
                            "action means only, Σ(μ − μ_B)²/(2σ_B²), which leaves the policy's std alone", "kl")
    baseline_log_std: float | None = _help("beyond the paper: replace the Gaussian baselines' log std by this "
                                           "value (e.g. 0, the learner's initial on most tasks); default: theirs")
    max_divergence_kl: float | None = _help("beyond the paper: the largest KL of SPACE's divergence projection in "
                                            "one update (default none: the paper's, uncapped)")
    divergence_gradient: str = _help("both: score-function + direct gradient of the KL term in a (spacerl's default, since D "
                                     "depends on θ directly: docs/specification.md D4); score: the surrogate's "
                                     "gradient only, as the paper writes a; direct, beyond the paper: the KL term alone, so a "
                                     "does not credit actions that end an episode with the divergence they save",
                                     "both")
    # discounting and GAE (Table 1)
    gamma: float | None = _help("discount of the reward (Table 1)")
    gamma_c: float | None = _help("discount of the cost stream (Table 1: 1)")
    gamma_d: float | None = _help("discount of the divergence stream (Table 1: 1)")
    lam_r: float | None = _help("GAE lambda of the reward (Table 1)")
    lam_c: float | None = _help("GAE lambda of the cost (Table 1)")
    lam_d: float | None = _help("GAE lambda of the divergence (Table 1)")
    # trust region
    delta: float | None = _help("trust-region size: mean KL of a step (Table 1)")
    cg_iters: int = _help("conjugate-gradient iterations per solve", 10)
    cg_damping: float = _help("damping added to the Fisher: F + damping*I", 1e-5)
    fisher_subsample: float = _help("fraction of the batch used for Fisher-vector products", 0.2)
    line_search: bool | None = _help("backtracking line search (default: on for trpo, cpo, f-cpo, d-cpo)")
    backtrack_ratio: float = _help("step shrink factor of the line search", 0.8)
    max_backtracks: int = _help("line-search tries before the step is rejected", 10)
    # f-/d- variants and pre-training (docs/specification.md §3.4–§3.6)
    fixed_lambda: float = _help("lambda of f-pcpo/f-cpo: objective J_R - lambda*J_D", 1.0)
    lambda0: float = _help("initial lambda of d-pcpo/d-cpo", 1.0)
    lambda_decay: float = _help("d-pcpo/d-cpo: lambda_k = lambda0 * lambda_decay^k", 0.95)
    pretrain_tolerance: float = _help("pretrain switches to PCPO when J_R >= J_R(baseline) - tol*max(|J_R(baseline)|, "
                                      "1)", 0.05)
    # networks
    policy_hidden: list[int] | None = _help("hidden layer sizes of the policy and critics (Table 1; for the CNN "
                                            "its dense layers)")
    critic: str | None = _help("mlp (neural-network critics, CNNs for images) or linear critics (Table 1)")
    network: str = _help("policy network: auto (Table 1's CNN for image observations, else an MLP), mlp or cnn",
                         "auto")
    critic_lr: float = _help("Adam learning rate of the critics", 1e-3)
    critic_epochs: int = _help("epochs of critic fitting per update", 5)
    critic_minibatch: int = _help("minibatch size of critic fitting", 2048)
    critic_standardise: bool = _help("fit each MLP critic on its targets standardised at every fit (mean 0, std 1), "
                                     "as rllab's regressors do; false: on the raw targets, as Stable-Baselines3 "
                                     "does (beside sb3-contrib's TRPO: better on HalfCheetah-v5, no change on "
                                     "Ant-v5, worse on Hopper-v5; docs/benchmarks.md)", True)
    init_log_std: float | None = _help("initial log standard deviation of a Gaussian policy (default 0; the ant "
                                       "tasks: log 150, the torque range's half)")
    # sampling and compute
    num_envs: int | None = _help("environment copies stepped together (default: chosen from the batch size and "
                                 "horizon)")
    env_kwargs: dict[str, Any] | None = _help("keyword arguments of the task's environment, e.g. {\"sumo\": "
                                              "\"traci\"} (SUMO over TraCI, to debug) or {\"step_penalty\": 0.1}")
    sampling: str = _help("where the policy acts while sampling: parent (one batched call per step in this process), "
                          "workers (each worker process samples its copies' whole batch, one call per copy: far "
                          "fewer messages, different rows) or auto (workers wherever environments run in worker "
                          "processes: the SUMO tasks and --env-workers)", "auto")
    env_workers: int | None = _help("worker processes that step a Gymnasium environment's copies (default: "
                                    "none, stepped in this process; native batched tasks take none)")
    torch_threads: int | None = _help("torch threads of the updates (default: the cores the rest of the machine "
                                      "leaves free while the run starts, at least 1, kept for the run; torch's "
                                      "own count when OMP_NUM_THREADS or MKL_NUM_THREADS is set)")
    device: str = _help("torch device of the networks: cpu, cuda, cuda:N", "cpu")
    chunk_size: int | None = _help("samples per pass over the batch in the update (default: from the observation "
                                   "size, about 32 MB of float32 observations)")
    checkpoint_every: int = _help("write the checkpoint every N updates (and at the end)", 1)

    # ------------------------------------------------------------------------------------
    def resolved(self, preset: TaskPreset, defaults: dict[str, Any] | None = None) -> "TrainConfig":
        """A copy with every ``None`` replaced by the task preset's value, or else by ``defaults``
        (the algorithm's), validated. :func:`spacerl.algorithms.resolve_config` passes both."""
        p = preset
        values = dict(
            updates=p.updates, batch_size=p.batch_size, projection=p.projection, hd0=p.hd0, h_c=p.h_c,
            gamma=p.gamma, gamma_c=p.gamma_c, gamma_d=p.gamma_d, lam_r=p.lam_r, lam_c=p.lam_c, lam_d=p.lam_d,
            delta=p.delta, policy_hidden=list(p.policy_hidden) or [64, 32], critic=p.critic,
            init_log_std=p.init_log_std,
        )
        values.update(defaults or {})
        out = dataclasses.replace(self, **{k: v for k, v in values.items() if getattr(self, k) is None})
        out.validate()
        return out

    def validate(self) -> None:
        """The checks of every value that need neither the task nor the algorithm (the
        algorithm's own: :meth:`spacerl.algorithms.Algorithm.check`)."""
        def bad(name, why):
            raise SpaceRLError(f"invalid {name}={getattr(self, name)!r}: {why}")

        if not isinstance(self.algo, str) or not self.algo:
            bad("algo", "must be an algorithm name")
        for name in ("projection",):
            if getattr(self, name) not in (None, "kl", "l2"):
                bad(name, "choose kl or l2")
        if self.space_order not in ("paper", "sequential", "alternating"):
            bad("space_order", "choose paper, sequential or alternating")
        if self.baseline_log_std is not None and not (_is_number(self.baseline_log_std) and abs(self.baseline_log_std) <= 20):
            bad("baseline_log_std", "must be a number between -20 and 20 (or null: the baselines' own)")
        if self.hd_rule not in ("paper", "cost_ratio", "jd_growth", "geometric"):
            bad("hd_rule", "choose paper, cost_ratio, jd_growth or geometric")
        if self.divergence not in ("kl", "mean_kl"):
            bad("divergence", "choose kl or mean_kl")
        if self.max_divergence_kl is not None and not (_is_number(self.max_divergence_kl) and self.max_divergence_kl > 0):
            bad("max_divergence_kl", "must be a positive number (or null: uncapped)")
        if self.divergence_gradient not in ("both", "score", "direct"):
            bad("divergence_gradient", "choose both, score or direct")
        if self.critic not in (None, "mlp", "linear"):
            bad("critic", "choose mlp or linear")
        if self.network not in ("auto", "mlp", "cnn"):
            bad("network", "choose auto, mlp or cnn")
        if self.env_kwargs is not None and not (
            isinstance(self.env_kwargs, dict) and all(isinstance(k, str) and k.isidentifier() for k in self.env_kwargs)
        ):
            bad("env_kwargs", "must be an object of keyword arguments, e.g. {\"sumo\": \"traci\"}")
        if self.sampling not in ("auto", "parent", "workers"):
            bad("sampling", "choose auto, parent or workers")
        if not isinstance(self.seed, int) or isinstance(self.seed, bool) or not 0 <= self.seed < 2**63:
            bad("seed", "must be an integer from 0 to 2**63 - 1")
        positive_ints = ("updates", "batch_size", "cg_iters", "critic_epochs", "critic_minibatch", "torch_threads",
                         "checkpoint_every", "num_envs", "max_backtracks", "chunk_size", "env_workers")
        for name in positive_ints:
            v = getattr(self, name)
            if v is not None and (not isinstance(v, int) or isinstance(v, bool) or v < 1):
                bad(name, "must be a positive integer")
        unit = ("gamma", "gamma_c", "gamma_d", "lam_r", "lam_c", "lam_d", "fisher_subsample", "backtrack_ratio")
        for name in unit:
            v = getattr(self, name)
            if v is not None and not (_is_number(v) and 0 < v <= 1):
                bad(name, "must be a number in (0, 1]")
        positive = ("delta", "critic_lr")
        for name in positive:
            v = getattr(self, name)
            if v is not None and not (_is_number(v) and v > 0):
                bad(name, "must be a positive number")
        non_negative = ("hd0", "hd_scale", "hd_growth", "cg_damping", "fixed_lambda", "lambda0", "pretrain_tolerance")
        for name in non_negative:
            v = getattr(self, name)
            if v is not None and not (_is_number(v) and v >= 0):
                bad(name, "must be a non-negative number")
        if self.h_c is not None and not _is_number(self.h_c):
            bad("h_c", "must be a finite number")
        if self.init_log_std is not None and not (_is_number(self.init_log_std) and abs(self.init_log_std) <= 20):
            bad("init_log_std", "must be a number between -20 and 20")
        if not (_is_number(self.lambda_decay) and 0 < self.lambda_decay <= 1):
            bad("lambda_decay", "must be a number in (0, 1]")
        if self.policy_hidden is not None and (
            not isinstance(self.policy_hidden, (list, tuple)) or not 0 < len(self.policy_hidden) <= 16
            or not all(isinstance(h, int) and not isinstance(h, bool) and 0 < h <= 100_000 for h in self.policy_hidden)
        ):
            bad("policy_hidden", "must be a list of 1 to 16 positive layer sizes")
        if not isinstance(self.baseline, list) or not all(isinstance(b, str) and b for b in self.baseline):
            bad("baseline", "must be a list of baseline names or paths")
        if not isinstance(self.dynamic_hd, bool):
            bad("dynamic_hd", "must be true or false")
        if self.line_search is not None and not isinstance(self.line_search, bool):
            bad("line_search", "must be true or false")
        if not isinstance(self.task, str) or not self.task:
            bad("task", "must be a task name or a Gymnasium id")
        if not isinstance(self.device, str) or not (self.device == "cpu" or self.device.startswith("cuda")):
            bad("device", "choose cpu, cuda or cuda:N")

    # ------------------------------------------------------------------------------------
    def to_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)

    @classmethod
    def from_dict(cls, data: Any) -> "TrainConfig":
        """Read a config (e.g. ``config.json``); unknown keys or bad values are errors."""
        if not isinstance(data, dict):
            raise SpaceRLError("malformed config: expected a JSON object of settings")
        names = {f.name for f in fields(cls)}
        unknown = sorted(set(data) - names)
        if unknown:
            raise SpaceRLError(f"malformed config: unknown setting(s) {', '.join(unknown)}")
        cfg = cls(**data)
        cfg.validate()
        return cfg


def _is_number(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
