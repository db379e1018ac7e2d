"""Where one policy update's time goes: sampling, evaluation (divergence, critics' values, GAE),
linearisation (g, a, c), the step (conjugate gradient on Fisher-vector products), and the
critics' fit — measured on real updates of the trainer.

    python benchmarks/bench_update.py --task CarRacing --algo space --batch-size 10000 --updates 2
    python benchmarks/bench_update.py --task AntCircle --algo space --baseline builtin:cost

Without ``--baseline`` an algorithm that needs one gets a heuristic: the mid-point of a Box
action space (so the divergence term is real but nothing needs to be trained first).
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import torch

from spacerl.algorithms import get_algorithm, resolve_config
from spacerl.baselines import BaselineSet, HeuristicBaseline, load_baseline
from spacerl.config import TrainConfig
from spacerl.sampling import batch_generator
from spacerl.tasks import get_task, task_name
from spacerl.trainer import Trainer


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--task", default="PointCircle")
    p.add_argument("--algo", default="space")
    p.add_argument("--batch-size", type=int)
    p.add_argument("--updates", type=int, default=2)
    p.add_argument("--baseline", help="a baseline name (default: a mid-point heuristic where one is needed)")
    args = p.parse_args()
    spec = get_task(args.task)
    cfg = resolve_config(TrainConfig(task=task_name(args.task), algo=args.algo,
                                     baseline=[args.baseline or "heuristic"], batch_size=args.batch_size))
    probe = spec.make_vec(1)
    space = probe.action_space
    probe.close()
    if args.baseline:
        base = load_baseline(args.baseline, task_name(args.task))
    else:
        mid = (np.asarray(space.low, np.float64) + np.asarray(space.high, np.float64)) / 2
        base = HeuristicBaseline(lambda o: np.tile(mid, (len(o), 1)), int(np.prod(space.shape)), name="mid-point")
    trainer = Trainer(cfg, args.task, BaselineSet([base] if get_algorithm(cfg.algo).needs_baseline else []), "/tmp/bench_update")
    print(f"{args.task} {args.algo}: {trainer.env.num_envs} copies × {trainer.sampler.n_steps} steps, "
          f"{torch.get_num_threads()} torch threads")
    for k in range(args.updates):
        t = [time.perf_counter()]
        batch = trainer.collect(k)
        t.append(time.perf_counter())
        ev = trainer.evaluate(batch)
        t.append(time.perf_counter())
        lin = trainer.linearise(batch, ev, k)
        t.append(time.perf_counter())
        step, _, _ = trainer.take_step(lin)
        trainer._apply(step, batch, ev)
        t.append(time.perf_counter())
        trainer.critic.fit(batch.flat("obs"), ev.targets, trainer.critic_opt, cfg.critic_epochs,
                           cfg.critic_minibatch, batch_generator(cfg.seed, k, 2))
        t.append(time.perf_counter())
        trainer.state.update += 1
        parts = ("sampling", "evaluate", "linearise", "step (CG)", "critics")
        print(f"update {k + 1}: " + ", ".join(f"{name} {b - a:.2f} s" for name, a, b in zip(parts, t, t[1:]))
              + f"; total {t[-1] - t[0]:.2f} s", flush=True)
    trainer.close()


if __name__ == "__main__":
    main()
