"""The Python API: ``spacerl.train(...)`` runs (or resumes) a training run in a directory."""

from __future__ import annotations

import json
import time
from pathlib import Path
from typing import Any, Callable, Sequence

import gymnasium as gym

from spacerl.baselines import Baseline, BaselineSet, load_baseline
from spacerl.checkpoint import save_policy
from spacerl.config import TrainConfig
from spacerl.errors import SpaceRLError
from spacerl.io import atomic_write_json
from spacerl.policies import Policy
from spacerl.tasks import env_id, task_name
from spacerl.trainer import CHECKPOINT, POLICY_FILE, Trainer

CONFIG = "config.json"


class TrainResult(tuple):
    """``(policy, run_dir)``, unpackable as a pair; ``rows`` holds the progress rows of this call."""

    def __new__(cls, policy: Policy, run_dir: Path, rows: list):
        self = super().__new__(cls, (policy, run_dir))
        self.rows = rows
        return self

    @property
    def policy(self) -> Policy:
        return self[0]

    @property
    def run_dir(self) -> Path:
        return self[1]


def _baseline_names(baseline) -> tuple[list[str], list]:
    """Split ``baseline`` into names for config.json and the objects to use."""
    if baseline is None or baseline == "none" or baseline == []:
        return [], []
    items = list(baseline) if isinstance(baseline, (list, tuple)) else [baseline]
    names = [b if isinstance(b, str) else getattr(b, "name", type(b).__name__) for b in items]
    if "none" in names:
        raise SpaceRLError("'none' cannot be combined with other baselines")
    return names, items


def read_config(run_dir: str | Path) -> TrainConfig:
    path = Path(run_dir) / CONFIG
    if not path.is_file():
        raise SpaceRLError(f"{run_dir} is not a spacerl run directory (no {CONFIG})")
    try:
        data = json.loads(path.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise SpaceRLError(f"malformed config {path}: {exc}") from None
    if isinstance(data, dict):
        data = data.get("config", data)
    return TrainConfig.from_dict(data)


def default_run_dir(cfg: TrainConfig) -> Path:
    stamp = time.strftime("%Y%m%d-%H%M%S")
    return Path("runs") / f"{cfg.task.replace('/', '_')}-{cfg.algo}-s{cfg.seed}-{stamp}"


def train(
    env: str | Callable[[], gym.Env] = "PointCircle",
    algo: str = "space",
    baseline: str | Baseline | Policy | Sequence | None = None,
    run_dir: str | Path | None = None,
    updates: int | None = None,
    resume: bool = False,
    progress: bool = True,
    on_update: Callable[[dict], None] | None = None,
    **settings: Any,
) -> TrainResult:
    """Train ``algo`` on ``env`` guided by ``baseline``; returns ``(policy, run_dir)`` (a
    :class:`TrainResult`, whose ``rows`` are the progress rows of this call).

    ``env`` is a task name of Table 1 (``"PointCircle"``), a Gymnasium id, or a factory that
    returns a Gymnasium environment reporting ``info["cost"]`` (or the 6-tuple step).
    ``baseline``: ``"builtin:cost|reward|near"``, a policy file or run directory, a
    :class:`~spacerl.baselines.Baseline` (e.g. a heuristic), a policy, or a list (the nearest
    is used). ``settings`` are :class:`~spacerl.config.TrainConfig` fields (Table 1 defaults).
    With ``resume=True`` the run in ``run_dir`` continues from its last checkpoint until it
    has ``updates`` updates in all (its own configuration is used).
    """
    names, objects = _baseline_names(baseline)
    if resume:
        if run_dir is None:
            raise SpaceRLError("resume needs the run directory")
        cfg = read_config(run_dir)
        if settings:
            raise SpaceRLError(f"a resumed run keeps its configuration; do not pass {', '.join(sorted(settings))}")
        if objects and names != cfg.baseline:
            raise SpaceRLError(f"the run was trained with baseline(s) {cfg.baseline}, not {names}")
        if not objects:
            objects = list(cfg.baseline)
        env_source = env if callable(env) and not isinstance(env, str) else cfg.task
    else:
        known = set(TrainConfig.__dataclass_fields__)
        unknown = sorted(set(settings) - known)
        if unknown:
            raise SpaceRLError(f"unknown setting(s) {', '.join(unknown)}")
        if callable(env) and not isinstance(env, str):
            task = settings.pop("task", "custom")
            env_source = env
        else:
            if not isinstance(env, str):
                raise SpaceRLError(f"env must be a task name, a Gymnasium id or a factory, got {env!r}")
            env_id(env)  # unknown tasks fail here, with the list of known ones
            task, env_source = task_name(env), env
        cfg = TrainConfig(task=task, algo=algo, baseline=names, updates=updates, **settings).resolved()
        run_dir = Path(run_dir) if run_dir is not None else default_run_dir(cfg)
        if (run_dir / CONFIG).exists() and (run_dir / CHECKPOINT).exists():
            raise SpaceRLError(f"{run_dir} already holds a run: resume it (--resume {run_dir}) or choose another directory")
        # a directory whose run failed before its first checkpoint is simply started again
    run_dir = Path(run_dir)
    total = updates if updates is not None else cfg.updates
    if not isinstance(total, int) or isinstance(total, bool) or total < 1:
        raise SpaceRLError(f"updates must be a positive integer, got {total!r}")

    task_for_baselines = task_name(cfg.task)
    try:
        baselines = BaselineSet([load_baseline(b, task_for_baselines) for b in objects])
    except SpaceRLError as exc:
        if resume:
            raise SpaceRLError(f"{exc} (the run was trained with baseline(s) {cfg.baseline}; a baseline that was a "
                               "Python object, such as a heuristic, must be passed again: baseline=...)") from None
        raise
    trainer = Trainer(cfg, env_source, baselines, run_dir)
    try:
        if resume:
            trainer.resume()
        else:
            run_dir.mkdir(parents=True, exist_ok=True)
            atomic_write_json(run_dir / CONFIG, {
                "config": cfg.to_dict(),
                "sampling": {"num_envs": trainer.env.num_envs, "steps_per_env": trainer.sampler.n_steps,
                             "samples_per_update": trainer.env.num_envs * trainer.sampler.n_steps},
            })
        rows = trainer.learn(total, progress=progress, on_update=on_update)
        last = trainer.logger.rows[-1] if trainer.logger.rows else {}
        save_policy(run_dir / POLICY_FILE, trainer.policy, task=cfg.task, algo=cfg.algo,
                    update=trainer.state["update"], J_R=_num(last.get("return_discounted")),
                    J_C=_num(last.get("cost")))
    finally:
        trainer.close()
    return TrainResult(trainer.policy, run_dir, rows)


def _num(v):
    try:
        return float(v)
    except (TypeError, ValueError):
        return None
