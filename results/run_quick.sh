#!/usr/bin/env bash
# The commands that produced results/quick and results/table2. Every command is resumable:
# finished runs are skipped, interrupted ones resumed, so re-running this script continues
# where it stopped. Figures share run directories in results/quick/runs; Table 2 is timed
# with one run at a time so that runs do not compete for the cores.
set -euo pipefail
cd "$(dirname "$0")/.."
# the point tasks at the quick budget (100 updates of 10,000 samples), 5 seeds
for fig in fig10 fig11 fig12 fig13 fig14 fig15; do
  spacerl experiment "$fig" --tasks PointCircle,PointGather --seeds 5 --budget quick --out results/quick
done
spacerl experiment table2 --tasks PointCircle,PointGather --seeds 5 --out results/quick --workers 1
# ant circle at its quick budget (150 updates of 10,000 samples), 5 seeds: fig12, fig11 and fig14 so far
spacerl experiment fig12 --tasks AntCircle --seeds 5 --budget quick --out results/quick --workers 2
spacerl experiment fig11 --tasks AntCircle --seeds 5 --budget quick --out results/quick --workers 2
spacerl experiment fig14 --tasks AntCircle --seeds 5 --budget quick --out results/quick --workers 2
# the traffic tasks' fig14 (KL vs 2-norm projection) and ant gather's fig11, at their quick budgets
spacerl experiment fig14 --tasks Grid --seeds 5 --budget quick --out results/quick --workers 2
spacerl experiment fig14 --tasks Bottleneck --seeds 5 --budget quick --out results/quick --workers 2
spacerl experiment fig11 --tasks AntGather --seeds 5 --budget quick --out results/quick --workers 2
spacerl experiment fig12 --tasks AntGather --seeds 5 --budget quick --out results/quick --workers 2
spacerl experiment fig14 --tasks AntGather --seeds 5 --budget quick --out results/quick --workers 2
# fig10's SPACE and PCPO on the five new tasks (the main paper's averages and car-racing's
# "3x fewer at reward 40" compare SPACE with PCPO); car-racing first, the slowest per run
for task in CarRacing AntGather AntCircle Bottleneck Grid; do
  spacerl experiment fig10 --tasks "$task" --methods space,pcpo --seeds 5 --budget quick --out results/quick --workers 2
done
# car-racing's fig11 (only pi_B^demo ships: fig10's SPACE runs) and fig15; ant gather's fig13, fig15 and the rest of fig10
spacerl experiment fig11 --tasks CarRacing --seeds 5 --budget quick --out results/quick --workers 2
spacerl experiment fig15 --tasks CarRacing --seeds 5 --budget quick --out results/quick --workers 2
spacerl experiment fig13 --tasks AntGather --seeds 5 --budget quick --out results/quick --workers 2
spacerl experiment fig15 --tasks AntGather --seeds 5 --budget quick --out results/quick --workers 2
spacerl experiment fig10 --tasks AntGather --seeds 5 --budget quick --out results/quick --workers 2
# the ant and traffic tasks' remaining figures, cheapest first (2026-12-14, second session)
spacerl experiment fig12 --tasks Bottleneck --seeds 5 --budget quick --out results/quick --workers 2
spacerl experiment fig15 --tasks AntCircle --seeds 5 --budget quick --out results/quick --workers 2
spacerl experiment fig11 --tasks Bottleneck --seeds 5 --budget quick --out results/quick --workers 2
spacerl experiment fig12 --tasks Grid --seeds 5 --budget quick --out results/quick --workers 2
spacerl experiment fig13 --tasks AntCircle --seeds 5 --budget quick --out results/quick --workers 2
spacerl experiment fig15 --tasks Bottleneck --seeds 5 --budget quick --out results/quick --workers 2
spacerl experiment fig13 --tasks Bottleneck --seeds 5 --budget quick --out results/quick --workers 2
spacerl experiment fig11 --tasks Grid --seeds 5 --budget quick --out results/quick --workers 2
spacerl experiment fig10 --tasks AntGather --seeds 5 --budget quick --out results/quick --workers 2
spacerl experiment fig15 --tasks Grid --seeds 3 --budget quick --out results/quick --workers 2
spacerl experiment fig14 --tasks CarRacing --seeds 5 --budget quick --out results/quick --workers 2
# Table 2 on all seven tasks: 1 seed, 3 updates per run at Table 1's batch sizes
spacerl experiment table2 --tasks all --seeds 1 --updates 3 --out results/table2 --workers 1
# issue 12's remainder (2026-12-14, third session), in this order: the grid's fig15 seeds 3-4,
# fig10's other methods on ant circle and the bottleneck, the grid's fig13 and fig10 (its d-
# variants are fig13's runs), then car-racing's fig10, fig12 and fig13 (all but car-racing's fig12
# and fig13 ran; those two are not run yet)
spacerl experiment fig15 --tasks Grid --seeds 5 --budget quick --out results/quick --workers 2
for task in AntCircle Bottleneck; do
  spacerl experiment fig10 --tasks "$task" --seeds 5 --budget quick --out results/quick --workers 2
done
spacerl experiment fig13 --tasks Grid --seeds 5 --budget quick --out results/quick --workers 2
spacerl experiment fig10 --tasks Grid --seeds 5 --budget quick --out results/quick --workers 2
for fig in fig10 fig12 fig13; do
  spacerl experiment "$fig" --tasks CarRacing --seeds 5 --budget quick --out results/quick --workers 2
done
python scripts/claims.py results/quick > results/quick/claims.md
