"""The paper's experiments (supplement §E.2, docs/specification.md §6): grids of runs, executors, reports."""

from spacerl.experiments.grids import EXPERIMENTS, RunSpec, expand

__all__ = ["EXPERIMENTS", "RunSpec", "expand", "run_experiment"]


def run_experiment(*args, **kwargs):
    from spacerl.experiments.cli import run_experiment as _run

    return _run(*args, **kwargs)
