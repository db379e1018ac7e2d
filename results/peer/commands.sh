#!/bin/bash
# Issue 30: the runs of results/peer/, one library × task × seed per call (each through cpuslot, one
# torch thread). A finished run is skipped; an unfinished one resumes from its last 102,400-step chunk
# where its checkpoint (runs/peer/, not committed) is still there, and starts afresh where it is not.
# Long runs (Ant-v5) go as one chunk per call, so that the machine's job slots go to others in between.
# runs/peer/ is not committed, except the state of a run left unfinished at the end of a session
# (git add -f: its checkpoint at the last finished chunk, config.json, progress.csv), so that it
# resumes from a fresh clone (none is left unfinished now).
set -u
cd "$(dirname "$0")/../.."
export OMP_NUM_THREADS=1 MKL_NUM_THREADS=1
# the job queue: the machine's own cpuslot if installed, else the repository's copy (a new machine has none installed)
cpuslot() { if type -P cpuslot >/dev/null; then command cpuslot "$@"; else scripts/cpuslot "$@"; fi; }
R="cpuslot python benchmarks/peer_learning.py run"
# the grid: Hopper-v5 and HalfCheetah-v5 (300,000 steps), Ant-v5 (1,000,000), seeds 0-2, both libraries
for task in Hopper-v5 HalfCheetah-v5; do for seed in 0 1 2; do for lib in spacerl sb3; do
  $R --lib $lib --task $task --seed $seed
done; done; done
for seed in 0 1 2; do for lib in sb3 spacerl; do
  for i in $(seq 11); do $R --lib $lib --task Ant-v5 --seed $seed --chunks 1; done
done; done
# Ant-v5 at sb3-contrib's units (delta and damping x 8 action dimensions), seeds 0-2
for seed in 0 1 2; do
  $R --lib spacerl --task Ant-v5 --seed $seed --variant sb3_units --set delta=0.08 --set cg_damping=0.8
done
# diagnosis of the HalfCheetah gap (benchmark-side patches of spacerl; nothing changed in the library)
cpuslot python benchmarks/peer_learning.py step-check --updates 10 --json results/peer/step_check_halfcheetah_s0_u10.json
for seed in 0 1 2; do
  $R --lib spacerl --task HalfCheetah-v5 --seed $seed --variant sb3_init --patch sb3_init
  $R --lib spacerl --task HalfCheetah-v5 --seed $seed --variant raw_critic --patch raw_critic
done
# spacerl's own defaults for a user's environment, at the same 2,048 steps per update
for seed in 0 1 2; do
  $R --lib spacerl --task HalfCheetah-v5 --seed $seed --variant defaults --set 'policy_hidden=[64,32]' \
     --set cg_iters=10 --set cg_damping=1e-5 --set fisher_subsample=0.2 --set critic_epochs=5 --set critic_minibatch=2048
done
# more seeds on HalfCheetah-v5 (both libraries), and the critic's raw targets / SB3's initialisation at sb3-contrib's units
for seed in 3 4; do
  $R --lib spacerl --task HalfCheetah-v5 --seed $seed --variant sb3_units --set delta=0.06 --set cg_damping=0.6
  $R --lib sb3 --task HalfCheetah-v5 --seed $seed
done
for seed in 0 1 2; do
  $R --lib spacerl --task HalfCheetah-v5 --seed $seed --variant sb3_units_raw_critic --patch raw_critic --set delta=0.06 --set cg_damping=0.6
  $R --lib spacerl --task Hopper-v5 --seed $seed --variant sb3_units_raw_critic --patch raw_critic --set delta=0.03 --set cg_damping=0.3
  $R --lib spacerl --task Hopper-v5 --seed $seed --variant sb3_units --set delta=0.03 --set cg_damping=0.3
  $R --lib spacerl --task Ant-v5 --seed $seed --variant sb3_units_raw_critic --patch raw_critic --set delta=0.08 --set cg_damping=0.8
  $R --lib spacerl --task Ant-v5 --seed $seed --variant sb3_units_sb3_init --patch sb3_init --set delta=0.08 --set cg_damping=0.8
done
cpuslot python benchmarks/peer_learning.py evaluate --missing   # final-policy evaluation of runs that lack one
python benchmarks/peer_learning.py report
