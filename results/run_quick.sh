#!/usr/bin/env bash
# The commands that produced results/quick (the quick budget: 100 updates of 10,000 samples,
# 5 seeds, both point tasks). Figures share run directories in results/quick/runs; Table 2 is
# timed last with one run at a time so that runs do not compete for the cores.
set -euo pipefail
cd "$(dirname "$0")/.."
for fig in fig10 fig11 fig12 fig13 fig14 fig15; do
  spacerl experiment "$fig" --tasks PointCircle,PointGather --seeds 5 --budget quick --out results/quick
done
spacerl experiment table2 --tasks PointCircle,PointGather --seeds 5 --out results/quick --workers 1
