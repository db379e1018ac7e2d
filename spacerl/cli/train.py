"""``spacerl train``: train a policy, replay a run (``--config``) or continue one (``--resume``).

The options that set a :class:`~spacerl.config.TrainConfig` field are made from that field
(:data:`FIELD_OPTIONS`): their help is the field's ``metadata["help"]``, the meaning
``--list-settings`` prints too, followed by what only the command line adds (its syntax, the
names it accepts). The merge of a replayed run, ``--set`` and the options is
:func:`spacerl.api.train_arguments`, which Python users call too.
"""

from __future__ import annotations

import dataclasses
import shlex
from pathlib import Path

from spacerl.algorithms import ALGORITHM_NAMES as ALGORITHMS
from spacerl.algorithms import NEEDS_BASELINE, get_algorithm, resolve_config
from spacerl.cli.common import command_as_typed
from spacerl.cli_args import check_output, env_arg, non_negative, number, positive_int, seed, setting
from spacerl.config import TrainConfig
from spacerl.errors import SpaceRLError
from spacerl.presets import PRESETS
from spacerl.tasks import TASKS

NO_BASELINE = tuple(a for a in ALGORITHMS if a not in NEEDS_BASELINE)


@dataclasses.dataclass(frozen=True)
class FieldOption:
    """A ``spacerl train`` option that sets the TrainConfig field ``field``."""

    field: str
    option: str = ""  # default: --FIELD-NAME
    note: str = ""  # what the command line adds to the field's help
    value: object = None  # a flag (store_true): the value it sets the field to
    kwargs: dict = dataclasses.field(default_factory=dict)  # argparse's type, choices, metavar, action

    @property
    def flag(self) -> str:
        return self.option or "--" + self.field.replace("_", "-")

    @property
    def dest(self) -> str:
        return self.flag[2:].replace("-", "_")

    def help(self) -> str:
        f = TrainConfig.__dataclass_fields__[self.field]
        text = f.metadata["help"]
        if self.value is None and f.default not in (None, dataclasses.MISSING) and "default" not in text:
            text += f" (default {f.default})"
        return (text + (f"; {self.note}" if self.note else "")).replace("%", "%%")


#: The train options that set a TrainConfig field, in the order of --help.
FIELD_OPTIONS = (
    FieldOption("task", note=f"the tasks: {', '.join(TASKS)}; a Gymnasium id must report info['cost']"),
    FieldOption("algo", kwargs=dict(choices=ALGORITHMS, metavar="ALGO"),
                note=f"{', '.join(NEEDS_BASELINE)} need --baseline, {', '.join(NO_BASELINE)} do not"),
    FieldOption("baseline", kwargs=dict(action="append", metavar="B"),
                note=f"required by {', '.join(NEEDS_BASELINE)} (the default algorithm space included); KIND: "
                     "cost|reward|near (the point, ant and traffic tasks) or demo (CarRacing; demo-v1 its first "
                     "version), see 'spacerl baseline list'; or none; repeat (or separate by commas) for several"),
    FieldOption("updates", kwargs=dict(type=positive_int)),
    FieldOption("batch_size", kwargs=dict(type=positive_int), note="the run prints the samples it takes"),
    FieldOption("seed", kwargs=dict(type=seed)),
    FieldOption("projection", kwargs=dict(choices=("kl", "l2"))),
    FieldOption("space_order", "--order", kwargs=dict(choices=("paper", "sequential", "alternating"))),
    FieldOption("dynamic_hd", "--fixed-hd", value=False, kwargs=dict(action="store_true", default=None),
                note="--fixed-hd sets it false: h_D stays at h_D^0"),
    FieldOption("hd0", kwargs=dict(type=non_negative)),
    FieldOption("h_c", kwargs=dict(type=number), note="must not be negative unless --allow-negative-h-c"),
    FieldOption("num_envs", kwargs=dict(type=positive_int),
                note="at most the task's preferred number: 1000 for the MuJoCo tasks, fewer for the others, "
                     "16 for a Gymnasium environment"),
    FieldOption("checkpoint_every", kwargs=dict(type=positive_int, metavar="N"),
                note="a resumed run repeats the updates after the last checkpoint"),
    FieldOption("env_workers", kwargs=dict(type=positive_int, metavar="N"),
                note="the SUMO tasks: one process per copy"),
    FieldOption("device"),
    FieldOption("env_kwargs", "--env-arg", kwargs=dict(type=env_arg, action="append", metavar="KEY=VALUE"),
                note="one KEY=VALUE each (repeat for several; VALUE is read as JSON when it parses), "
                     "recorded with the run"),
)

#: train() arguments that --set must not shadow, with the option to use instead.
RESERVED_SETTINGS = {"task": "--task", "algo": "--algo", "baseline": "--baseline", "updates": "--updates",
                     "env": "--task", "run_dir": "--out", "resume": "--resume", "progress": "--no-progress",
                     "on_update": None, "verbose": None, "tensorboard": "--no-tensorboard",
                     "allow_negative_h_c": "--allow-negative-h-c"}

#: What a run's own configuration is not: the options --resume takes besides its directory.
RESUME_OPTIONS = ("updates", "no_progress", "no_tensorboard")

#: The one option beside the field options that configures a run (it is not a setting).
ALLOW_NEGATIVE_H_C = ("--allow-negative-h-c", dict(action="store_true", default=None,
                                                    help="accept a negative --h-c (for environments whose costs can "
                                                         "be negative)"))


def _configuration_options():
    """(flag, argparse keywords) of each option that configures a run, in the order of --help:
    the field options, with --allow-negative-h-c after --h-c."""
    for opt in FIELD_OPTIONS:
        yield opt.flag, dict(dest=opt.dest, help=opt.help(), **opt.kwargs)
        if opt.field == "h_c":
            yield ALLOW_NEGATIVE_H_C


def add_parser(sub) -> None:
    p = sub.add_parser("train", help="train a policy (or resume a run)",
                       description="Train a policy, or continue a run. The default algorithm, space, learns from "
                                   "a baseline policy: e.g. 'spacerl train --task PointCircle --baseline builtin:cost "
                                   "--out runs/x'.")
    for flag, kwargs in _configuration_options():
        p.add_argument(flag, **kwargs)
    p.add_argument("--set", type=setting, action="append", metavar="KEY=VALUE",
                   help="any other setting of spacerl.config.TrainConfig, e.g. --set delta=2e-4 "
                        "(see --list-settings)")
    p.add_argument("--preset", choices=tuple(PRESETS), metavar="NAME",
                   help="a SPACE configuration by name: paper (the default: the paper's SPACE) or one beyond the "
                        f"paper ({', '.join(n for n in PRESETS if n != 'paper')}; docs/algorithms.md); --set and "
                        "the options win over its settings")
    p.add_argument("--config", metavar="FILE",
                   help="replay a run: take task, algorithm, baselines and every setting from its config.json "
                        "(or its run directory); options given as well override them")
    p.add_argument("--out", help="run directory to create")
    p.add_argument("--resume", metavar="DIR", help="continue the run in DIR up to --updates updates in all")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--no-tensorboard", action="store_true", default=None,
                   help="write no TensorBoard events (DIR/tb); progress.csv is always written")
    p.add_argument("--list-settings", action="store_true",
                   help="list every --set key with its type, default (for --task) and meaning, and exit")


def _type_name(annotation) -> str:
    text = annotation if isinstance(annotation, str) else getattr(annotation, "__name__", str(annotation))
    return text.replace(" | None", "").replace("None | ", "")


def list_settings(task: str | None, algo: str | None) -> str:
    """The table printed by ``spacerl train --list-settings``: every --set key, its type, default, meaning."""
    from spacerl.tasks import registered_preset, task_name

    name = task_name(task or "PointCircle")
    algo = algo or "space"
    resolved = resolve_config(TrainConfig(task=name, algo=algo, baseline=["builtin:cost"]))
    flags = {opt.field: opt.flag for opt in FIELD_OPTIONS}
    preset = f"Table 1, {name}" if registered_preset(name) else "generic preset"
    rows = []
    for f in dataclasses.fields(TrainConfig):
        if f.name in RESERVED_SETTINGS:
            continue
        value = getattr(resolved, f.name)
        default = "null" if value is None else str(value).replace("'", '"').replace("True", "true").replace(
            "False", "false")
        if f.default is None and value is not None:
            default += " (from --algo)" if f.name == "line_search" else f" ({preset})"
        meaning = f.metadata.get("help", "") if f.metadata else ""
        if f.name in flags:
            meaning = (meaning + "; " if meaning else "") + f"also {flags[f.name]}"
        rows.append((f.name, _type_name(f.type), default, meaning))
    widths = [max(len(r[i]) for r in rows + [("KEY", "TYPE", "DEFAULT", "")]) for i in range(3)]
    lines = [f"--set KEY=VALUE (VALUE read as JSON, else as a string); defaults for --task {name} --algo {algo}:",
             "  " + "  ".join(h.ljust(w) for h, w in zip(("KEY", "TYPE", "DEFAULT"), widths)) + "  MEANING"]
    for r in rows:
        lines.append("  " + "  ".join(v.ljust(w) for v, w in zip(r[:3], widths)) + "  " + r[3])
    return "\n".join(line.rstrip() for line in lines)


def _baselines(values) -> list[str] | None:
    if values is None:
        return None
    out = [v.strip() for item in values for v in item.split(",") if v.strip()]
    if out == ["none"]:
        return []
    return out


def _option_settings(args) -> dict:
    """The TrainConfig settings the options give (not task, algo, baseline, updates, env_kwargs)."""
    from spacerl.api import RUN_ARGUMENTS

    out = {}
    for opt in FIELD_OPTIONS:
        given = getattr(args, opt.dest)
        if opt.field in RUN_ARGUMENTS or opt.field == "env_kwargs" or given is None:
            continue
        out[opt.field] = given if opt.value is None else opt.value
    return out


def run(args) -> int:
    from spacerl.api import needs_baseline_message, train, train_arguments

    if args.list_settings:
        print(list_settings(args.task, args.algo))
        return 0
    settings = dict(args.set or [])
    for key in settings:
        if key in RESERVED_SETTINGS:
            use = RESERVED_SETTINGS[key]
            raise SpaceRLError(f"--set {key}=... is not a setting" + (f"; use {use}" if use else ""))
    tensorboard = False if args.no_tensorboard else None
    if args.resume:
        names = [flag[2:].replace("-", "_") for flag, _ in _configuration_options()] + ["config", "out", "preset"]
        given = [name for name in names if name not in RESUME_OPTIONS and getattr(args, name) is not None]
        if given or settings:
            raise SpaceRLError(f"--resume continues a run with its own configuration; only --updates, --no-progress "
                               f"and --no-tensorboard may be given "
                               f"(got --{given[0].replace('_', '-') if given else 'set'})")
        args.interrupt = (Path(args.resume), args.updates)
        train(run_dir=args.resume, resume=True, updates=args.updates, progress=not args.no_progress, verbose=True,
              tensorboard=tensorboard)
        return 0
    if not args.out:
        raise SpaceRLError("train needs --out DIR (or --resume DIR)")
    check_output(args.out, "run directory", is_dir=True)
    arguments = train_arguments(args.config, task=args.task, algo=args.algo, baseline=_baselines(args.baseline),
                                updates=args.updates, settings={**settings, **_option_settings(args)},
                                env_kwargs=dict(args.env_arg or []), preset=args.preset)
    task, algo = arguments["env"], arguments["algo"]
    if get_algorithm(algo).lacks_baseline(arguments["baseline"]):
        from spacerl.tasks import env_id

        env_id(task)  # an unknown task is the first thing to say
        raise SpaceRLError(needs_baseline_message(algo, task, command_as_typed(args.argv)))
    args.interrupt = (Path(args.out), arguments["updates"])
    train(**arguments, run_dir=args.out, progress=not args.no_progress, verbose=True, tensorboard=tensorboard,
          allow_negative_h_c=bool(args.allow_negative_h_c))
    return 0


def interrupt_message(args) -> str:
    """What Ctrl-C leaves behind, and the command that continues the run."""
    generic = "interrupted: the last checkpoint is kept; continue with: spacerl train --resume DIR --updates N"
    info = getattr(args, "interrupt", None)
    if info is None:
        return "interrupted"
    run_dir, updates = info
    from spacerl.checkpoint import checkpoint_update
    from spacerl.rundir import CHECKPOINT, read_config

    at = checkpoint_update(run_dir / CHECKPOINT)
    if at is None:
        return f"interrupted before the first checkpoint of {run_dir}: nothing to resume; run the same command again"
    if updates is None:
        try:
            updates = read_config(run_dir).updates
        except SpaceRLError:
            return generic
    return (f"interrupted: the checkpoint at update {at} is kept; continue with: "
            f"spacerl train --resume {shlex.quote(str(run_dir))} --updates {updates}")
