"""``spacerl experiment``: the command lives in :mod:`spacerl.experiments.cli` (which does not import
this package); here it takes the shape of the other commands."""

from spacerl.experiments.cli import add_experiment_parser as add_parser  # noqa: F401
from spacerl.experiments.cli import cmd_experiment as run  # noqa: F401
