"""Making the paper's three kinds of baseline policy with this library's own algorithms (docs/specification.md §4).

* ``cost``: PCPO with a zero cost limit, giving J_C(π_B) ≈ 0 (and a sub-optimal reward);
* ``reward``: TRPO, ignoring the cost, giving J_C(π_B) > h_C;
* ``near``: PCPO with the task's own limit, giving J_C(π_B) ≈ h_C.

Each is trained for a small budget (so it stays sub-optimal), then measured on fresh episodes;
the policy file records the measured J_R and J_C and the command that made it.

Every baseline file (of any kind, also ``builtin:demo`` and the traffic controllers) can also
record its **J_D against the task's initial policy** (:func:`measure_divergence`,
:func:`record_divergence`; ``spacerl baseline divergence``): the divergence column of the first
update of a training run with Table 1's settings, i.e. whether SPACE's first projections onto
the baseline's neighbourhood are steps or leaps.
"""

from __future__ import annotations

import json
import shlex
from pathlib import Path

from spacerl.baselines import TRAINED_KINDS
from spacerl.checkpoint import save_policy
from spacerl.errors import SpaceRLError
from spacerl.evaluate import evaluate
from spacerl.io import atomic_write_json
from spacerl.rundir import BASELINE_SETTINGS
from spacerl.tasks import env_id, registered_preset, task_name

KIND_SETTINGS = {
    "cost": {"algo": "pcpo", "h_c": 0.0},
    "reward": {"algo": "trpo"},
    "near": {"algo": "pcpo"},
}


#: episodes and seed of the J_D measurement: update 0's trajectories of the initial policy
DIVERGENCE_EPISODES = 10
DIVERGENCE_SEED = 0
#: the info keys :func:`record_divergence` writes
DIVERGENCE_KEYS = ("J_D", "J_D_std", "J_D_per_step", "J_D_episodes", "J_D_seed", "J_D_measured_by")


def measure_divergence(baseline, task: str, episodes: int = DIVERGENCE_EPISODES, seed: int = DIVERGENCE_SEED,
                       **settings) -> dict:
    """J_D of ``baseline`` against ``task``'s initial policy, measured as the trainer measures it.

    A :class:`~spacerl.trainer.Trainer` with Table 1's settings for ``task`` (``settings``
    override them, e.g. ``baseline_log_std``), seed ``seed`` and a batch of ``episodes`` whole
    episodes collects update 0's batch with its initial policy π⁰ and evaluates it (step 2 of an
    update): J_D is the mean over the batch's complete episodes of Σ_t KL(π⁰ ‖ π_B)(s_t), the
    ``divergence`` column that update would log. Nothing is trained. ``baseline`` is anything
    ``--baseline`` takes (``builtin:KIND``, a file, a run directory) or a
    :class:`~spacerl.baselines.Baseline`. Returns the :data:`DIVERGENCE_KEYS` but the command.
    """
    import tempfile

    import numpy as np

    from spacerl.advantages import episode_sums
    from spacerl.algorithms import resolve_config
    from spacerl.baselines import BaselineSet, load_baseline
    from spacerl.config import TrainConfig
    from spacerl.trainer import Trainer

    env_id(task)
    name = task_name(task)
    if not isinstance(episodes, int) or isinstance(episodes, bool) or episodes < 1:
        raise SpaceRLError(f"episodes must be a positive integer, got {episodes!r}")
    preset = registered_preset(name)
    horizon = preset.horizon if preset else 0
    if not horizon:
        raise SpaceRLError(f"J_D is measured on Table 1's tasks (with a known horizon), not {task!r}")
    base = load_baseline(baseline, name)
    label = baseline if isinstance(baseline, str) else getattr(base, "name", "baseline")
    cfg = resolve_config(TrainConfig(task=name, algo="space", baseline=[str(label)], batch_size=episodes * horizon,
                                     seed=seed, **settings))
    with tempfile.TemporaryDirectory() as tmp:
        trainer = Trainer(cfg, name, BaselineSet([base]), Path(tmp) / "run")
        try:
            batch = trainer.collect(0)
            ev = trainer.evaluate(batch)
            sums, lengths = episode_sums(ev.divergence, batch.done, 1.0, trainer._max_start(batch))
        finally:
            trainer.close()
    j_d = float(ev.stats.divergence)
    return {"J_D": j_d, "J_D_std": float(np.std(sums)), "J_D_per_step": float(sums.sum() / lengths.sum()),
            "J_D_episodes": int(len(sums)), "J_D_seed": int(seed)}


def divergence_command(task: str, episodes: int, seed: int, path: str = "FILE") -> str:
    return (f"spacerl baseline divergence {shlex.quote(str(path))} --task {task_name(task)} --episodes {episodes} "
            f"--seed {seed} --write")


def record_divergence(path: str | Path, task: str | None = None, episodes: int = DIVERGENCE_EPISODES,
                      seed: int = DIVERGENCE_SEED) -> dict:
    """Measure the J_D of the baseline file ``path`` (:func:`measure_divergence`) and write it into
    the file's info, beside J_R and J_C (the weights are written back unchanged); returns the info.
    ``task`` defaults to the task the file records."""
    from spacerl.checkpoint import load_policy

    path = Path(path)
    policy, info = load_policy(path)
    task = task or info.get("task")
    if not task:
        raise SpaceRLError(f"{path} records no task: pass --task")
    measured = measure_divergence(str(path), task, episodes=episodes, seed=seed)
    info = {**info, **measured, "J_D_measured_by": divergence_command(task, episodes, seed, path.name)}
    save_policy(path, policy, **info)
    return info


#: TrainConfig fields a baseline's training defines itself (its kind, task, seed and budget),
#: which ``settings`` may not change
OWN_FIELDS = ("task", "algo", "h_c", "seed", "batch_size", "updates", "baseline")


def check_baseline_settings(settings: dict | None) -> dict:
    """``settings`` for a baseline's training, checked: TrainConfig fields only, none of :data:`OWN_FIELDS`."""
    from spacerl.config import TrainConfig

    settings = dict(settings or {})
    unknown = sorted(set(settings) - set(TrainConfig.__dataclass_fields__))
    if unknown:
        raise SpaceRLError(f"unknown setting(s) {', '.join(unknown)} (spacerl train --list-settings lists them)")
    own = sorted(set(settings) & set(OWN_FIELDS))
    if own:
        raise SpaceRLError(f"--set cannot change {', '.join(own)}: the kind defines it, or an option of its own does")
    return settings


def _check_same_training(run_dir: Path, task: str, kind: str, batch_size: int, seed: int,
                         settings: dict | None = None) -> None:
    """Refuse to resume a run that is not this baseline's training (another task, kind, batch or settings)."""
    from spacerl.rundir import read_config

    cfg = read_config(run_dir)
    want = {"task": task, "algo": KIND_SETTINGS[kind]["algo"], "seed": seed}
    if "h_c" in KIND_SETTINGS[kind]:
        want["h_c"] = KIND_SETTINGS[kind]["h_c"]
    have = {k: getattr(cfg, k) for k in want}
    saved = run_dir / BASELINE_SETTINGS
    want["settings"], have["settings"] = dict(settings or {}), json.loads(saved.read_text()) if saved.is_file() else {}
    if have != want or cfg.batch_size != batch_size:
        raise SpaceRLError(f"{run_dir} holds another training ({have}, batch {cfg.batch_size}); "
                           f"give an empty --run-dir to train the {kind} baseline of {task}")


def train_baseline(task: str, kind: str, updates: int, batch_size: int, out: str | Path, seed: int = 0,
                   eval_episodes: int = 1000, progress: bool = True, run_dir: str | Path | None = None,
                   settings: dict | None = None) -> dict:
    """Train a baseline of ``kind`` for ``task`` and write it to ``out``; returns its measured info.

    ``settings`` are further TrainConfig settings of the training (e.g. ``{"delta": 0.01}``, the
    ant's labelled variant of issue 26), recorded in the file; the kind's own (algorithm, h_C) and
    the options' (task, seed, batch size, updates) are refused.

    The training run goes to ``run_dir`` when given (kept), else to a temporary directory. A
    ``run_dir`` that already holds a checkpoint of this task and kind is resumed until it has
    ``updates`` updates, so a baseline can be trained further across sessions.
    """
    import tempfile

    from spacerl.api import train

    if kind not in TRAINED_KINDS:
        raise SpaceRLError(f"unknown baseline kind {kind!r}; choose cost, reward or near")
    settings = check_baseline_settings(settings)
    env_id(task)
    name = task_name(task)
    out = Path(out)
    from spacerl.rundir import CHECKPOINT

    with tempfile.TemporaryDirectory() as tmp:
        if run_dir is not None and (Path(run_dir) / CHECKPOINT).is_file():
            _check_same_training(Path(run_dir), name, kind, batch_size, seed, settings)
            result = train(task, run_dir=run_dir, updates=updates, resume=True, progress=progress)
        else:
            run_dir = Path(run_dir or Path(tmp) / "run")
            if settings:  # what the run was started with, for a resume to compare
                run_dir.mkdir(parents=True, exist_ok=True)
                atomic_write_json(run_dir / BASELINE_SETTINGS, settings)
            result = train(task, run_dir=run_dir, updates=updates, batch_size=batch_size,
                           seed=seed, progress=progress, **KIND_SETTINGS[kind], **settings)
    preset = registered_preset(name)
    gamma = preset.gamma if preset else 0.995
    ev = evaluate(result.policy, task, eval_episodes, seed=seed + 1, gamma=gamma).summary()
    info = {
        "task": name, "kind": kind, "algo": KIND_SETTINGS[kind]["algo"], "updates": updates,
        "batch_size": batch_size, "seed": seed,
        "J_R": ev["return_discounted"][0], "J_R_std": ev["return_discounted"][1],
        "J_C": ev["cost"][0], "J_C_std": ev["cost"][1],
        "undiscounted_return": ev["return"][0], "eval_episodes": eval_episodes,
        "h_c": preset.h_c if preset else None,
        "command": f"spacerl baseline train --task {name} --kind {kind} --updates {updates} "
                   f"--batch-size {batch_size} --seed {seed}"
                   + "".join(f" --set {shlex.quote(f'{k}={json.dumps(v)}')}" for k, v in settings.items())
                   + f" --out {shlex.quote(str(out))}",
    }
    if settings:
        info["settings"] = settings
    save_policy(out, result.policy, **info)
    return record_divergence(out, name)
