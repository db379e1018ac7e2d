#!/usr/bin/env bash
# Re-make the baseline policies shipped in spacerl/data/baselines (docs/specification.md §4: cost, reward, near).
# Usage: bash scripts/make_builtin_baselines.sh [UPDATES] [BATCH]
set -euo pipefail
cd "$(dirname "$0")/.."
UPDATES=${1:-150}
BATCH=${2:-20000}
OUT=spacerl/data/baselines
mkdir -p "$OUT"
for task in PointCircle PointGather; do
  for kind in cost reward near; do
    spacerl baseline train --task "$task" --kind "$kind" --updates "$UPDATES" --batch-size "$BATCH" \
      --seed 0 --no-progress --out "$OUT/$task-$kind.safetensors"
  done
done
