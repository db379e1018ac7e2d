#!/usr/bin/env bash
# The traffic part of results/quick again, on the traffic tasks' settings of issue 23 (docs/traffic.md:
# the grid's main roads and side streets with random departures, the bottleneck's IDM drivers at
# 1,600 veh/h), into results/quick-traffic: fig10-fig15 at the quick budgets, 5 seeds. The runs in
# results/quick stay as they ran, on the first settings (their own run ids; results/RESULTS.md).
# Resumable, two runs at a time at one torch thread, from a snapshot with SPACERL_SNAPSHOT=DIR:
# results/chains.sh.
#   bash results/run_quick_traffic.sh [STAGE...]   (default: bottleneck grid; the bottleneck's 75
#   runs of 20 updates of 10,000 samples, the grid's 75 of 50 updates of 2,000)
source "$(dirname "$0")/chains.sh"
W="--workers 1 --budget quick --seeds 5 --out results/quick-traffic"
figures() { local f; for f in fig10 fig11 fig12 fig13 fig14 fig15; do $E "$f" --tasks "$1" $W; done; }
stage() {
  case "$1" in
    bottleneck) figures Bottleneck ;;
    grid) figures Grid ;;
    *) echo "error: unknown stage $1" >&2; return 2 ;;
  esac
}
run_stages "bottleneck grid" "bottleneck grid" "$@"
