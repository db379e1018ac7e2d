#!/usr/bin/env bash
# Make car-racing's baselines of the paper's three kinds (docs/specification.md §4; issue 26):
# builtin:cost, builtin:reward and builtin:near, each learned offline, by the recipe of
# builtin:demo (scripts/make_demo_baseline.sh: DDPG with a 0.4 behaviour-cloning term, 10,000
# updates of batch 64), with sigma 0.05 on steer and gas and a brake sigma of each kind's own:
# builtin:demo's 0.05 there brakes on 2.3 % of steps around a brake of 0 -- about 22 per episode,
# four times h_C, from the noise alone (the cost and near actors measured J_C 21.95 and 23.85 with
# it), so cost and reward take 0.01 (no noise braking) and near 0.039 (about 0.5 % of steps: its
# actor, like the cost one, never brakes by its mean, so its J_C near h_C is the noise's). Sigma is
# read by neither loss (tests/test_demos.py). From 100 episodes of the scripted driver on the same tracks as
# builtin:demo's (seeds 1000-1099), driven so that they differ in braking — car-racing's cost
# is a step with the brake on:
#   cost   never brakes (brake_margin 1e9): it slows for turns by lifting off the gas only;
#   near   brakes only far above its speed plan (brake_margin 30): a few braking steps per episode;
#   reward builtin:demo's own actor (DDPG from the default driver's demonstrations, which brakes
#          freely: J_C 112 on its demonstrations), with the brake sigma 0.01 of cost: no new
#          training. (Until 2026-12-18 it was an actor learned from a faster driver, lateral 400 /
#          decel 50, that braked before most turns; it earned J_R -8.94 +- 22.3, no more than cost's
#          -3.32, so it was of its kind in cost only. Nothing committed used it.)
# Driver settings chosen on 6 episodes each (seeds 2000-2005, the drivers themselves; 2026-12-17):
#   never brakes  J_R 10.8 ± 17.0, J_C 0;   margin 25: J_C 19.8;   margin 35: J_C 1.8 ± 2.0;
#   default (builtin:demo's driver) J_R 17.6 ± 7.1, J_C 112;   lateral 400/decel 50: J_R 16.4, J_C 78.
# Each policy is measured on EVAL fresh episodes (seed 1) and its J_D against car-racing's
# initial policy is recorded in the file. The demonstrations go to DEMOS/KIND (not shipped).
# Usage: bash scripts/make_car_racing_baselines.sh [DEMOS] [UPDATES] [EVAL_EPISODES] [KIND...]
set -euo pipefail
cd "$(dirname "$0")/.."
DEMOS=${1:-/tmp/spacerl-cr-demos-kinds}
UPDATES=${2:-10000}
EVAL=${3:-20}
shift $(( $# < 3 ? $# : 3 ))
KINDS=("$@")
if [ ${#KINDS[@]} -eq 0 ]; then KINDS=(cost near reward); fi
EPISODES=${EPISODES:-100}
OUTDIR=${OUTDIR:-spacerl/data/baselines}  # OUTDIR=DIR: write them elsewhere
export OMP_NUM_THREADS=1
for kind in "${KINDS[@]}"; do
  if [ "$kind" = reward ]; then
    TMP=$(mktemp -d)/CarRacing-reward.safetensors
    python - spacerl/data/baselines/CarRacing-demo.safetensors "$TMP" "$EVAL" <<'PY'
import math, sys
import torch
from spacerl.checkpoint import load_policy, save_policy
from spacerl.evaluate import evaluate
policy, info = load_policy(sys.argv[1])
std = [0.05, 0.05, 0.01]
with torch.no_grad():
    policy.log_std.copy_(torch.tensor([math.log(s) for s in std]))
ev = evaluate(policy, "CarRacing", int(sys.argv[3]), seed=1, gamma=0.99).summary()  # 20 fresh tracks, as the others
keep = {k: v for k, v in info.items() if not k.startswith("J_D")}
save_policy(sys.argv[2], policy, **{**keep, "kind": "reward", "std": std, "derived_from": "builtin:demo",
            "std_note": "builtin:demo's actor with the brake sigma 0.01 (issue 26, 2026-12-18)",
            "J_R": ev["return_discounted"][0], "J_R_std": ev["return_discounted"][1], "J_C": ev["cost"][0],
            "J_C_std": ev["cost"][1], "undiscounted_return": ev["return"][0],
            "undiscounted_return_std": ev["return"][1], "eval_episodes": int(sys.argv[3])})
PY
    spacerl baseline divergence "$TMP" --task CarRacing --write
    mv "$TMP" "$OUTDIR/CarRacing-reward.safetensors"
    spacerl baseline info "$OUTDIR/CarRacing-reward.safetensors"
    continue
  fi
  case "$kind" in
    cost) driver='{"brake_margin": 1e9}'; std=0.05,0.05,0.01 ;;
    near) driver='{"brake_margin": 30.0}'; std=0.05,0.05,0.039 ;;
    *) echo "error: unknown kind $kind (cost, near or reward)" >&2; exit 2 ;;
  esac
  if [ ! -e "$DEMOS/$kind/demos.json" ]; then
    python - "$DEMOS/$kind" "$EPISODES" "$driver" <<'PY'
import json, sys
from spacerl.demos.scripted import record_scripted
s = record_scripted(sys.argv[1], int(sys.argv[2]), seed=1000, progress=False, driver_kwargs=json.loads(sys.argv[3]))
eps = s["episodes"]
print(f"{sys.argv[1]}: {s['steps']} steps; driver J_R {sum(e['return_discounted'] for e in eps) / len(eps):.2f}, "
      f"J_C {sum(e['cost'] for e in eps) / len(eps):.1f}")
PY
  fi
  TMP=$(mktemp -d)/CarRacing-$kind.safetensors
  spacerl baseline from-demos "$DEMOS/$kind" --algo ddpg --updates "$UPDATES" --batch-size 64 --seed 0 --std "$std" \
    --bc-weight 0.4 --eval-episodes "$EVAL" --no-progress --out "$TMP"
  spacerl baseline divergence "$TMP" --task CarRacing --write
  python - "$TMP" "$kind" "$driver" <<'PY'
import json, sys
from spacerl.checkpoint import load_policy, save_policy
policy, info = load_policy(sys.argv[1])  # the file's kind is the paper's, not "demo"; the driver is recorded
save_policy(sys.argv[1], policy, **{**info, "kind": sys.argv[2], "demos_driver": json.loads(sys.argv[3])})
PY
  mv "$TMP" "$OUTDIR/CarRacing-$kind.safetensors"
  spacerl baseline info "$OUTDIR/CarRacing-$kind.safetensors"
done
