#!/usr/bin/env bash
# Time to target (README, "Fast preset" and "CPU preset"): do DSAS and SAS reach CMA-MAE's
# score sooner in seconds, not only in evaluations?
#   - per domain, CMA-MAE to its target budget (teleop 3,000, Collaboration I 2,000
#     evaluations), then DSAS and SAS with experiment=$PRESET to the same budget, seeds 1-3;
#   - every timed job runs ALONE, one after another (no launcher, all the job's CPUs);
#   - checkpointed and resumable: every run writes into $OUT/<domain>-<algo>-s<seed>, and a
#     rerun of the script skips the runs that finished (their DONE file). A run that died is
#     started again from scratch, not resumed, so its clock stays one piece;
#   - the report gives evaluations- and seconds-to-target (target=cma_mae@<budget>) with the
#     machine (the runs' sasgen.cpu_model / sasgen.cpu_count tags).
#   experiments/time_to_target.sh                       # fast preset, teleop + collab1, ~1.5 h
#   DOMAINS=teleop experiments/time_to_target.sh        # one domain
#   SUR_BUDGET=2000 SEEDS="1 2" ...                     # shorter surrogate runs, two seeds
#   PRESET=cpu_preset LONG=1 DOMAINS=teleop experiments/time_to_target.sh
#       # the earlier study: CMA-MAE to 10,000 evaluations, DSAS / SAS seed 1 to 6,000
#   SMOKE=1 experiments/time_to_target.sh               # 1 seed, CMA-MAE 300, the others 200
source "$(dirname "$0")/_lib.sh"
PRESET=${PRESET:-fast}
DOMAINS=${DOMAINS:-"teleop collab1"}
SEEDS=${SEEDS:-"1 2 3"}
ALGOS=${ALGOS:-"dsas sas"}
SUR_BUDGET=${SUR_BUDGET:-}   # budget of DSAS / SAS (default: CMA-MAE's target budget)
LONG=${LONG:-0}
NAME=$(exp_name "time-to-target-${PRESET//_/-}")
OUT=${OUT:-outputs/$NAME}
mkdir -p "$OUT"
declare -A BUDGET=([teleop]=3000 [collab1]=2000 [collab2]=2000)
EXTRA=()
if [[ $SMOKE == 1 ]]; then
  SEEDS=1; BUDGET=([teleop]=300 [collab1]=200 [collab2]=200); EXTRA=(algo.inner_itrs=20)
fi

one() {   # one <key> <overrides...>: a single timed run, alone; skipped when finished
  local key=$1
  shift
  timed_one "$OUT" "$key" "tracking.experiment=$NAME" "$@"
}

targets=()
for d in $DOMAINS; do
  b=${BUDGET[$d]}
  cma=$b; [[ $LONG == 1 ]] && cma=10000
  for s in $SEEDS; do one "$d-cma_mae-s$s" algo=cma_mae "domain=$d" "seed=$s" "budget=$cma"; done
  for a in $ALGOS; do
    for s in $SEEDS; do
      one "$d-$a-s$s" "experiment=$PRESET" "algo=$a" "domain=$d" "seed=$s" \
        "budget=${SUR_BUDGET:-$b}" \
        "tracking.experiment=$NAME" "${EXTRA[@]}"
    done
    if [[ $LONG == 1 ]]; then
      one "$d-$a-s1-long" "experiment=$PRESET" "algo=$a" "domain=$d" seed=1 budget=6000 \
        "tracking.experiment=$NAME" "${EXTRA[@]}"
    fi
  done
  targets+=("cma_mae@$b")
done
[[ $LONG == 1 ]] && targets+=(cma_mae)
report "$NAME" "target=[$(IFS=,; echo "${targets[*]}")]"
