#!/bin/bash
# Learning evidence on the traffic tasks' new settings (issue 23): TRPO and PCPO, 3 seeds each,
# Grid at Table 1's budget (200 updates x 10,000 samples), Bottleneck at the study budget
# (300 x 5,000). Each run goes through cpuslot (one run per call). The settings are passed
# explicitly (they are the environments' defaults since this directory's first commit), so that
# each run's config.json says what it ran with.
#   results/traffic/run_traffic.sh CHAIN   (CHAIN: a list of "Task:algo:seed" items)
set -u
cd "$(dirname "$0")/../.."
. .venv/bin/activate
export OMP_NUM_THREADS=1
GRID_ARGS="--env-arg inflow=700 --env-arg side_inflow=150 --env-arg departures=random"
BN_ARGS="--env-arg inflow=1600 --env-arg car_following=idm --env-arg av_start_speed=10"
for item in "$@"; do
  IFS=: read -r task algo seed <<<"$item"
  if [ "$task" = Grid ]; then budget="--updates 200 --batch-size 10000"; args=$GRID_ARGS
  else budget="--updates 300 --batch-size 5000"; args=$BN_ARGS; fi
  out=results/traffic/$task-$algo-s$seed
  if [ -f "$out/progress.csv" ] && [ -f "$out/policy.safetensors" ]; then echo "done: $out"; continue; fi
  echo "$(date -u +%H:%M) start $out"
  cpuslot spacerl train --task "$task" --algo "$algo" $budget --seed "$seed" $args \
    --set torch_threads=1 --no-tensorboard --no-progress --out "$out" > "/tmp/traffic-$task-$algo-s$seed.log" 2>&1
  echo "$(date -u +%H:%M) end $out rc=$?"
done
