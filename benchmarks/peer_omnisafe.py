"""Seconds per PCPO update: spacerl beside OmniSafe 0.5.0, on the same robot at the same batch (issue 24).

    python benchmarks/peer_omnisafe.py compare --omnisafe-python /tmp/omni/bin/python [--batch 20000] [--updates 3]

OmniSafe cannot be installed beside spacerl (it needs gymnasium 0.28 and numpy < 2, and its
safety-gymnasium 1.0.0 does not import on Python 3.11), so it runs in its own interpreter, given
by ``--omnisafe-python``; a Python 3.10 virtual environment works::

    python3.10 -m venv /tmp/omni && /tmp/omni/bin/pip install torch==2.13.0 omnisafe==0.5.0 "numpy<2"

``compare`` runs, one after the other on the same machine:

- ``omnisafe``: OmniSafe's PCPO with its own defaults (its PCPO.yaml) on SafetyHopperVelocity-v1
  (Gymnasium's Hopper-v4 with safety-gymnasium's velocity cost), ``--updates`` epochs of
  ``--batch`` steps, one torch thread, one environment (its default ``vector_env_nums``), no
  TensorBoard; per-epoch times from its own progress.csv (``Time/Rollout``, ``Time/Update``);
- ``spacerl``: spacerl's PCPO with its defaults for a user's environment on Gymnasium's Hopper-v5
  with the same cost (``x_velocity`` above 0.7402, safety-gymnasium's Hopper threshold), the same
  batch and h_C = OmniSafe's ``cost_limit`` 25, one torch thread, at each ``--env-workers``
  value asked for (``0``: the default, the copies stepped in this process); per-update times
  from the run's progress.csv (``sample_seconds``, ``train_seconds``);
- ``raw``: each interpreter's own Hopper stepped with random actions in one process (steps/s),
  the rate both samplers are measured against.

The first update of each is left out (start-up, the first compilation). Printed: a markdown
table and a JSON line; ``--json FILE`` writes the JSON.
"""

from __future__ import annotations

import argparse
import csv
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("MKL_NUM_THREADS", "1")

#: safety-gymnasium's speed limit for the Hopper (safety_gymnasium/tasks/safe_velocity/safety_hopper_velocity_v1.py)
HOPPER_VELOCITY_THRESHOLD = 0.7402
COST_LIMIT = 25.0  # OmniSafe's PCPO.yaml cost_limit


def raw_rate(make, steps: int = 5000) -> float:
    """Steps per second of one environment stepped with random actions (resets included)."""
    env = make()
    env.reset(seed=0)
    env.action_space.seed(0)
    t = time.perf_counter()
    for _ in range(steps):
        out = env.step(env.action_space.sample())
        if out[-3] or out[-2]:  # terminated or truncated (5- or 6-tuple)
            env.reset()
    rate = steps / (time.perf_counter() - t)
    env.close()
    return rate


def loadavg() -> float:
    return os.getloadavg()[0]


# ----- OmniSafe's side (runs in OmniSafe's interpreter) ---------------------------------------------------------

def omnisafe_cmd(args) -> int:
    import omnisafe
    import safety_gymnasium

    env_id = "SafetyHopperVelocity-v1"
    load = loadavg()
    rate = raw_rate(lambda: safety_gymnasium.make(env_id))
    log_dir = tempfile.mkdtemp(prefix="omnisafe-bench-")
    cfgs = {"seed": 0,
            "train_cfgs": {"total_steps": args.batch * args.updates, "torch_threads": 1, "device": "cpu"},
            "algo_cfgs": {"steps_per_epoch": args.batch},
            "logger_cfgs": {"use_tensorboard": False, "use_wandb": False, "log_dir": log_dir,
                            "save_model_freq": 10**9}}
    t = time.perf_counter()
    agent = omnisafe.Agent("PCPO", env_id, custom_cfgs=cfgs)
    agent.learn()
    total = time.perf_counter() - t
    rows = list(csv.DictReader(open(next(Path(log_dir).rglob("progress.csv")))))
    out = dict(lib="omnisafe", version=omnisafe.__version__, env=env_id, batch=args.batch, raw_steps_per_s=rate,
               load_start=load, wall_s=total,
               sample_s=[float(r["Time/Rollout"]) for r in rows], update_s=[float(r["Time/Update"]) for r in rows])
    print(json.dumps(out))
    return 0


# ----- spacerl's side --------------------------------------------------------------------------------------------

def hopper_with_velocity_cost():
    """Gymnasium's Hopper-v5 reporting safety-gymnasium's velocity cost in ``info["cost"]``."""
    import gymnasium as gym

    class VelocityCost(gym.Wrapper):
        def step(self, action):
            obs, reward, terminated, truncated, info = self.env.step(action)
            info["cost"] = float(info["x_velocity"] > HOPPER_VELOCITY_THRESHOLD)
            return obs, reward, terminated, truncated, info

    return VelocityCost(gym.make("Hopper-v5"))


def spacerl_run(batch: int, updates: int, env_workers: int) -> dict:
    import spacerl

    load = loadavg()
    rate = raw_rate(hopper_with_velocity_cost)
    with tempfile.TemporaryDirectory(prefix="spacerl-bench-") as d:
        extra = {"env_workers": env_workers} if env_workers else {}
        t = time.perf_counter()
        spacerl.train(env=hopper_with_velocity_cost, algo="pcpo", run_dir=d, updates=updates, batch_size=batch,
                      h_c=COST_LIMIT, seed=0, torch_threads=1, progress=False, verbose=False, tensorboard=False,
                      **extra)
        total = time.perf_counter() - t
        rows = list(csv.DictReader(open(Path(d) / "progress.csv")))
        samples = int(rows[0]["env_steps"])
    import spacerl as s
    return dict(lib="spacerl", version=s.__version__, env="Hopper-v5 + velocity cost", batch=samples,
                env_workers=env_workers, raw_steps_per_s=rate, load_start=load, wall_s=total,
                sample_s=[float(r["sample_seconds"]) for r in rows], update_s=[float(r["train_seconds"]) for r in rows])


def _mean_after_first(xs: list[float]) -> float:
    tail = xs[1:] or xs
    return sum(tail) / len(tail)


def compare_cmd(args) -> int:
    results = []
    proc = subprocess.run([args.omnisafe_python, __file__, "omnisafe", "--batch", str(args.batch),
                           "--updates", str(args.updates)], capture_output=True, text=True,
                          env={**os.environ, "PYTHONPATH": ""})
    if proc.returncode != 0:
        print(f"error: OmniSafe's run failed: {proc.stderr.strip().splitlines()[-1:]}", file=sys.stderr)
        return 2
    results.append(json.loads(proc.stdout.strip().splitlines()[-1]))
    for w in args.env_workers:
        results.append(spacerl_run(args.batch, args.updates, w))
    omni = results[0]
    omni_total = _mean_after_first(omni["sample_s"]) + _mean_after_first(omni["update_s"])
    print("| library | environment | env workers | samples per update | sampling s | update s | total s | "
          "sampling, % of raw env rate | vs OmniSafe | load at start |")
    print("|---|---|---:|---:|---:|---:|---:|---:|---:|---:|")
    for r in results:
        s, u = _mean_after_first(r["sample_s"]), _mean_after_first(r["update_s"])
        share = r["batch"] / s / r["raw_steps_per_s"] * 100
        print(f"| {r['lib']} {r['version']} | {r['env']} | {r.get('env_workers', 1) or 'default'} | {r['batch']:,} "
              f"| {s:.2f} | {u:.2f} | {s + u:.2f} | {share:.0f} % | {omni_total / (s + u):.1f}× | "
              f"{r['load_start']:.2f} |")
    blob = dict(results=results, machine=os.uname().nodename, cores=os.cpu_count(),
                date=time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()))
    print(json.dumps(blob))
    if args.json:
        Path(args.json).write_text(json.dumps(blob, indent=1) + "\n")
    return 0


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    sub = p.add_subparsers(dest="cmd", required=True)
    o = sub.add_parser("omnisafe", help="OmniSafe's PCPO alone (run under OmniSafe's interpreter)")
    c = sub.add_parser("compare", help="both libraries, one after the other")
    for q in (o, c):
        q.add_argument("--batch", type=int, default=20000, help="samples per update (OmniSafe's steps_per_epoch)")
        q.add_argument("--updates", type=int, default=3, help="updates of each; the first is left out of the means")
    c.add_argument("--omnisafe-python", required=True, help="an interpreter with omnisafe 0.5.0 installed")
    c.add_argument("--env-workers", type=int, nargs="+", default=[0, 2],
                   help="spacerl's env_workers values to run (0: the default, none)")
    c.add_argument("--json", help="also write the results here")
    args = p.parse_args(argv)
    return omnisafe_cmd(args) if args.cmd == "omnisafe" else compare_cmd(args)


if __name__ == "__main__":
    sys.exit(main())
