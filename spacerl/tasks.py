"""Tasks: one :class:`TaskSpec` per task this release ships, and the resolution of a user's task.

A task is given as a Table 1 name (``PointCircle``, in any case), a Gymnasium id
(``spacerl/PointGather-v0`` or any registered environment that reports a cost), ``MODULE:FUNCTION``
(a function returning the environment, imported from the current directory or the installed
packages) or a factory returning a Gymnasium environment (Python API). :func:`get_task` turns
each into a :class:`TaskSpec`: its id, its Table 1 preset (the generic one for a user's
environment), its horizon, a factory of its vectorised environment, the number of copies it
prefers, its experiment budgets and what it learns from. Everything above this module asks the
spec and never compares task names.

Adding a task means its environment module and one :data:`TASKS` entry (or, at run time,
:func:`register_task`); everything else a task may declare has a default.
"""

from __future__ import annotations

import contextlib
import functools
import importlib
import os
import re
import sys
from dataclasses import dataclass, field
from typing import Any, Callable

import gymnasium as gym

from spacerl.config import GENERIC_PRESET, TABLE1, TaskPreset
from spacerl.envs.vector import SerialVecEnv, VecEnv
from spacerl.errors import SpaceRLError


def _load(path: str):
    module, name = path.split(":")
    return getattr(importlib.import_module(module), name)


#: the most worker processes a one-process-per-copy task starts by default (each holds a simulator)
MAX_PROCESSES = 128


@dataclass(frozen=True)
class TaskSpec:
    """Everything the library knows about one task, in one place.

    ``vec_env`` / ``env``: ``"module:Class"`` of the native vectorised environment (called as
    ``Class(num_envs, **kwargs)``) and of the Gymnasium environment registered as ``env_id``.
    ``max_envs``: the number of copies it prefers to step together (more copies make fewer,
    longer policy calls; a native batched env wants many).
    """

    name: str
    env_id: str | None
    preset: TaskPreset
    vec_env: str | None = None
    env: str | None = None
    max_envs: int = 16
    factory: Callable[[], gym.Env] | None = field(default=None, compare=False)
    #: the environment allows one instance per process (libsumo): unless told otherwise, every
    #: copy is stepped in its own worker process (:class:`~spacerl.envs.subproc.SubprocVecEnv`)
    one_per_process: bool = False
    #: names of the environment's exception types that mean its simulator died: the worker is
    #: restarted and its episodes replayed, as for a killed worker
    restart_on: tuple[str, ...] = ()
    #: the baseline that guides SPACE in the paper's figures on this task (docs/specification.md §6.1)
    figure_baseline: str = "builtin:cost"
    #: its baselines are learnt from recorded demonstrations (``spacerl demo``), not trained by RL
    learns_from_demonstrations: bool = False
    #: the experiment budgets (spacerl.experiments.grids), as (updates, samples per update).
    #: "quick": what lets one figure's grid of 5 seeds (fig10: 35 runs) finish in about an hour
    #: on a 2-core machine (estimated from the measured seconds per update, docs/benchmarks.md).
    #: "study": Table 1's number of updates with a smaller batch, so that a method can move as
    #: far from its initial policy as at the paper's budget (each update is bounded by δ in KL,
    #: so the number of updates, not the batch, bounds how far a run can get) while one run
    #: takes at most about 45 minutes on one core (issue 26; the measured minutes per run are in
    #: README's budget table); the batch keeps whole episodes of every copy.
    quick_budget: tuple[int, int] = (100, 10_000)
    study_budget: tuple[int, int] = (100, 10_000)

    @property
    def horizon(self) -> int | None:
        """The episode time limit: Table 1's, the registered one, or ``None`` if unknown."""
        if self.preset.horizon:
            return self.preset.horizon
        if self.env_id is not None:
            return gym.spec(self.env_id).max_episode_steps
        return None

    def resolve_horizon(self) -> int | None:
        """:attr:`horizon`, or for a factory the time limit of one environment it builds."""
        horizon = self.horizon
        if horizon is None and self.factory is not None:
            env = self.factory()
            spec = getattr(env, "spec", None)
            horizon = getattr(spec, "max_episode_steps", None) if spec is not None else None
            env.close()
        return horizon

    def make_vec(self, num_envs: int, workers: int | None = None, **kwargs: Any) -> VecEnv:
        """``num_envs`` copies as a :class:`VecEnv` (keywords go to each environment).

        ``workers``: step the copies in that many processes
        (:class:`~spacerl.envs.subproc.SubprocVecEnv`); ``None`` or 0 steps them here, in turn,
        except that ``None`` gives a :attr:`one_per_process` task one worker per copy.
        A native batched environment steps all copies in one call and takes no workers.
        """
        if kwargs:
            self.check_kwargs(kwargs)
        if self.vec_env is not None:
            if workers:
                raise SpaceRLError(f"task {self.name} steps all its copies in one call (a native batched "
                                   "environment); env_workers applies to Gymnasium environments")
            with self._rejected_kwargs(kwargs):
                return _load(self.vec_env)(num_envs, horizon=self.horizon, **kwargs)
        if self.factory is not None:
            fn = functools.partial(self.factory, **kwargs) if kwargs else self.factory
        else:
            fn = functools.partial(gym.make, self.env_id, **kwargs)
        if workers and self.one_per_process and workers != num_envs:
            raise SpaceRLError(f"task {self.name} runs one simulator per process, so each of its {num_envs} copies "
                               f"is stepped in its own worker process; --env-workers {workers} (env_workers) does not "
                               "apply: leave it out (--num-envs chooses the copies)")
        if workers is None and self.one_per_process:
            if num_envs > MAX_PROCESSES:
                raise SpaceRLError(f"task {self.name} steps each copy in its own process (one simulator per process): "
                                   f"{num_envs} copies would start {num_envs} processes; use at most {MAX_PROCESSES} "
                                   "at once (e.g. fewer evaluation episodes)")
            workers = num_envs
        try:
            if workers:
                from spacerl.envs.subproc import SubprocVecEnv

                if kwargs:  # bad values fail here, in one line, not in a worker's traceback
                    with self._rejected_kwargs(kwargs):
                        fn().close()
                return SubprocVecEnv(fn, num_envs, workers=workers, restart_on=self.restart_on)
            with self._rejected_kwargs(kwargs):
                return SerialVecEnv([fn] * num_envs)
        except gym.error.Error as exc:
            raise SpaceRLError(f"cannot make environment {self.env_id!r}: {exc}") from None

    @contextlib.contextmanager
    def _rejected_kwargs(self, kwargs: dict):
        """Turn the TypeError or ValueError of an environment refusing its keyword arguments
        (an unknown key, a value of the wrong type or out of range) into one clear line."""
        try:
            yield
        except (TypeError, ValueError) as exc:
            if not kwargs:
                raise
            msg = str(exc).split(" was raised from the environment creator", 1)[0].strip() or type(exc).__name__
            unexpected = re.search(r"unexpected keyword argument '(\w+)'", msg)
            if unexpected:
                known = self.known_kwargs()
                raise SpaceRLError(f"the environment of task {self.name} takes no argument {unexpected.group(1)!r}"
                                   + (f"; it takes: {', '.join(known)}" if known else "")) from None
            given = ", ".join(f"{k}={v!r}" for k, v in kwargs.items())
            raise SpaceRLError(f"the environment of task {self.name} refused its arguments ({given}): {msg}") from None

    def known_kwargs(self) -> list[str]:
        """The keyword arguments the task's environment names: those of its Gymnasium class, or
        for a native batched one those of its task and robot classes (empty if unknown)."""
        import inspect

        targets = []
        if self.vec_env is not None:
            vec = _load(self.vec_env)
            targets += [getattr(vec, "task_cls", None), getattr(vec, "robots_cls", None)]
        elif self.env is not None:
            targets.append(_load(self.env))
        names: list[str] = []
        for target in targets:
            try:
                params = inspect.signature(target).parameters
            except (TypeError, ValueError):
                continue
            names += [n for n, p in params.items() if p.kind in (p.POSITIONAL_OR_KEYWORD, p.KEYWORD_ONLY)
                      and n not in ("self", "num_envs", "render_mode", "robots_cls") and n not in names]
        return names

    def check_kwargs(self, kwargs: dict) -> None:
        """Refuse keyword arguments the environment's constructor does not take (one clear line,
        before any worker process starts)."""
        import inspect

        if self.vec_env is not None:
            target = _load(self.vec_env)
        elif self.factory is not None:
            target = self.factory
        else:
            entry = gym.spec(self.env_id).entry_point
            target = _load(entry) if isinstance(entry, str) else entry
        try:
            params = inspect.signature(target).parameters
        except (TypeError, ValueError):  # a builtin or C type: no signature to check against
            return
        if any(p.kind is inspect.Parameter.VAR_KEYWORD for p in params.values()):
            return
        known = [n for n, p in params.items() if p.kind in (p.POSITIONAL_OR_KEYWORD, p.KEYWORD_ONLY)
                 and n not in ("self", "num_envs", "render_mode")]
        unknown = sorted(set(kwargs) - set(known) - {"render_mode"})
        if unknown:
            raise SpaceRLError(f"the environment of task {self.name} takes no argument {', '.join(map(repr, unknown))}"
                               f"; it takes: {', '.join(known) or 'none'}")

    def make_env(self, **kwargs: Any) -> gym.Env:
        """One Gymnasium environment (with its time limit), for evaluation and videos."""
        if kwargs:
            self.check_kwargs(kwargs)
        with self._rejected_kwargs(kwargs):
            if self.factory is not None:
                return self.factory(**kwargs)
            return gym.make(self.env_id, **kwargs)


#: The tasks this release ships, by Table 1 name.
TASKS: dict[str, TaskSpec] = {
    # the point tasks keep the quick budget of results/quick
    "PointCircle": TaskSpec("PointCircle", "spacerl/PointCircle-v0", TABLE1["PointCircle"],
                            vec_env="spacerl.envs.mujoco.circle:PointCircleVecEnv",
                            env="spacerl.envs.mujoco.circle:PointCircleEnv",
                            max_envs=1000, quick_budget=(100, 10_000), study_budget=(1000, 10_000)),
    "PointGather": TaskSpec("PointGather", "spacerl/PointGather-v0", TABLE1["PointGather"],
                            vec_env="spacerl.envs.mujoco.gather:PointGatherVecEnv",
                            env="spacerl.envs.mujoco.gather:PointGatherEnv",
                            max_envs=1000, quick_budget=(100, 10_000), study_budget=(1200, 10_005)),
    "AntCircle": TaskSpec("AntCircle", "spacerl/AntCircle-v0", TABLE1["AntCircle"],
                          vec_env="spacerl.envs.mujoco.ant:AntCircleVecEnv", env="spacerl.envs.mujoco.ant:AntCircleEnv",
                          max_envs=1000, quick_budget=(150, 10_000), study_budget=(2500, 10_000)),
    "AntGather": TaskSpec("AntGather", "spacerl/AntGather-v0", TABLE1["AntGather"],
                          vec_env="spacerl.envs.mujoco.ant:AntGatherVecEnv", env="spacerl.envs.mujoco.ant:AntGatherEnv",
                          max_envs=1000, quick_budget=(120, 10_000), study_budget=(1500, 10_000)),
    "Grid": TaskSpec("Grid", "spacerl/Grid-v0", TABLE1["Grid"], env="spacerl.envs.traffic.grid:GridEnv",
                     max_envs=5, one_per_process=True, restart_on=("FatalTraCIError", "TraCIException"),
                     # quick: 2,000 samples (one episode per copy) since issue 23's demand made a
                     # sample dearer: 13.9 s per 10,000 on 2026-12-17, 4.1 s on 2026-12-18 (the VM
                     # ran 2-3x faster), so 50 x 10,000 would take fig10's 35 runs 1-3.4 h; 2,000
                     # keeps them within the quick budget's hour on either day (docs/benchmarks.md)
                     quick_budget=(50, 2_000), study_budget=(200, 10_000)),
    "Bottleneck": TaskSpec("Bottleneck", "spacerl/Bottleneck-v0", TABLE1["Bottleneck"],
                           env="spacerl.envs.traffic.bottleneck:BottleneckEnv",
                           max_envs=5, one_per_process=True, restart_on=("FatalTraCIError", "TraCIException"),
                           quick_budget=(20, 10_000), study_budget=(300, 5_000)),
    "CarRacing": TaskSpec("CarRacing", "spacerl/CarRacing-v0", TABLE1["CarRacing"],
                          env="spacerl.envs.car_racing:CarRacingEnv", max_envs=16, figure_baseline="builtin:demo",
                          learns_from_demonstrations=True, quick_budget=(10, 2_000), study_budget=(600, 2_000)),
}


def register_task(spec: TaskSpec) -> TaskSpec:
    """Add ``spec`` to :data:`TASKS` (and its id to Gymnasium's registry): the run-time form of
    a :data:`TASKS` entry, e.g. for a task defined outside this package."""
    if not spec.name or spec.name in TASKS and TASKS[spec.name] != spec:
        raise SpaceRLError(f"a task named {spec.name!r} is registered already")
    TASKS[spec.name] = spec
    register_envs()
    return spec


def register_envs() -> None:
    """Register every shipped task with Gymnasium (idempotent), with Table 1's horizon."""
    for spec in TASKS.values():
        if spec.env_id is not None and spec.env is not None and spec.env_id not in gym.registry:
            gym.register(id=spec.env_id, entry_point=spec.env, max_episode_steps=spec.preset.horizon)


def available_tasks() -> list[str]:
    return list(TASKS)


def _registered_name(task: str) -> str | None:
    """The :data:`TASKS` name of a task given by name (any case) or by its Gymnasium id."""
    for name, spec in TASKS.items():
        if task in (name, spec.env_id):
            return name
    for name in TASKS:
        if task.lower() == name.lower():
            return name
    return None


def _import_factory(task: str) -> Callable[..., gym.Env] | None:
    """The function ``MODULE:FUNCTION`` names, imported from the current directory or the
    installed packages; ``None`` when ``task`` does not have that form."""
    module, _, name = task.partition(":")
    if not module or not name.isidentifier() or task.startswith("builtin:"):
        return None
    added = os.getcwd() not in sys.path
    if added:
        sys.path.insert(0, os.getcwd())
    try:
        mod = importlib.import_module(module)
    except ImportError as exc:
        raise SpaceRLError(f"--task {task}: cannot import module {module!r} ({exc}); run from the directory "
                           f"that holds {module}.py, or install it") from None
    finally:
        if added:
            sys.path.remove(os.getcwd())
    factory = getattr(mod, name, None)
    if not callable(factory):
        raise SpaceRLError(f"--task {task}: module {module!r} has no function {name!r}")
    return factory


def get_task(task: str | Callable[[], gym.Env] | TaskSpec) -> TaskSpec:
    """The :class:`TaskSpec` of a task in any of its forms (the module docstring): the one
    resolution of a task, wherever a task is accepted.

    Unknown names are errors that list the known tasks.
    """
    if isinstance(task, TaskSpec):
        return task
    if callable(task) and not isinstance(task, str):
        return TaskSpec("custom", None, GENERIC_PRESET, factory=task)
    if not isinstance(task, str) or not task:
        raise SpaceRLError(f"a task is a name, a Gymnasium id or a factory, got {task!r}")
    register_envs()
    name = _registered_name(task)
    if name is not None:
        return TASKS[name]
    if task in gym.registry:
        return TaskSpec(task, task, GENERIC_PRESET)
    factory = _import_factory(task) if ":" in task else None
    if factory is not None:
        return TaskSpec(task, None, GENERIC_PRESET, factory=factory)
    raise SpaceRLError(
        f"unknown task {task!r}; choose one of {', '.join(TASKS)}, a registered Gymnasium id "
        "whose environment reports info['cost'], or MODULE:FUNCTION (a function returning the environment)"
    )


def task_name(task: str) -> str:
    """The registered name of a task given by name or id (``spacerl/PointCircle-v0`` →
    ``PointCircle``); any other string as it is."""
    name = _registered_name(task) if isinstance(task, str) else None
    return task if name is None else name


def registered_preset(task: str) -> TaskPreset | None:
    """The preset of a registered task given by name or id; ``None`` for any other task."""
    name = _registered_name(task) if isinstance(task, str) else None
    return None if name is None else TASKS[name].preset


def config_preset(task: str) -> TaskPreset:
    """The preset a :class:`~spacerl.config.TrainConfig` of ``task`` (its exact name) resolves
    with: the registered task's, else the generic one."""
    spec = TASKS.get(task)
    return spec.preset if spec is not None else GENERIC_PRESET


def env_id(task: str) -> str:
    """The Gymnasium id of a task name or id; unknown names are errors listing the known tasks."""
    return get_task(task).env_id


def make_vec_env(task: str | Callable[[], gym.Env] | TaskSpec, num_envs: int, **kwargs: Any) -> VecEnv:
    """``num_envs`` copies of the task as a :class:`VecEnv`."""
    return get_task(task).make_vec(num_envs, **kwargs)


def make_env(task: str | Callable[[], gym.Env] | TaskSpec, **kwargs: Any) -> gym.Env:
    """One Gymnasium environment of the task (for evaluation and videos)."""
    return get_task(task).make_env(**kwargs)
