#!/usr/bin/env bash
# Make the ants' first, trained baseline policies (docs/specification.md §4: cost, reward, near), which
# ship as builtin:{cost,reward,near}-v1 in spacerl/data/baselines (TASK-KIND-v1.safetensors), with the
# budgets recorded in docs/baselines.md (updates of 20,000 samples, seed 0, measured on 200 fresh
# episodes). They stood still; the ants' builtin:cost/reward/near are now a hand-made gait
# (scripts/make_ant_gait_baselines.py), which this script does not touch.
# Usage: bash scripts/make_ant_baselines.sh [RUNS_DIR] [EXTRA_UPDATES]
#   RUNS_DIR (default runs/ant-baselines) keeps each training run; running the script again
#   resumes them, and EXTRA_UPDATES (default 0) adds that many updates to every budget, so the
#   baselines can be trained further across sessions (a resumed run equals an uninterrupted one).
# torch runs on one thread (OMP_NUM_THREADS=1): with its default two threads, the policy calls
# of the sampler wait on each other for milliseconds on a busy 2-core machine (docs/benchmarks.md).
set -euo pipefail
cd "$(dirname "$0")/.."
RUNS=${1:-runs/ant-baselines}
EXTRA=${2:-0}
OUT=spacerl/data/baselines
mkdir -p "$OUT" "$RUNS"
export OMP_NUM_THREADS=1
# task kind updates
while read -r task kind updates; do
  spacerl baseline train --task "$task" --kind "$kind" --updates $((updates + EXTRA)) --batch-size 20000 \
    --seed 0 --eval-episodes 200 --no-progress --run-dir "$RUNS/$task-$kind" --out "$OUT/$task-$kind-v1.safetensors"
done <<'BUDGETS'
AntCircle cost 400
AntCircle near 250
AntCircle reward 60
AntGather cost 250
AntGather reward 250
AntGather near 250
BUDGETS
