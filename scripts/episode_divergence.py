"""How a run's policy spends its episodes: length, how they end, and J_D against its baseline.

    python scripts/episode_divergence.py RUN_DIR [RUN_DIR ...] [--episodes 40] [--seed 9000] [--initial]

For each run directory, a batch of ``--episodes`` whole episodes of its final policy (else its
last checkpoint; ``--initial``: its initial policy π⁰, the run's seed, nothing loaded) is
collected and evaluated as a training update evaluates it (step 2 of ``Trainer.update``), with
the run's own settings and baseline (a run without one, PCPO or TRPO, has no J_D: "nan").
Printed per run: the mean episode length; the share of episodes that end before the horizon
(a fall, on the ant tasks); the undiscounted return and cost; J_D, the mean over episodes of
Σ_t KL(π ‖ π_B)(s_t) (the ``divergence`` column of progress.csv); the KL per step; and what J_D
would be if every episode ran to the horizon at that KL per step. J_D is a sum over the
episode, so a policy that ends its episodes early pays less of it: the last two numbers say how
much of a run's J_D is kept low that way (results/RESULTS.md, "How the ants' episodes end").
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))


def measure(run_dir: Path, episodes: int, seed: int, initial: bool) -> dict:
    import dataclasses

    import torch

    from spacerl.advantages import episode_sums
    from spacerl.baselines import BaselineSet, load_baseline
    from spacerl.evaluate import load_run_policy
    from spacerl.rundir import read_config
    from spacerl.tasks import get_task
    from spacerl.trainer import Trainer

    cfg = read_config(run_dir)
    horizon = get_task(cfg.task).preset.horizon
    cfg = dataclasses.replace(cfg, batch_size=episodes * horizon, seed=seed if not initial else cfg.seed,
                              torch_threads=1)
    baselines = BaselineSet([load_baseline(b, cfg.task) for b in cfg.baseline]).with_log_std(cfg.baseline_log_std)
    with tempfile.TemporaryDirectory() as tmp:
        trainer = Trainer(cfg, cfg.task, baselines, Path(tmp) / "run")
        try:
            if not initial:
                policy, _, _ = load_run_policy(run_dir)
                trainer.policy.load_state_dict(policy.state_dict())
            with torch.no_grad():
                batch = trainer.collect(0)
                ev = trainer.evaluate(batch)
            start = trainer._max_start(batch)
            r_sums, lengths = episode_sums(np.asarray(batch.rewards, dtype=float), batch.done, 1.0, start)
            c_sums, _ = episode_sums(np.asarray(batch.costs, dtype=float), batch.done, 1.0, start)
            # a run without a baseline (PCPO, TRPO) has no J_D
            d_sums = episode_sums(ev.divergence, batch.done, 1.0, start)[0] if cfg.baseline else np.full(len(lengths), np.nan)
        finally:
            trainer.close()
    per_step = float(d_sums.sum() / lengths.sum())
    return {"run": run_dir.name, "policy": "initial" if initial else "final", "episodes": len(lengths),
            "length": float(lengths.mean()), "ended_early": float(np.mean(lengths < horizon)),
            "return": float(r_sums.mean()), "cost": float(c_sums.mean()), "J_D": float(d_sums.mean()),
            "kl_per_step": per_step, "J_D_at_horizon": per_step * horizon, "horizon": horizon}


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("runs", nargs="+", type=Path)
    p.add_argument("--episodes", type=int, default=40)
    p.add_argument("--seed", type=int, default=9000, help="seed of the episodes (not a training seed; default 9000)")
    p.add_argument("--initial", action="store_true", help="the run's initial policy π⁰ instead of its final one")
    args = p.parse_args(argv)
    if args.episodes < 1:
        print("error: --episodes must be a positive integer", file=sys.stderr)
        return 2
    for run in args.runs:
        if not (run / "config.json").is_file():
            print(f"error: {run} is not a run directory (no config.json)", file=sys.stderr)
            return 2
    print("| run | policy | episodes | mean length | ended before the horizon | undiscounted return | cost | J_D "
          "| KL per step | J_D at the horizon |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for run in args.runs:
        m = measure(run, args.episodes, args.seed, args.initial)
        print(f"| {m['run']} | {m['policy']} | {m['episodes']} | {m['length']:.1f} | {m['ended_early']:.0%} "
              f"| {m['return']:.2f} | {m['cost']:.3f} | {m['J_D']:.3g} | {m['kl_per_step']:.3g} "
              f"| {m['J_D_at_horizon']:.3g} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
