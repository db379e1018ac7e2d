"""Does a cheaper critics' fit change what the critics learn beyond the seeds' noise? (issue 24)

One real training run (the task's default settings) supplies the data stream; beside its own
critics, *shadow* critics of the same architecture are fitted on exactly the same batches and
targets, each with its own initialisation and minibatch order: ``--shadows`` of the default fit
(``critic_epochs`` × ``critic_minibatch`` of the configuration) and as many of each cheaper fit
given by ``--fit EPOCHS:MINIBATCH``. Before each fit every shadow's explained variance on the
new batch's targets is recorded (1 − Var(target − V) / Var(target), per head: reward, cost,
divergence; Stable-Baselines3 logs the same diagnostic), with the seconds the fit took. The
shadows of the default fit give the seed-to-seed spread that a cheaper fit is measured against;
the run's own critics are left out of the comparison (its targets are bootstrapped from them).

    python benchmarks/critic_passes.py --task CarRacing --baseline builtin:demo --batch-size 2000 \
        --updates 12 --fit 1:400 --json results/bench/critic_passes_carracing.json
    python benchmarks/critic_passes.py --report results/bench/critic_passes_carracing.json --window 5
"""

from __future__ import annotations

import argparse
import json
import time
import warnings

import numpy as np
import torch

from spacerl.algorithms import get_algorithm, resolve_config
from spacerl.baselines import BaselineSet, load_baseline
from spacerl.config import TrainConfig
from spacerl.critics import build_critic, numpy_values
from spacerl.io import atomic_write_text
from spacerl.sampling import batch_generator
from spacerl.tasks import task_name
from spacerl.trainer import Trainer

HEADS = ("reward", "cost", "divergence")


def explained_variance(targets: np.ndarray, values: np.ndarray) -> np.ndarray:
    """Per head (rows): 1 − Var(targets − values) / Var(targets)."""
    var = targets.var(axis=1)
    return 1.0 - (targets - values).var(axis=1) / np.where(var > 0, var, np.nan)


def report(path: str, window: int) -> str:
    """A markdown table of a measurement: per window of updates and fit, the mean over the shadows of
    their mean explained variance per head, the shadows' std of it, and the fit's seconds."""
    with open(path) as fh:
        data = json.load(fh)
    rows = data["rows"]
    fits = list(dict.fromkeys(r["fit"] for r in rows))
    last = max(r["update"] for r in rows)
    out = [f"{data['task']} {data['algo']} (baseline {data['baseline']}), batch {data['batch_size']}, seed "
           f"{data['seed']}, {data['threads']} torch thread(s); explained variance before each fit, mean ± std "
           "over the shadow critics of their mean over the window", "",
           "| updates | fit (epochs:minibatch) | shadows | EV reward | EV cost | EV divergence | fit s |",
           "|---|---|---:|---:|---:|---:|---:|"]
    for lo in range(1, last + 1, window):
        hi = min(last, lo + window - 1)
        for fit in fits:
            per: dict[int, list] = {}
            for r in rows:
                if r["fit"] == fit and lo <= r["update"] <= hi:
                    per.setdefault(r["stream"], []).append([r["ev_" + h] for h in HEADS] + [r["seconds"]])
            with warnings.catch_warnings():  # a head without variance (no cost in the batches) is NaN throughout
                warnings.simplefilter("ignore", RuntimeWarning)
                m = np.array([np.nanmean(np.array(v, float), axis=0) for v in per.values()])
                mean = np.nanmean(m, axis=0)
                std = np.nanstd(m, axis=0, ddof=1) if len(m) > 1 else np.full(m.shape[1], np.nan)
            cells = ["–" if np.isnan(a) else f"{a:.3f}" + ("" if np.isnan(b) else f" ± {b:.3f}")
                     for a, b in zip(mean[:3], std[:3])]
            out.append(f"| {lo}–{hi} | {fit} | {len(m)} | " + " | ".join(cells) + f" | {mean[3]:.2f} |")
    return "\n".join(out)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--task", default="CarRacing")
    p.add_argument("--algo", default="space")
    p.add_argument("--baseline", default="builtin:demo")
    p.add_argument("--batch-size", type=int)
    p.add_argument("--updates", type=int, default=12)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--shadows", type=int, default=3, help="shadow critics per fit")
    p.add_argument("--fit", action="append", default=[], help="a cheaper fit, EPOCHS:MINIBATCH (repeatable)")
    p.add_argument("--json", help="write the measurements here")
    p.add_argument("--report", metavar="JSON", help="print a measurement's table instead of measuring")
    p.add_argument("--window", type=int, default=10, help="updates per row of --report")
    args = p.parse_args()
    if args.report:
        print(report(args.report, args.window))
        return
    task = task_name(args.task)
    cfg = resolve_config(TrainConfig(task=task, algo=args.algo, seed=args.seed, batch_size=args.batch_size,
                                     baseline=[args.baseline] if get_algorithm(args.algo).needs_baseline else []))
    bases = BaselineSet([load_baseline(args.baseline, task)] if get_algorithm(cfg.algo).needs_baseline else [])
    trainer = Trainer(cfg, args.task, bases, f"/tmp/critic_passes-{task}-{args.seed}")
    fits = [(f"default {cfg.critic_epochs}:{cfg.critic_minibatch}", cfg.critic_epochs, cfg.critic_minibatch)]
    for text in args.fit:
        epochs, minibatch = (int(x) for x in text.split(":"))
        fits.append((f"{epochs}:{minibatch}", epochs, minibatch))
    template = trainer.critic
    shadows = []  # (fit name, epochs, minibatch, critic, optimiser, stream)
    for f, (name, epochs, minibatch) in enumerate(fits):
        for j in range(args.shadows):
            torch.manual_seed(10_000 + 100 * f + j)
            critic = build_critic(cfg.critic, template.spec["obs_dim"], cfg.policy_hidden, "tanh", n_heads=3,
                                  obs_shape=tuple(template.spec["obs_shape"]) if "obs_shape" in template.spec else None,
                                  standardise_targets=cfg.critic_standardise)
            shadows.append((name, epochs, minibatch, critic, torch.optim.Adam(critic.parameters(), lr=cfg.critic_lr),
                            100 + 10 * f + j))
    print(f"{task} {cfg.algo}: batch {cfg.batch_size}, {len(shadows)} shadow critics "
          f"({', '.join(name for name, *_ in fits)}), {torch.get_num_threads()} torch threads", flush=True)
    rows = []
    for k in range(args.updates):
        batch = trainer.collect(k)
        ev = trainer.evaluate(batch)
        obs = batch.flat("obs")
        targets = ev.targets.double().numpy()
        for name, epochs, minibatch, critic, opt, stream in shadows:
            ev_before = explained_variance(targets, numpy_values(critic, obs))
            t = time.perf_counter()
            critic.fit(obs, ev.targets, opt, epochs, minibatch, batch_generator(cfg.seed, k, stream))
            rows.append(dict(update=k + 1, fit=name, stream=stream, seconds=time.perf_counter() - t,
                             **{f"ev_{h}": float(v) for h, v in zip(HEADS, ev_before)}))
        lin = trainer.linearise(batch, ev, k)
        step, _, _ = trainer.take_step(lin)
        trainer._apply(step, batch, ev)
        trainer.critic.fit(obs, ev.targets, trainer.critic_opt, cfg.critic_epochs, cfg.critic_minibatch,
                           batch_generator(cfg.seed, k, 2))
        trainer.state.update += 1
        if args.json:  # after every update, so that a stopped run leaves its measurements
            atomic_write_text(args.json, json.dumps(dict(task=task, algo=cfg.algo, baseline=args.baseline,
                                                         batch_size=cfg.batch_size, seed=args.seed,
                                                         threads=torch.get_num_threads(), rows=rows), indent=1))
        last = [r for r in rows if r["update"] == k + 1]
        print(f"update {k + 1}: " + "; ".join(
            f"{name}: EV " + "/".join(f"{np.mean([r['ev_' + h] for r in last if r['fit'] == name]):.3f}" for h in HEADS)
            + f" fit {np.mean([r['seconds'] for r in last if r['fit'] == name]):.2f} s" for name, *_ in fits), flush=True)
    trainer.close()


if __name__ == "__main__":
    main()
