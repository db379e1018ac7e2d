"""The thread policy, measured: one run alone and two runs started together (docs/benchmarks.md).

Each case runs ``spacerl.train`` in fresh processes (PointCircle, SPACE with builtin:cost by
default) and reports each run's wall time and its mean seconds per update (updates after the
first). Cases:

* ``alone-default``: one run, no thread setting (the default policy);
* ``alone-torch``: one run with ``--set torch_threads=N`` (N = the cores: torch's own default);
* ``pair-default``: two runs started together, no thread setting;
* ``pair-torch``: two runs started together with torch's default thread count.

Run it on an otherwise idle machine, e.g. ``cpuslot --quiet python benchmarks/bench_threads.py``.
"""

from __future__ import annotations

import argparse
import csv
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

#: one run: spacerl.train, printing each update's thread count and the others' load that decided it
RUNNER = """
import json, sys
import spacerl, spacerl.trainer as T
log, begin = [], T.ThreadPolicy.begin
def logged(self):
    n = begin(self)
    log.append((n, None if self.last_load is None else round(self.last_load, 2)))
    return n
T.ThreadPolicy.begin = logged
a = json.loads(sys.argv[1])
spacerl.train(a["task"], algo=a["algo"], baseline=a["baseline"], run_dir=a["out"], updates=a["updates"],
              batch_size=a["batch_size"], progress=False, verbose=False, tensorboard=False, **a["settings"])
print(json.dumps(log))
"""


def _command(out: Path, args, threads: int | None) -> list[str]:
    import json

    needs = args.algo in ("space", "f-pcpo", "f-cpo", "d-pcpo", "d-cpo", "pretrain")
    spec = {"task": args.task, "algo": args.algo, "baseline": args.baseline if needs else None, "out": str(out),
            "updates": args.updates, "batch_size": args.batch_size,
            "settings": {} if threads is None else {"torch_threads": threads}}
    return [sys.executable, "-c", RUNNER, json.dumps(spec)]


def _runs(tmp: Path, name: str, n: int, args, threads: int | None) -> list[dict]:
    env = {k: v for k, v in os.environ.items() if k not in ("OMP_NUM_THREADS", "MKL_NUM_THREADS")}
    outs = [tmp / f"{name}-{i}" for i in range(n)]
    start = time.perf_counter()
    procs = [subprocess.Popen(_command(o, args, threads), env=env, stdout=subprocess.PIPE, text=True) for o in outs]
    walls = [None] * n
    while any(w is None for w in walls):
        for i, p in enumerate(procs):
            if walls[i] is None and p.poll() is not None:
                walls[i] = time.perf_counter() - start
                if p.returncode:
                    raise SystemExit(f"{name}: run {i} failed (exit {p.returncode})")
        time.sleep(0.05)
    res = []
    for o, wall, p in zip(outs, walls, procs):
        with open(o / "progress.csv") as f:
            rows = list(csv.DictReader(f))
        timed = rows[1:] or rows
        res.append({"wall": wall, "update": statistics.mean(float(r["update_seconds"]) for r in timed),
                    "train": statistics.mean(float(r["train_seconds"]) for r in timed),
                    "threads": p.stdout.read().strip().splitlines()[-1]})
    return res


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--task", default="PointCircle")
    p.add_argument("--algo", default="space")
    p.add_argument("--baseline", default="builtin:cost")
    p.add_argument("--batch-size", type=int, default=20_000)
    p.add_argument("--updates", type=int, default=4)
    p.add_argument("--cases", default="alone-default,alone-torch,pair-default,pair-torch")
    args = p.parse_args()
    cores = os.cpu_count() or 1
    print(f"load average at start: {open('/proc/loadavg').read().split()[:3]}; {cores} cores")
    print("| case | run | wall s | s/update | of which update (train) s | threads, others' load per update |")
    print("|---|---:|---:|---:|---:|---|")
    with tempfile.TemporaryDirectory() as tmp:
        for j, case in enumerate(args.cases.split(",")):  # a case may be repeated
            n = 2 if case.startswith("pair") else 1
            threads = cores if case.endswith("torch") else None
            for i, r in enumerate(_runs(Path(tmp), f"{j}-{case}", n, args, threads)):
                print(f"| {case} | {i} | {r['wall']:.1f} | {r['update']:.2f} | {r['train']:.2f} | {r['threads']} |",
                      flush=True)
    print(f"load average at end: {open('/proc/loadavg').read().split()[:3]}")


if __name__ == "__main__":
    main()
