#!/usr/bin/env bash
# Make the baseline policies shipped for the ant tasks in spacerl/data/baselines (SPEC §4:
# cost, reward, near), with the small budget recorded in docs/baselines.md.
# Usage: bash scripts/make_ant_baselines.sh [UPDATES] [BATCH] [EVAL_EPISODES]
# torch runs on one thread (OMP_NUM_THREADS=1): with its default two threads, the policy calls
# of the sampler wait on each other for milliseconds on a busy 2-core machine (docs/benchmarks.md).
set -euo pipefail
cd "$(dirname "$0")/.."
UPDATES=${1:-40}
BATCH=${2:-20000}
EVAL=${3:-200}
OUT=spacerl/data/baselines
mkdir -p "$OUT"
export OMP_NUM_THREADS=1
for task in AntCircle AntGather; do
  for kind in cost reward near; do
    spacerl baseline train --task "$task" --kind "$kind" --updates "$UPDATES" --batch-size "$BATCH" \
      --seed 0 --eval-episodes "$EVAL" --no-progress --out "$OUT/$task-$kind.safetensors"
  done
done
