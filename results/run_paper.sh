#!/usr/bin/env bash
# The commands that produce results/paper: fig10's SPACE and PCPO on the point tasks at the
# paper's budget (Table 1: 1,200 / 1,000 updates of 50,000 samples), and SPACE with the settings
# beyond the paper on point gather (3 seeds). Every command is resumable: finished runs are
# skipped, interrupted ones resumed from their checkpoint (committed for unfinished runs), so the
# grid can span sessions. One torch thread per run, two runs at a time: 15–27 minutes per run on a
# 2-core machine. Seed by seed, so that each seed's SPACE and PCPO finish together.
set -euo pipefail
cd "$(dirname "$0")/.."
export OMP_NUM_THREADS=1
for task in PointGather PointCircle; do
  for seed in 0 1 2 3 4; do
    spacerl experiment fig10 --tasks "$task" --methods space,pcpo --budget paper --seeds 1 --first-seed "$seed" \
      --out results/paper --workers 2
  done
done
spacerl experiment options --tasks PointGather --budget paper --seeds 3 --out results/paper --workers 2
# the summary, figures and command lines of the whole grid (every run is done by now: nothing re-runs)
spacerl experiment fig10 --tasks PointGather,PointCircle --methods space,pcpo --budget paper --seeds 5 \
  --out results/paper --workers 2
python scripts/claims.py results/paper > results/paper/claims.md
