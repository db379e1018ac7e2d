#!/usr/bin/env bash
# Make builtin:demo for CarRacing (docs/specification.md §5.9; docs/demos.md): about 65,000 steps
# of the scripted driver (100 episodes, seeds 1000-1099; the paper: 20 minutes of driving, ≈ 60,000
# steps), then DDPG on them with a behaviour-cloning term (--bc-weight 0.4: plain DDPG measured
# useless here, docs/demos.md), pi_B's std 0.05, measured on fresh episodes (seed 1, tracks other
# than the demonstrations'), and its J_D against car-racing's initial policy recorded in the file.
# The demonstrations go to DEMOS (default /tmp/spacerl-cr-demos-v2; ≈ 100 MB) and are not shipped;
# the policy file is written to /tmp first and then moved to
# spacerl/data/baselines/CarRacing-demo.safetensors, so runs using builtin:demo meanwhile never see
# half a file. builtin:demo-v1 (CarRacing-demo-v1.safetensors) is the first version: this script at
# commit 3f80ab1 (60 episodes of the first driver, seeds 1000-1059).
# Usage: bash scripts/make_demo_baseline.sh [DEMOS] [UPDATES] [EVAL_EPISODES] [EPISODES]
# torch runs on one thread (OMP_NUM_THREADS=1), as the other make_* scripts.
set -euo pipefail
cd "$(dirname "$0")/.."
DEMOS=${1:-/tmp/spacerl-cr-demos-v2}
UPDATES=${2:-10000}
EVAL=${3:-20}
EPISODES=${4:-100}
OUT=${OUT:-spacerl/data/baselines/CarRacing-demo.safetensors}  # OUT=FILE: write it elsewhere
TMP=$(mktemp -d)/CarRacing-demo.safetensors
export OMP_NUM_THREADS=1
if [ ! -e "$DEMOS/demos.json" ]; then
  spacerl demo script --task CarRacing --episodes "$EPISODES" --seed 1000 --out "$DEMOS" --no-progress
fi
spacerl baseline from-demos "$DEMOS" --algo ddpg --updates "$UPDATES" --batch-size 64 --seed 0 --std 0.05 --bc-weight 0.4 \
  --eval-episodes "$EVAL" --no-progress --out "$TMP"
spacerl baseline divergence "$TMP" --task CarRacing --write
mv "$TMP" "$OUT"
spacerl baseline info "$OUT"
