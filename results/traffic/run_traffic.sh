#!/bin/bash
# Learning evidence on the traffic tasks' new settings (issue 23): TRPO and PCPO, 3 seeds each,
# Grid at Table 1's budget (200 updates x 10,000 samples), Bottleneck at the study budget
# (300 x 5,000). Each run goes through cpuslot (one run per call). The settings are passed
# explicitly (they are the environments' defaults since this directory's first commit), so that
# each run's config.json says what it ran with.
#   results/traffic/run_traffic.sh CHAIN   (CHAIN: a list of "Task:algo:seed" items)
# With SPACERL_SNAPSHOT=DIR the runs import spacerl from DIR (here: `git archive` of the commit
# named in results/traffic/README.md), so that edits in a shared working tree cannot break them.
set -u
cd "$(dirname "$0")/../.."
. .venv/bin/activate
export OMP_NUM_THREADS=1
# the job queue: the machine's own cpuslot if installed, else the repository's copy (a new machine has none installed)
cpuslot() { if type -P cpuslot >/dev/null; then command cpuslot "$@"; else scripts/cpuslot "$@"; fi; }
if [ -n "${SPACERL_SNAPSHOT:-}" ]; then export PYTHONPATH="$SPACERL_SNAPSHOT"; fi
GRID_ARGS="--env-arg inflow=700 --env-arg side_inflow=150 --env-arg departures=random"
BN_ARGS="--env-arg inflow=1600 --env-arg car_following=idm --env-arg av_start_speed=10"
for item in "$@"; do
  IFS=: read -r task algo seed <<<"$item"
  if [ "$task" = Grid ]; then budget="--updates 200 --batch-size 10000"; args=$GRID_ARGS
  else budget="--updates 300 --batch-size 5000"; args=$BN_ARGS; fi
  out=results/traffic/$task-$algo-s$seed
  if [ -f "$out/progress.csv" ] && [ -f "$out/policy.safetensors" ]; then echo "done: $out"; continue; fi
  echo "$(date -u +%H:%M) start $out"
  if [ -f "$out/checkpoint.safetensors" ]; then  # an interrupted run: resume it (it equals an uninterrupted one)
    updates=${budget#--updates }; updates=${updates%% *}
    cpuslot python -m spacerl.cli train --resume "$out" --updates "$updates" --no-progress \
      >> "/tmp/traffic-$task-$algo-s$seed.log" 2>&1
  else
    cpuslot python -m spacerl.cli train --task "$task" --algo "$algo" $budget --seed "$seed" $args \
      --set torch_threads=1 --no-tensorboard --no-progress --out "$out" > "/tmp/traffic-$task-$algo-s$seed.log" 2>&1
  fi
  rc=$?
  echo "$(date -u +%H:%M) end $out rc=$rc"
done
