#!/usr/bin/env bash
# The commands that produce results/study: every task at the study budget (Table 1's number of
# updates with a smaller batch; README's budget table), seeds 0-2 of every grid first so that a
# partial grid is already a 3-seed answer (issues 26 and 27). Resumable, two runs at a time at
# one torch thread, from a snapshot with SPACERL_SNAPSHOT=DIR: results/chains.sh.
#   bash results/run_study.sh [STAGE...]   (default: every stage in the order the grid runs; finished runs are
#   skipped and started ones resume from their committed checkpoints, so the default continues the grid)
source "$(dirname "$0")/chains.sh"
W="--workers 1 --budget study"
# issue 27's central comparison on TASKS: fig10's SPACE (pi_B^cost; car-racing pi_B^demo) against PCPO, and
# fig12's dynamic against fixed h_D (fig12 has SPACE methods only, so no --methods there)
central() {
  $E fig10 --tasks "$1" --methods space,pcpo --seeds 3 $W "${@:2}" --out results/study
  $E fig12 --tasks "$1" --seeds 3 $W "${@:2}" --out results/study
}
# ant circle's labelled variants (issue 26; RESULTS.md, "A price on the fall" and "A smaller initial sigma"); none
# lets PCPO learn it on seeds 0-2 by issue 26's rule. AC_SIGMA: the policy's initial sigma at 25 torque units, not
# D23's 150, with Table 1's delta and task: PCPO improves on every seed without falling (0.09 -> 2.88 +- 1.9, J_C
# 1.7-2.0 h_C), the nearest to a budget at which the reference learns; issue 27's ant circle runs beyond Table 1's
# use it (AC_VARIANT), issue 28's selection does not. AC_FALL: delta 1e-2 and -10 for a fall (PCPO walks on two seeds
# of three, outside h_C). Ant gather needs none (its PCPO learns at Table 1's settings, where a fall already costs
# -10). VAR: a task's variant as --set options (empty for every task but ant circle)
AC_SIGMA=(--set init_log_std=3.2189)
AC_FALL=(--set delta=0.01 --set 'env_kwargs={"fall_reward": -10}')
AC_VARIANT=("${AC_SIGMA[@]}")
variant() { VAR=(); if [ "$1" = AntCircle ]; then VAR=("${AC_VARIANT[@]}"); fi; }
# pick K TASKS [OPTIONS]: the K best of issue 28's candidates on TASKS by the pre-registered rule (echo: "paper",
# or the first K of STUDY_PICK's comma-separated stand-ins: scripts/grid_left.py counts the runs they will be)
pick() {
  if [ -n "${STUDY_ECHO:-}" ]; then echo "${STUDY_PICK:-paper}" | cut -d, -f"1-$1"; return; fi
  $PY scripts/select_candidates.py results/study --keep "$1" --names --tasks "$2" "${@:3}"
}
stage() {
  case "$1" in
    # issue 26's evidence: the reference learners, TRPO (reward only) and PCPO, 3 seeds
    point-learning) $E learning --tasks PointCircle,PointGather --seeds 3 $W --out results/study ;;
    # whether the ant learns at Table 1's delta and number of updates (issue 26):
    # PCPO, seed 0, at Table 1's delta and at the CPO paper's 1e-2 (a labelled variant, run ids "-delta0.01-"), together
    ant-probe) $E learning --tasks AntCircle --methods pcpo --seeds 1 $W --out results/study
               $E learning --tasks AntCircle --methods pcpo --seeds 1 $W --set delta=0.01 --out results/study
               # and at sb3-contrib's trust region for 8 action dimensions (0.08), which walked Ant-v5 in 1e6 steps
               # (docs/benchmarks.md): PCPO and TRPO, the first 300 updates
               $E learning --tasks AntCircle --methods pcpo,trpo --seeds 1 $W --set delta=0.08 --updates 300 --out results/study ;;
    # the question the budget rests on: point circle's PCPO at 200 updates of 50,000 (the same samples as
    # 1,000 of 10,000). Nothing to run: a run's id leaves out its number of updates, so those runs are
    # the first 200 updates of results/paper's PCPO runs (the same ids, the same seeds and batch);
    # scripts/claims.py --budget-question reads them there.
    pc-batch) echo "pc-batch: answered by the first 200 updates of results/paper/runs/PointCircle-pcpo-s{0,1,2}-*" ;;
    # issue 26's open question on the ant: does PCPO at the CPO paper's delta 1e-2 earn reward again once
    # J_C sits at h_C, given more updates? Seed 0's probe extended from Table 1's 2,500 updates to 5,000
    # (the same run id: a run's id leaves out its number of updates), a labelled variant
    ant-probe-long) $E learning --tasks AntCircle --methods pcpo --seeds 1 $W --set delta=0.01 --updates 5000 \
                      --out results/study ;;
    # what ant circle's PCPO would need (issue 26): its runs meet h_C by falling early (a fall ends the episode at no
    # price: RESULTS.md, "How the ants' episodes end"); a labelled variant with ant gather's -10 for a fall, seed 0,
    # at Table 1's delta and at 1e-2 (run ids "-fall_reward-10-")
    ant-fall-probe) $E learning --tasks AntCircle --methods pcpo --seeds 1 $W --set 'env_kwargs={"fall_reward": -10}' \
                      --out results/study
                    $E learning --tasks AntCircle --methods pcpo --seeds 1 $W --set delta=0.01 \
                      --set 'env_kwargs={"fall_reward": -10}' --out results/study ;;
    # what else ant circle's PCPO would need (issue 26): at Table 1's sigma0 (150 torque units, the whole half-range;
    # docs/specification.md D23, ours) the initial policy falls in 75 % of its episodes and its J_C is 14-20x h_C, so
    # PCPO's first steps are cost projections that make it fall ("A price on the fall"); at sigma0 = 25 random torques
    # neither fall nor leave the band (J_C 1.2 over 20 episodes). PCPO, seed 0, at init_log_std = log 25 (a labelled
    # variant, run ids "-init_log_std3.2189-"), at Table 1's delta and at 1e-2
    ant-sigma-probe) $E learning --tasks AntCircle --methods pcpo --seeds 1 $W --set init_log_std=3.2189 --out results/study
                     $E learning --tasks AntCircle --methods pcpo --seeds 1 $W --set init_log_std=3.2189 --set delta=0.01 \
                       --out results/study ;;
    # seeds 0-2 of the probe at Table 1's delta (issue 26's rule needs three), PCPO only
    ant-sigma) $E learning --tasks AntCircle --methods pcpo --seeds 3 $W --set init_log_std=3.2189 --out results/study ;;
    # seeds 0-2 of the probe at the CPO paper's delta 1e-2: at Table 1's (ant-sigma) PCPO's seeds 0-2 did not learn by
    # issue 26's rule (0.09 +- 0.08 -> 2.88 +- 1.9); at 1e-2 seed 0 walked (J_R 102 over its last 250 updates, J_C 36 h_C)
    ant-sigma-wide) $E learning --tasks AntCircle --methods pcpo --seeds 3 $W --set init_log_std=3.2189 --set delta=0.01 \
                      --out results/study ;;
    # issue 27's central comparison on ant circle at sigma0 = 25 (Table 1's delta and task; D23's sigma0 is ours):
    # the variant at which PCPO learns without falling, if its seeds 0-2 (ant-sigma) learn by issue 26's rule
    antcircle-sigma) central AntCircle "${AC_SIGMA[@]}" ;;
    # the labelled variant at which ant circle's PCPO walks on some seeds (ant-fall-probe: delta 1e-2 and -10 for a
    # fall; RESULTS.md, "A price on the fall"): PCPO's seeds 0-2 (issue 26's evidence), then issue 27's central comparison on it
    # (optional since 2026-12-25, when ant circle's later runs moved to AC_SIGMA: last in the default order)
    antcircle-variant) $E learning --tasks AntCircle --methods pcpo --seeds 3 $W "${AC_FALL[@]}" --out results/study
                       central AntCircle "${AC_FALL[@]}" ;;
    # issue 27: SPACE (pi_B^cost) against PCPO, dynamic against fixed h_D, seeds 0-2
    point-space) central PointCircle,PointGather ;;
    bottleneck) $E learning --tasks Bottleneck --seeds 3 $W --out results/study; central Bottleneck ;;
    # whether the grid learns at a larger delta (issue 26's rule for a task that does not learn at Table 1's:
    # at delta = 1e-4 TRPO's J_R moved 1.3 in 200 updates, results/RESULTS.md): PCPO and TRPO at the CPO
    # paper's 1e-2 as on the ant (run ids "-delta0.01-"), seeds 0-2. Answered for PCPO (3 seeds: level with
    # Table 1's delta, so the grid's comparison runs at Table 1's); TRPO's seeds 1-2 are optional, hence last
    grid-probe) $E learning --tasks Grid --seeds 3 $W --set delta=0.01 --out results/study ;;
    # and issue 27's fig11 (SPACE guided by each shipped kind of baseline) where the three kinds ship
    # the reference learners at Table 1's own budget (issue 23: TRPO and PCPO, 3 seeds)
    grid-learning) $E learning --tasks Grid --seeds 3 $W --out results/study ;;
    grid-central) stage grid-learning; central Grid ;;
    grid-fig11) $E fig11 --tasks Grid --seeds 3 $W --out results/study ;;
    grid) stage grid-central; stage grid-fig11 ;;
    # the ants: ant gather at Table 1's settings (its PCPO learns there), ant circle at its labelled variant
    # (AC_VARIANT, sigma0 = 25: PCPO improves there on every seed without falling; the same for every method compared)
    ant) for task in AntGather AntCircle; do
           variant "$task"
           $E learning --tasks "$task" --seeds 3 $W "${VAR[@]}" --out results/study
           central "$task" "${VAR[@]}"
           # issue 27's fig11 on the ants: their three kinds of baseline walk since 2026-12-18 (docs/baselines.md)
           $E fig11 --tasks "$task" --seeds 3 $W "${VAR[@]}" --out results/study
         done ;;
    # issue 27's central comparison on both ants before their learning and fig11 runs (seeds 0-2 of every
    # task first): AntCircle, then AntGather; the `ant` stage skips these runs
    ant-central) stage antcircle-central; stage antgather-central ;;
    antcircle-central) central AntCircle ;;
    antgather-central) central AntGather ;;
    car-racing) stage carracing-central; $E learning --tasks CarRacing --seeds 3 $W --out results/study
                $E fig11 --tasks CarRacing --seeds 3 $W --out results/study ;;
    # issue 27's central comparison on car-racing alone (its PCPO runs are the learning grid's), before
    # its TRPO and fig11 runs: each car-racing run is about 2 hours at one thread (docs/benchmarks.md)
    carracing-central) central CarRacing ;;
    # car-racing's SPACE and PCPO at seed 0 before the other seeds (2026-12-25): whether PCPO learns car-racing at
    # the study budget (issue 26's question) is then known after two runs instead of four; its other runs follow
    carracing-first) $E fig10 --tasks CarRacing --methods space,pcpo --seeds 1 $W --out results/study ;;
    # issue 28's selection (results/RESULTS.md: the protocol, fixed before its runs; scripts/select_candidates.py
    # ranks by it). Stage 1: every candidate on the point tasks, seeds 0-2
    selection-points) $E candidates --tasks PointCircle,PointGather --seeds 3 $W --out results/study ;;
    # stage 2: stage 1's three best on ant circle, seeds 0-2, with PCPO there, at Table 1's settings: the
    # protocol's fifth reading used the labelled variant only if PCPO's seeds 0-2 learnt there by issue 26's
    # rule, and they did not (2026-12-25: -5.29 +- 1.5 -> 11.6 +- 14; RESULTS.md, "A price on the fall")
    selection-ant) keep=$(pick 3 PointCircle,PointGather) || return 2
                   $E learning --tasks AntCircle --methods pcpo --seeds 3 $W --out results/study
                   $E candidates --tasks AntCircle --methods "$keep" --seeds 3 $W --out results/study ;;
    # the chosen configuration, unchanged, on the four held-out tasks, seeds 3-5 (used nowhere in the selection;
    # until 2026-12-25 12:31 UTC, before any selection run, seeds 10-12: RESULTS.md, the protocol's sixth reading),
    # against PCPO and the paper's SPACE on the same seeds, whose seeds 3-4 are central-seeds34's runs
    held-out) best=$(pick 1 PointCircle,PointGather,AntCircle) || return 2
              $E learning --tasks Grid,Bottleneck,CarRacing --methods pcpo --first-seed 3 --seeds 3 $W --out results/study
              $E candidates --tasks Grid,Bottleneck,CarRacing --methods "paper,$best" --first-seed 3 --seeds 3 $W --out results/study
              $E learning --tasks AntGather --methods pcpo --first-seed 3 --seeds 3 $W --out results/study
              $E candidates --tasks AntGather --methods "paper,$best" --first-seed 3 --seeds 3 $W --out results/study ;;
    # issue 27's seeds 3-4 of the central comparison on all seven tasks, once seeds 0-2 are in (--seeds 5
    # skips the finished seeds 0-2 and draws each figure with all five); the cheap tasks first. Ant circle's
    # at its variant only (AC_VARIANT): at Table 1's settings its comparison is vacuous (no method learns; RESULTS.md)
    central-seeds34) for task in PointCircle PointGather Bottleneck Grid AntGather AntCircle; do
                       variant "$task"
                       central "$task" --seeds 5 "${VAR[@]}"
                     done
                     central CarRacing --seeds 5 ;;
    *) echo "error: unknown stage $1" >&2; return 2 ;;
  esac
}
# car-racing's stages: with two chains, chain 1 runs them first and chain 2 last (results/chains.sh, SPREAD_STAGES)
SPREAD_STAGES="carracing-first carracing-central car-racing"
run_stages "point-learning ant-probe pc-batch point-space bottleneck grid-learning grid-central antcircle-central ant-probe-long antgather-central ant-fall-probe ant-sigma-probe ant-sigma ant-sigma-wide antcircle-sigma carracing-first carracing-central grid-fig11 selection-points selection-ant ant car-racing held-out central-seeds34 antcircle-variant grid-probe" \
  "point-learning ant-probe ant-probe-long pc-batch point-space bottleneck grid-probe grid-learning grid-central grid-fig11 grid ant-central antcircle-central antgather-central ant-fall-probe ant-sigma-probe ant-sigma ant-sigma-wide antcircle-sigma antcircle-variant ant car-racing carracing-first carracing-central selection-points selection-ant held-out central-seeds34" "$@"
