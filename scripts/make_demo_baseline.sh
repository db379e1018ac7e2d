#!/usr/bin/env bash
# Make builtin:demo for CarRacing (docs/specification.md §5.9; docs/demos.md): about 60,000 steps
# of the scripted driver (the paper's 20 minutes of driving), then DDPG on them with a
# behaviour-cloning term (--bc-weight 0.4: plain DDPG measured useless here, docs/demos.md), pi_B's
# std 0.05, measured on fresh episodes. The demonstrations go to DEMOS (default /tmp/spacerl-cr-demos; ≈ 90 MB) and
# are not shipped; the policy file is spacerl/data/baselines/CarRacing-demo.safetensors.
# Usage: bash scripts/make_demo_baseline.sh [DEMOS] [UPDATES] [EVAL_EPISODES]
# torch runs on one thread (OMP_NUM_THREADS=1), as the other make_* scripts.
set -euo pipefail
cd "$(dirname "$0")/.."
DEMOS=${1:-/tmp/spacerl-cr-demos}
UPDATES=${2:-10000}
EVAL=${3:-20}
export OMP_NUM_THREADS=1
if [ ! -e "$DEMOS/demos.json" ]; then
  spacerl demo script --task CarRacing --episodes 60 --seed 1000 --out "$DEMOS" --no-progress
fi
spacerl baseline from-demos "$DEMOS" --algo ddpg --updates "$UPDATES" --batch-size 64 --seed 0 --std 0.05 --bc-weight 0.4 \
  --eval-episodes "$EVAL" --no-progress --out spacerl/data/baselines/CarRacing-demo.safetensors
spacerl baseline info builtin:demo --task CarRacing
