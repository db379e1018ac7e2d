"""How much of a grid script is left: each stage's runs (done, started, new) and the core-hours left
at the seconds per update measured in its output directory.

    python scripts/grid_left.py results/run_study.sh [STAGE ...]

The script runs with STUDY_ECHO=1, which prints its experiments instead of running them; each
experiment's runs are expanded as ``spacerl experiment ... --dry-run`` expands them, and a run that
several stages share is counted once, at the first. The stages that run what issue 28's selection
picks (``pick`` in run_study.sh) count three stand-in candidates (``STUDY_PICK``) while the selection
has not run: the same number of runs as the picks will be. The estimate is each run's remaining
updates times a measured seconds per update (spacerl/experiments/left.py): the machine and load
of the sessions that measured them, nothing more.
"""

from __future__ import annotations

import argparse
import os
import re
import shlex
import subprocess
import sys
from pathlib import Path

from spacerl.cli import build_parser
from spacerl.experiments.cli import planned_specs
from spacerl.experiments.left import measured_seconds, runs_left

#: stand-ins for the candidates the selection will pick: three not yet run anywhere in the study
STAND_INS = "sigma,mean_kl,kl_cap"


def _error(message: str) -> int:
    print(f"error: {message}", file=sys.stderr)
    return 2


def stage_experiments(script: Path, stages: list[str]) -> list[tuple[str, list[str]]]:
    """(stage, experiment argument list) in the order the script runs them."""
    env = {**os.environ, "STUDY_ECHO": "1", "STUDY_PICK": os.environ.get("STUDY_PICK", STAND_INS)}
    done = subprocess.run(["bash", str(script), *stages], capture_output=True, text=True, env=env, timeout=300)
    if done.returncode != 0:
        last = (done.stderr.strip().splitlines() or ["no message"])[-1]
        raise SystemExit(_error(f"{script} {' '.join(stages)} failed: {last.removeprefix('error: ')}"))
    out, stage = [], "?"
    for line in done.stdout.splitlines():
        found = re.search(r"chain \d+: stage (\S+)$", line)
        if found:
            stage = found.group(1)
        elif line.startswith("experiment "):
            out.append((stage, shlex.split(line)))
    return out


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("script", type=Path)
    p.add_argument("stages", nargs="*")
    args = p.parse_args()
    if not args.script.is_file():
        return _error(f"no grid script {args.script}")
    parser = build_parser()
    seen: set[str] = set()
    per_stage: dict[str, list] = {}
    measured: dict[Path, dict] = {}
    for stage, argv in stage_experiments(args.script, args.stages):
        parsed = parser.parse_args(argv)
        specs = [s for rid, s in planned_specs(parsed).items() if rid not in seen]
        seen.update(s.run_id for s in specs)
        out = Path(parsed.out)
        if out not in measured:
            measured[out] = measured_seconds(out / "runs")
        per_stage.setdefault(stage, []).extend(runs_left(out, specs, measured[out]))
    total_h, unknown = 0.0, 0
    print("| stage | runs | done | started | new | core-hours left |")
    print("|---|---:|---:|---:|---:|---:|")
    for stage, left in per_stage.items():
        todo = [r for r in left if r.status != "done"]
        hours = sum(r.seconds for r in todo if r.seconds is not None) / 3600
        missing = sum(r.seconds is None for r in todo)
        total_h += hours
        unknown += missing
        counts = [sum(r.status == k for r in left) for k in ("done", "partial", "new")]
        note = f" (+{missing} unmeasured)" if missing else ""
        print(f"| {stage} | {len(left)} | {counts[0]} | {counts[1]} | {counts[2]} | {hours:.1f}{note} |")
    print(f"\nabout {total_h:.1f} core-hours left ({total_h / 2:.1f} hours at two runs at a time)"
          + (f"; {unknown} runs have no measurement to estimate from" if unknown else ""))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
