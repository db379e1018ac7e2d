"""The ``spacerl`` command line: train, resume, baselines, plot, eval, bench, experiment.

One module per command, each with ``add_parser(sub)`` and ``run(args)``. User mistakes
(unknown names, bad numbers, missing or corrupt files, mismatched shapes) are reported as one
``error: ...`` line with exit status 2, never a traceback.
"""

from __future__ import annotations

import os
import sys

from spacerl.cli import baseline, bench, demo, experiment, plot, train
from spacerl.cli import eval as eval_command
from spacerl.cli.train import (  # noqa: F401  (the names spacerl.cli had before it was a package)
    NO_BASELINE,
    RESERVED_SETTINGS,
    interrupt_message,
    list_settings,
)
from spacerl.cli_args import OneLineErrorParser
from spacerl.errors import SpaceRLError

#: Command name → its module, in the order of ``spacerl --help``.
COMMAND_MODULES = {"train": train, "baseline": baseline, "demo": demo, "plot": plot, "eval": eval_command,
                   "bench": bench, "experiment": experiment}
COMMANDS = {name: module.run for name, module in COMMAND_MODULES.items()}


def build_parser() -> OneLineErrorParser:
    parser = OneLineErrorParser(prog="spacerl", description="SPACE and the safe-RL algorithms it is compared with.")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=OneLineErrorParser)
    for module in COMMAND_MODULES.values():
        module.add_parser(sub)
    return parser


def main(argv=None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    parser = build_parser()
    args = parser.parse_args(argv)
    args.argv = argv
    try:
        return COMMANDS[args.command](args)
    except SpaceRLError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(interrupt_message(args), file=sys.stderr)
        return 130
    except BrokenPipeError:  # the reader of stdout has gone (`spacerl baseline list | head`): stop quietly
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())  # so that exiting flushes nowhere
        return 141  # the shell's status for a command stopped by SIGPIPE
    except OSError as exc:  # unwritable paths, full disks, files in the way
        print(f"error: {exc}", file=sys.stderr)
        return 2
