# The machinery of the resumable grid scripts (results/run_study.sh, results/run_quick_traffic.sh);
# sourced by them, not run. A script defines stage() (one case per stage name, each a list of
# experiments run with $E) and ends with `run_stages "DEFAULT STAGES" "KNOWN STAGES" "$@"`.
#
# Every experiment is resumable: finished runs are skipped, interrupted ones resumed from their
# committed checkpoints, so re-running a script on any machine continues where it stopped. Two
# runs at a time, one torch thread each: CHAINS (default 2) copies of the stage list run side by
# side (SPREAD_STAGES first on chain 1 and last on the others, below), each experiment with one worker, and share the grid through the runs' lock files (a chain
# skips a run the other holds and goes on; the chain that finishes an experiment last writes its
# complete figure), so that no core idles at the end of an experiment with an odd number of runs.
# Each experiment goes through cpuslot (the machine's job queue, or scripts/cpuslot). With
# SPACERL_SNAPSHOT=DIR the runs import spacerl from DIR (`git archive` of a commit), so that edits
# in a working tree cannot change a grid half-way (python -P: `python -m` would otherwise put the
# working tree, the current directory, ahead of PYTHONPATH; stage which-spacerl prints which
# spacerl the experiments import). STUDY_ECHO=1 prints each experiment's arguments instead of
# running it (one chain; the tests check every command this way with --dry-run).
set -uo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
if [ -f .venv/bin/activate ]; then . .venv/bin/activate; fi
export OMP_NUM_THREADS=1
PY=python
if [ -n "${SPACERL_SNAPSHOT:-}" ]; then export PYTHONPATH="$SPACERL_SNAPSHOT"; PY="python -P"; fi
cpuslot() { if type -P cpuslot >/dev/null; then command cpuslot "$@"; else scripts/cpuslot "$@"; fi; }
E="cpuslot $PY -m spacerl.cli experiment"
# each argument shell-quoted (printf %q), so that a line reads back as the same words (shlex.split)
echo_experiment() { printf 'experiment'; printf ' %q' "$@"; printf '\n'; }
if [ -n "${STUDY_ECHO:-}" ]; then E="echo_experiment"; CHAINS=1; fi

# run_stages "DEFAULT" "KNOWN" [STAGE...]: the given stages (default DEFAULT) in CHAINS chains
run_stages() {
  local default=$1 known=" $2 which-spacerl " s c
  shift 2
  stages=("$@")
  if [ ${#stages[@]} -eq 0 ]; then read -ra stages <<< "$default"; fi
  for s in "${stages[@]}"; do
    if [[ "$known" != *" $s "* ]]; then echo "error: unknown stage $s; choose from:$known" >&2; exit 2; fi
  done
  trap 'kill 0' INT TERM  # stopping the script stops its chains and their runs (each resumes next time)
  for ((c = 1; c <= ${CHAINS:-2}; c++)); do
    _chain "${STUDY_ECHO_CHAIN:-$c}" &
    if [ "$c" -lt "${CHAINS:-2}" ]; then sleep 20; fi  # the first chain takes its first run's lock before the next one looks
  done
  wait
}
# SPREAD_STAGES (a script sets it before run_stages): stages whose runs are better not run two at a time. Two of
# car-racing's runs side by side took 12.9 and 11.6 s per update, one beside an ant run 10.9 s (2026-12-25, one torch
# thread each). With two chains or more, chain 1 takes them first and the others last, so that each chain pairs them
# with other work; one chain (and STUDY_ECHO) keeps the order given. STUDY_ECHO_CHAIN=N prints chain N's order.
_ordered() {
  local c=$1 s spread=" ${SPREAD_STAGES:-} " first=() rest=()
  if [ "${CHAINS:-2}" -le 1 ] && [ -z "${STUDY_ECHO_CHAIN:-}" ]; then echo "${stages[@]}"; return; fi
  for s in "${stages[@]}"; do
    if [[ "$spread" == *" $s "* ]]; then first+=("$s"); else rest+=("$s"); fi
  done
  if [ "$c" -eq 1 ]; then echo "${first[@]}" "${rest[@]}"; else echo "${rest[@]}" "${first[@]}"; fi
}
_chain() {
  local s
  for s in $(_ordered "$1"); do
    echo "$(date -u +%FT%H:%M) chain $1: stage $s"
    if [ "$s" = which-spacerl ]; then
      $PY -c 'import spacerl; print("spacerl from", spacerl.__file__)'
    else
      stage "$s" || echo "$(date -u +%FT%H:%M) chain $1: stage $s ended rc=$?"
    fi
  done
}
