"""The Python API: ``spacerl.train(...)`` runs (or resumes) a training run in a directory."""

from __future__ import annotations

import dataclasses
import shlex
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import gymnasium as gym

from spacerl.algorithms import get_algorithm, resolve_config
from spacerl.baselines import Baseline, BaselineSet, load_baseline
from spacerl.checkpoint import previous_checkpoint, save_policy
from spacerl.config import TrainConfig
from spacerl.errors import SpaceRLError
from spacerl.io import atomic_write_json
from spacerl.policies import Policy
from spacerl.presets import preset_settings
from spacerl.rundir import (  # noqa: F401  (read_config, read_run_file, fresh_start_hint: their old home)
    CHECKPOINT,
    CONFIG,
    POLICY_FILE,
    PROGRESS,
    fresh_start_hint,
    read_config,
    read_run_file,
)
from spacerl.tasks import env_id, task_name
from spacerl.trainer import Trainer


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


def shipped_baselines(task: str) -> list[str]:
    """The ``builtin:KIND`` names shipped for ``task`` (empty for tasks without any)."""
    from spacerl.baselines import BUILTIN_KINDS, builtin_path

    return [f"builtin:{k}" for k in BUILTIN_KINDS if builtin_path(task_name(task), k).is_file()]


def needs_baseline_message(algo: str, task: str, command: str | None = None) -> str:
    """Why ``algo`` cannot run without a baseline, and what to pass (``command``: the CLI form)."""
    shipped = shipped_baselines(task) if isinstance(task, str) else []
    others = ", ".join(a for a in ("pcpo", "cpo", "trpo"))
    if command is not None:
        fix = (f'run "{command} --baseline {shipped[0]}"' if shipped else
               f"pass --baseline FILE (a policy file or run directory; none ship for {task})")
        kinds = f" (shipped for {task_name(task)}: {', '.join(shipped)})" if shipped else ""
        return (f"algorithm {algo!r} learns from a baseline policy: {fix}{kinds}; "
                f"or choose an algorithm without one (--algo {others.replace(', ', '|')})")
    fix = (f"pass baseline={shipped[0]!r} (shipped: {', '.join(shipped)})" if shipped else
           "pass baseline=... (a policy file, a run directory, a Policy or a HeuristicBaseline)")
    return f"algorithm {algo!r} learns from a baseline policy: {fix}; or choose an algorithm without one ({others})"


def sampling_line(run_dir: Path, cfg: TrainConfig, num_envs: int, n_steps: int, start: int, total: int,
                  horizon: int | None = None) -> str:
    """The line printed at the start of a run: what it is and how many samples each update takes."""
    samples = num_envs * n_steps
    note = ""
    if samples != cfg.batch_size:
        how = (f"whole episodes of {horizon} steps" if horizon else
               f"the same number of steps in each of the {num_envs} environments")
        note = f"; batch size {cfg.batch_size:,} rounded up to {how}"
    if cfg.num_envs and num_envs < cfg.num_envs:
        note += f"; num_envs {cfg.num_envs} is more copies than a batch of {cfg.batch_size:,} needs: {num_envs} used"
    what = f"resuming {run_dir} at update {start}" if start else f"run {run_dir}"
    return (f"{what}: {cfg.algo} on {cfg.task}, {samples:,} samples per update "
            f"({num_envs} environment(s) × {n_steps} steps{note}), to update {total}")


def summary_line(rows: list, run_dir) -> str:
    """The line printed at the end of a run: its last update's J_R, J_C, J_D, h_D and speed."""
    if not rows:
        return f"nothing to do: {run_dir} already has that many updates"
    last = rows[-1]
    secs = sum(r["update_seconds"] for r in rows) / len(rows)
    return (f"run {run_dir}: update {last['update']}, {last['env_steps']:,} samples | "
            f"J_R {last['return_discounted']:.4g} (return {last['return']:.4g}) | J_C {last['cost']:.4g} | "
            f"J_D {last['divergence']:.4g} | h_D {last['h_d']:.4g} | cumulative cost {last['cumulative_cost']:.4g} | "
            f"{secs:.2f} s/update")


def default_run_dir(cfg: TrainConfig) -> Path:
    stamp = time.strftime("%Y%m%d-%H%M%S")
    return Path("runs") / f"{cfg.task.replace('/', '_')}-{cfg.algo}-s{cfg.seed}-{stamp}"


#: The arguments of :func:`train` that are not ``settings`` (a replayed run's own, given as arguments).
RUN_ARGUMENTS = ("task", "algo", "baseline", "updates")


def _refuse_unknown(settings) -> None:
    unknown = sorted(set(settings) - set(TrainConfig.__dataclass_fields__))
    if unknown:
        raise SpaceRLError(f"unknown setting(s) {', '.join(unknown)}")


def replayed_config(path: str | Path) -> dict:
    """task, algo, baseline, updates and the settings of a run's config.json (the file or its run
    directory), as a dict; a run on a custom environment (a Python factory) cannot be replayed so."""
    p = Path(path)
    if p.is_file():
        if p.name != CONFIG:
            raise SpaceRLError(f"--config takes a run's {CONFIG} or its run directory, not {p}")
        p = p.parent
    if not p.is_dir():
        raise SpaceRLError(f"--config {path}: no such file or run directory")
    cfg = read_config(p).to_dict()
    if cfg["task"] == "custom":
        raise SpaceRLError(f"{path} is a run on a custom environment (a Python factory): replay it from Python")
    return cfg


def train_arguments(
    replay: str | Path | None = None,
    *,
    task: str | None = None,
    algo: str | None = None,
    baseline: list[str] | None = None,
    updates: int | None = None,
    settings: dict[str, Any] | None = None,
    env_kwargs: dict[str, Any] | None = None,
    preset: str | None = None,
) -> dict[str, Any]:
    """The keyword arguments of :func:`train` for a new run: a replayed run's configuration
    (``replay``: its config.json or run directory), overridden by ``preset``'s settings
    (:mod:`spacerl.presets`), overridden by ``settings``, overridden by the arguments given here;
    ``env_kwargs`` are added, key by key, to the environment keyword arguments the settings (or
    the replayed run) give. ``spacerl train --config`` is this.

    ``task``, ``algo``, ``baseline`` and ``updates`` left ``None`` are the replayed run's (a
    replayed baseline must still be a file here, or builtin:), else the defaults: PointCircle,
    space, no baseline, Table 1's updates. ``baseline=[]`` means none. Keys of ``settings``
    that are not :class:`~spacerl.config.TrainConfig` settings raise :class:`SpaceRLError`.

    >>> train(**train_arguments("runs/a", settings={"seed": 3}), run_dir="runs/b")  # doctest: +SKIP
    """
    settings = dict(settings or {})
    arguments = sorted(set(settings) & set(RUN_ARGUMENTS))
    if arguments:
        raise SpaceRLError(f"{', '.join(arguments)} {'is an argument' if len(arguments) == 1 else 'are arguments'}, "
                           f"not a setting: pass {arguments[0]}=...")
    if replay is not None:
        replayed = replayed_config(replay)
        task = task or replayed["task"]
        algo = algo or replayed["algo"]
        updates = updates or replayed["updates"]
        if baseline is None:
            for b in replayed["baseline"]:
                if not b.startswith("builtin:") and not Path(b).exists():
                    raise SpaceRLError(f"the replayed run's baseline {b!r} is not a file here (a Python object "
                                       "or a moved file): pass --baseline")
            baseline = replayed["baseline"]
    base = {k: v for k, v in replayed.items() if k not in RUN_ARGUMENTS} if replay is not None else {}
    if preset is not None:
        settings = {**preset_settings(preset, task or "PointCircle", algo or "space", {**base, **settings}), **settings}
    settings = {**base, **settings}
    _refuse_unknown(settings)
    if env_kwargs:
        settings["env_kwargs"] = {**(settings.get("env_kwargs") or {}), **env_kwargs}
    return {"env": task or "PointCircle", "algo": algo or "space", "baseline": baseline, "updates": updates,
            **settings}


def _with_threads(run_dir: Path, cfg: TrainConfig, threads) -> TrainConfig:
    """``cfg`` with another torch thread count, recorded in the run's config.json (a later resume keeps it)."""
    if not isinstance(threads, int) or isinstance(threads, bool) or threads < 1:
        raise SpaceRLError(f"torch_threads must be a positive integer, got {threads!r}")
    cfg = dataclasses.replace(cfg, torch_threads=threads)
    record = read_run_file(run_dir)
    record["config"] = cfg.to_dict()
    atomic_write_json(run_dir / CONFIG, record)
    return cfg


def train(
    env: str | Callable[[], gym.Env] = "PointCircle",
    algo: str = "space",
    baseline: str | Baseline | Policy | Sequence | None = None,
    run_dir: str | Path | None = None,
    updates: int | None = None,
    resume: bool = False,
    progress: bool = True,
    on_update: Callable[[dict], None] | None = None,
    *,
    verbose: bool | None = None,
    tensorboard: bool | None = None,
    allow_negative_h_c: bool = False,
    preset: str = "paper",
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
    has ``updates`` updates in all (its own configuration is used; ``torch_threads=N``, a compute
    setting, may change, and is recorded: the run's later last bits then differ from an
    uninterrupted run's, which the run's log says).

    ``verbose`` (default: ``progress``) prints a line at the start (the samples per update,
    after rounding ``batch_size`` to whole rounds of the environments) and a summary at the
    end. ``tensorboard=False`` writes no TensorBoard events (a resumed run keeps its choice).
    A negative ``h_c`` is refused unless ``allow_negative_h_c=True``.

    ``preset`` names a SPACE configuration (:mod:`spacerl.presets`): ``"paper"``, the default, is the
    paper's SPACE; the others are beyond the paper and add their settings (those given in
    ``settings`` win). The run records the settings, not the name; a resumed run keeps its own.
    """
    verbose = progress if verbose is None else verbose
    names, objects = _baseline_names(baseline)
    if resume:
        if run_dir is None:
            raise SpaceRLError("resume needs the run directory")
        cfg = read_config(run_dir)
        threads = settings.pop("torch_threads", None)  # compute only: the one setting a resumed run takes
        if settings or preset != "paper":
            given = sorted(settings) + ([f"preset={preset}"] if preset != "paper" else [])
            raise SpaceRLError(f"a resumed run keeps its configuration; do not pass {', '.join(given)}")
        if objects and names != cfg.baseline:
            raise SpaceRLError(f"the run was trained with baseline(s) {cfg.baseline}, not {names}")
        if not objects:
            objects = list(cfg.baseline)
        env_source = env if callable(env) and not isinstance(env, str) else cfg.task
        run_dir = Path(run_dir)
        _check_resumable(run_dir)
        if tensorboard is None:
            logging = read_run_file(run_dir).get("logging")
            tensorboard = logging.get("tensorboard", True) if isinstance(logging, dict) else True
        if threads is not None and threads != cfg.torch_threads:
            cfg = _with_threads(run_dir, cfg, threads)
    else:
        _refuse_unknown(settings)
        settings = {**preset_settings(preset, env, algo, settings), **settings}
        if callable(env) and not isinstance(env, str):
            task = settings.pop("task", "custom")
            env_source = env
        else:
            if not isinstance(env, str):
                raise SpaceRLError(f"env must be a task name, a Gymnasium id or a factory, got {env!r}")
            env_id(env)  # unknown tasks fail here, with the list of known ones
            task, env_source = task_name(env), env
        h_c = settings.get("h_c")
        if isinstance(h_c, (int, float)) and not isinstance(h_c, bool) and h_c < 0 and not allow_negative_h_c:
            raise SpaceRLError(f"h_c={h_c:g} is negative: the constraint J_C ≤ h_C can then never hold for a cost "
                               "that is never negative; pass --allow-negative-h-c (allow_negative_h_c=True) "
                               "if your environment's costs can be negative")
        if get_algorithm(algo).lacks_baseline(names):
            raise SpaceRLError(needs_baseline_message(algo, task))
        cfg = resolve_config(TrainConfig(task=task, algo=algo, baseline=names, updates=updates, **settings))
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
    tensorboard = True if tensorboard is None else bool(tensorboard)
    trainer = Trainer(cfg, env_source, baselines, run_dir)
    trainer.logger.tensorboard = tensorboard
    try:
        if resume:
            try:
                trainer.resume()
            except SpaceRLError as exc:
                if CHECKPOINT not in str(exc):
                    raise
                raise SpaceRLError(f"{exc}: {_recovery_hint(run_dir)}") from None
        else:
            run_dir.mkdir(parents=True, exist_ok=True)
            atomic_write_json(run_dir / CONFIG, {
                "config": cfg.to_dict(),
                "sampling": {"num_envs": trainer.env.num_envs, "steps_per_env": trainer.sampler.n_steps,
                             "samples_per_update": trainer.env.num_envs * trainer.sampler.n_steps},
                "logging": {"tensorboard": tensorboard},
            })
        if verbose and trainer.state.update < total:
            print(sampling_line(run_dir, cfg, trainer.env.num_envs, trainer.sampler.n_steps, trainer.state.update,
                                total, getattr(trainer, "horizon", None)), flush=True)
        rows = trainer.learn(total, progress=progress, on_update=on_update)
        last = trainer.logger.rows[-1] if trainer.logger.rows else {}
        save_policy(run_dir / POLICY_FILE, trainer.policy, task=cfg.task, algo=cfg.algo,
                    update=trainer.state.update, J_R=_num(last.get("return_discounted")),
                    J_C=_num(last.get("cost")))
    finally:
        trainer.close()
    if verbose:
        print(summary_line(rows, run_dir), flush=True)
    return TrainResult(trainer.policy, run_dir, rows)


def _check_resumable(run_dir: Path) -> None:
    """Refuse to resume a run whose checkpoint is missing (it would silently start over)."""
    if (run_dir / CHECKPOINT).is_file():
        return
    from spacerl.io import read_csv

    try:
        rows = len(read_csv(run_dir / PROGRESS)) if (run_dir / PROGRESS).is_file() else 0
    except (OSError, UnicodeDecodeError, ValueError):
        rows = 0
    what = (f"its {PROGRESS} has {rows} row(s), which resuming would lose" if rows else
            "the run stopped before its first checkpoint")
    prev = previous_checkpoint(run_dir / CHECKPOINT)
    restore = (f'restore the last good state with "mv {shlex.quote(str(prev))} '
               f'{shlex.quote(str(run_dir / CHECKPOINT))}" and resume again, or ' if prev.is_file() else "")
    raise SpaceRLError(f"cannot resume {run_dir}: {CHECKPOINT} is missing ({what}); {restore}"
                       f"{fresh_start_hint(run_dir)}")


def _recovery_hint(run_dir: Path) -> str:
    """What to do when the checkpoint of ``run_dir`` cannot be read."""
    prev = previous_checkpoint(run_dir / CHECKPOINT)
    restore = ""
    if prev.is_file():
        from spacerl.checkpoint import checkpoint_update

        at = checkpoint_update(prev)
        restore = (f"recover the last good state{f' (update {at})' if at is not None else ''} with "
                   f'"mv {shlex.quote(str(prev))} {shlex.quote(str(run_dir / CHECKPOINT))}" and resume again, or ')
    return f"the checkpoint is damaged; {restore}{fresh_start_hint(run_dir)}"


def _num(v):
    try:
        return float(v)
    except (TypeError, ValueError):
        return None
