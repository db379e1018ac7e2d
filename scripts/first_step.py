"""A run's first update again, with what the quadratic model said of its step: the KL ½xᵀFx of
the whole step and of each correction alone, beside the KL measured after the step.

Rebuilds the run's trainer from its config.json (in a temporary directory: the run is not
touched), samples update 0's batch with the run's own seeds, linearises, takes the algorithm's
step and applies it. The measured KL and entropy equal the run's first progress.csv row (the
sampling is seeded per update), so a difference between the model's KL and the measured one is
the policy network's nonlinearity, not noise. One batch: on the grid ≈ 1 minute.

Usage: python scripts/first_step.py RUN_DIR   (e.g. results/study/runs/Grid-space-cost-s0-e363265e)
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

import torch


def quadratic_kl(F, x: torch.Tensor) -> float:
    """½ xᵀFx, F a matrix or a Fisher-vector product."""
    return 0.5 * float(x @ (F(x) if callable(F) else F @ x))


def first_step(run_dir: Path) -> dict:
    """The numbers of the run's first update (see the module docstring)."""
    from spacerl.algorithms import resolve_config
    from spacerl.baselines import BaselineSet, load_baseline
    from spacerl.rundir import read_config
    from spacerl.trainer import Trainer
    from spacerl.updates import pcpo_step, space_step

    cfg = resolve_config(read_config(run_dir))
    baselines = BaselineSet([load_baseline(b, cfg.task) for b in cfg.baseline])
    with tempfile.TemporaryDirectory() as tmp:
        trainer = Trainer(cfg, cfg.task, baselines, Path(tmp) / "run")
        try:
            batch = trainer.collect(0)
            ev = trainer.evaluate(batch)
            lin = trainer.linearise(batch, ev, 0)
            step, info = trainer.algorithm.step(lin, cfg, trainer.state)
            out = {"J_R": ev.stats.return_discounted, "J_C": ev.stats.cost, "J_D": ev.stats.divergence,
                   "b": float(lin.b), "d": float(lin.d), "nu_a": info.nu_a, "nu_c": info.nu_c,
                   "model_kl": quadratic_kl(lin.F, step)}
            if cfg.algo == "space":  # each correction alone: the other constraint made slack
                div_only = space_step(lin.g, lin.F, lin.delta, lin.a, lin.b, torch.zeros_like(lin.c), 0.0,
                                      projection=cfg.projection)  # a zero gradient drops the cost projection
                out["model_kl_divergence_only"] = quadratic_kl(lin.F, div_only)
                cost_only = pcpo_step(lin.g, lin.F, lin.delta, lin.c, lin.d, projection=cfg.projection)
                out["model_kl_cost_only"] = quadratic_kl(lin.F, cost_only)
            out["measured_kl"], out["entropy"] = trainer._apply(step, batch, ev)
        finally:
            trainer.close()
    return out


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("run_dir", type=Path, help="a run directory (its config.json)")
    args = p.parse_args(argv)
    from spacerl.errors import SpaceRLError

    torch.set_num_threads(1)
    try:
        numbers = first_step(args.run_dir)
    except SpaceRLError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    for key, value in numbers.items():
        print(f"{key}: {value:.6g}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
