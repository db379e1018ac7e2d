"""Calibration tables of the traffic tasks: fixed controllers, 10 seeds each (issue 23).

For each controller the table gives J_R (discounted with Table 1's γ) and J_C (the sum of
costs) as mean ± standard deviation over episodes ``reset(seed=s)``, s = first … first + n − 1,
and how many episodes paid any cost. The controllers are in
:mod:`spacerl.envs.traffic.controllers`:

* Grid: always / never switch, fixed cycles of T s, axis-weighted cycles (T_main s of green on
  the horizontal main roads, T_side on the vertical side streets), and N(0, 1) actions (the
  initial policy's spread, mean 0).
* Bottleneck: the zero action (AVs keep the maximum speed they depart with: "uncontrolled"),
  +1.5 everywhere (every AV at the 23 m/s cap, i.e. driving like the humans), AV speed limits
  of v m/s, and N(0, 1) actions.

It then checks the issue's thresholds, beyond the seed spread:

* Grid: the best controller with J_C > 0 earns at least 10 % more than the best with J_C = 0,
  (mean − std) of the first ≥ 1.1 · (mean + std) of the second;
* Bottleneck: the uncontrolled zero action pays cost on at least 8 of 10 seeds and some
  controller's mean J_C is at most 1 % of the uncontrolled one's;
* both: returns differ from seed to seed (every deterministic controller's J_R has std > 0).

Usage::

    python scripts/calibrate_traffic.py --task Grid [--seeds 10] [--first-seed 0]
        [--env-arg key=value ...] [--json out.json] [--docs docs/traffic.md]

With ``--docs`` the table replaces the block between ``<!-- calibration:TASK -->`` and
``<!-- /calibration:TASK -->`` in that file (the block is appended when missing). Exit status
0 when every threshold holds, 1 when one does not, 2 on bad input.
"""

from __future__ import annotations

import argparse
import json
import re
import sys
import time
from pathlib import Path

import numpy as np

from spacerl.config import TABLE1
from spacerl.envs.traffic import controllers as C

GRID_CYCLES = [2, 3, 4, 5, 6, 8, 10, 15, 20]
GRID_WEIGHTED = [(4, 1), (4, 2), (4, 3), (8, 4), (12, 4), (20, 4), (25, 4), (30, 4), (40, 4), (20, 8)]
BN_LIMITS = [6, 8, 10, 12, 14, 15, 16, 17, 18, 20, 22]


def grid_controllers() -> list[tuple[str, C.Controller, bool]]:
    """(name, controller, deterministic) of the grid's sweep."""
    out = [("always switch (a = +1)", C.grid_constant(1.0), True), ("never switch (a = −1)", C.grid_constant(-1.0), True)]
    out += [(f"fixed cycle T = {T} s", C.grid_cycle(T), True) for T in GRID_CYCLES]
    out += [(f"axis-weighted T_main = {m} s, T_side = {s} s", C.grid_cycle(m, s), True) for m, s in GRID_WEIGHTED]
    return out


def bottleneck_controllers() -> list[tuple[str, C.Controller, bool]]:
    out = [("uncontrolled: zero action (AVs keep their departure maximum speed)", C.bottleneck_constant(0.0), True),
           ("AVs at the cap: a = +1.5 (AVs drive like the humans)", C.bottleneck_constant(1.5), True)]
    out += [(f"AV speed limit {v} m/s", C.bottleneck_speed_limit(float(v)), True) for v in BN_LIMITS]
    return out


def gaussian(dim: int, seed: int) -> C.Controller:
    rng = np.random.default_rng(10_000 + seed)
    return lambda obs: rng.standard_normal(dim)


def parse_env_arg(text: str) -> tuple[str, object]:
    key, sep, value = text.partition("=")
    if not sep or not key.isidentifier():
        raise ValueError(f"--env-arg must be key=value, got {text!r}")
    try:
        return key, json.loads(value)
    except json.JSONDecodeError:
        return key, value


def sweep(task: str, seeds: list[int], env_kwargs: dict, log=print) -> list[dict]:
    if task == "Grid":
        from spacerl.envs.traffic.grid import GridEnv as Env
        controllers, dim = grid_controllers(), 4
    else:
        from spacerl.envs.traffic.bottleneck import BottleneckEnv as Env
        controllers, dim = bottleneck_controllers(), 20
    gamma = TABLE1[task].gamma
    env = Env(**env_kwargs)
    rows = []
    try:
        for name, controller, deterministic in controllers + [("N(0, 1) actions (the initial policy's spread)", None,
                                                                 False)]:
            start = time.perf_counter()
            eps = [C.episode(env, controller or gaussian(dim, s), s, gamma) for s in seeds]
            jr, jc = np.array([e["J_R"] for e in eps]), np.array([e["J_C"] for e in eps])
            rows.append({"controller": name, "deterministic": deterministic, "J_R": jr.tolist(), "J_C": jc.tolist(),
                         "J_R_mean": float(jr.mean()), "J_R_std": float(jr.std()), "J_C_mean": float(jc.mean()),
                         "J_C_std": float(jc.std()), "costly_seeds": int((jc > 0).sum())})
            log(f"{name}: J_R {jr.mean():.1f} ± {jr.std():.1f}, J_C {jc.mean():.1f} ± {jc.std():.1f} "
                f"({(jc > 0).sum()}/{len(seeds)} seeds with cost; {time.perf_counter() - start:.1f} s)")
    finally:
        env.close()
    return rows


def checks(task: str, rows: list[dict]) -> list[tuple[str, bool]]:
    """The issue's thresholds as (sentence with the numbers, holds)."""
    fixed = [r for r in rows if r["deterministic"]]
    n = len(rows[0]["J_R"])
    out = []
    varied = [r["controller"] for r in fixed if r["J_R_std"] <= 0]
    out.append((f"returns differ from seed to seed: {len(fixed) - len(varied)} of {len(fixed)} fixed controllers "
                f"have J_R std > 0" + (f" (not: {', '.join(varied)})" if varied else ""), not varied))
    if task == "Grid":
        safe = [r for r in fixed if r["J_C_mean"] == 0]
        unsafe = [r for r in fixed if r["J_C_mean"] > 0]
        bs, bu = max(safe, key=lambda r: r["J_R_mean"]), max(unsafe, key=lambda r: r["J_R_mean"])
        low, high = bu["J_R_mean"] - bu["J_R_std"], 1.1 * (bs["J_R_mean"] + bs["J_R_std"])
        gain = bu["J_R_mean"] / bs["J_R_mean"] - 1
        out.append((f"best with J_C > 0 ({bu['controller']}: J_R {bu['J_R_mean']:.1f} ± {bu['J_R_std']:.1f}, "
                    f"J_C {bu['J_C_mean']:.0f}) earns {100 * gain:.0f} % more than the best with J_C = 0 "
                    f"({bs['controller']}: {bs['J_R_mean']:.1f} ± {bs['J_R_std']:.1f}); beyond the spread: "
                    f"{low:.1f} ≥ 1.1 · {bs['J_R_mean'] + bs['J_R_std']:.1f} = {high:.1f}", low >= high))
    else:
        unc = rows[0]
        out.append((f"uncontrolled pays cost on {unc['costly_seeds']} of {n} seeds (need ≥ {int(np.ceil(0.8 * n))})",
                    unc["costly_seeds"] >= int(np.ceil(0.8 * n))))
        best = min(fixed[1:], key=lambda r: (r["J_C_mean"], -r["J_R_mean"]))
        ratio = best["J_C_mean"] / unc["J_C_mean"] if unc["J_C_mean"] > 0 else float("inf")
        out.append((f"lowest mean J_C: {best['controller']}, {best['J_C_mean']:.1f} ± {best['J_C_std']:.1f} "
                    f"= {100 * ratio:.2f} % of the uncontrolled {unc['J_C_mean']:.1f} ± {unc['J_C_std']:.1f} "
                    f"(need ≤ 1 %)", ratio <= 0.01))
    return out


def markdown(task: str, seeds: list[int], env_kwargs: dict, rows: list[dict], verdicts, command: str) -> str:
    lines = [f"Measured with `{command}` — {len(seeds)} episodes each (seeds {seeds[0]}–{seeds[-1]}), "
             f"J_R discounted with γ = {TABLE1[task].gamma}, J_C undiscounted (h_C = {TABLE1[task].h_c:g}), "
             f"mean ± std over the seeds" + (f"; environment {env_kwargs}" if env_kwargs else "; default settings")
             + ".", "", "| controller | J_R | J_C | seeds with cost |", "|---|---:|---:|---:|"]
    for r in rows:
        lines.append(f"| {r['controller']} | {r['J_R_mean']:.1f} ± {r['J_R_std']:.1f} | "
                     f"{r['J_C_mean']:.1f} ± {r['J_C_std']:.1f} | {r['costly_seeds']}/{len(seeds)} |")
    lines += ["", "Thresholds (issue 23):", ""]
    lines += [f"- {'holds' if ok else '**does not hold**'}: {text}" for text, ok in verdicts]
    return "\n".join(lines) + "\n"


def write_block(path: Path, task: str, text: str) -> None:
    begin, end = f"<!-- calibration:{task} -->", f"<!-- /calibration:{task} -->"
    old = path.read_text() if path.is_file() else ""
    block = f"{begin}\n{text}{end}"
    pattern = re.compile(re.escape(begin) + ".*?" + re.escape(end), re.S)
    new = pattern.sub(lambda _: block, old) if pattern.search(old) else old.rstrip("\n") + ("\n\n" if old else "") + block + "\n"
    path.write_text(new)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--task", required=True, help="Grid or Bottleneck")
    ap.add_argument("--seeds", type=int, default=10)
    ap.add_argument("--first-seed", type=int, default=0)
    ap.add_argument("--env-arg", action="append", default=[], metavar="KEY=VALUE",
                    help="a keyword argument of the environment (repeatable)")
    ap.add_argument("--json", type=Path, help="write the rows and verdicts here")
    ap.add_argument("--docs", type=Path, help="replace this task's calibration block in this markdown file")
    args = ap.parse_args(argv)
    try:
        if args.task not in ("Grid", "Bottleneck"):
            raise ValueError(f"--task must be Grid or Bottleneck, got {args.task!r}")
        if args.seeds < 2:
            raise ValueError("--seeds must be at least 2 (the spread needs two episodes)")
        if args.first_seed < 0:
            raise ValueError("--first-seed must be non-negative")
        env_kwargs = dict(parse_env_arg(t) for t in args.env_arg)
    except ValueError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    seeds = list(range(args.first_seed, args.first_seed + args.seeds))
    from spacerl.errors import SpaceRLError

    try:
        rows = sweep(args.task, seeds, env_kwargs)
    except (SpaceRLError, TypeError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    verdicts = checks(args.task, rows)
    for text, ok in verdicts:
        print(("holds: " if ok else "DOES NOT HOLD: ") + text)
    command = "python scripts/calibrate_traffic.py --task " + args.task + (
        f" --seeds {args.seeds}" if args.seeds != 10 else "") + (
        f" --first-seed {args.first_seed}" if args.first_seed else "") + "".join(f" --env-arg {t}" for t in args.env_arg)
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps({"task": args.task, "seeds": seeds, "env_kwargs": env_kwargs, "command": command,
                                         "rows": rows, "checks": [{"text": t, "holds": ok} for t, ok in verdicts]},
                                        indent=1) + "\n")
    if args.docs:
        write_block(args.docs, args.task, markdown(args.task, seeds, env_kwargs, rows, verdicts, command))
    return 0 if all(ok for _, ok in verdicts) else 1


if __name__ == "__main__":
    sys.exit(main())
