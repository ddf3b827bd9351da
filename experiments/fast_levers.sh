#!/usr/bin/env bash
# The fast preset's remaining levers, each judged by time to target (README, "Fast preset"):
# DSAS on teleop, experiment=fast, 2,000 evaluations, with ONE lever changed per arm:
#   preset      the preset as it is (inner-loop patience 10, at most 500 iterations)
#   itrs50 .. itrs500   no patience, a fixed 50 / 100 / 200 / 500 inner iterations
#   small       the half-width surrogate (surrogate=occupancy_small)
#   holdout     early stopping on a held-out slice of the new evaluations
#               (surrogate.training.holdout=0.2, at most 200 + 100 steps)
# Every run is timed, so every run runs ALONE, one after another. Checkpointed and resumable:
# each run writes into $OUT/<arm>-s<seed>, and a rerun skips the runs that finished (DONE).
# The report's time-to-target target is CMA-MAE's seed-1 QD-score at 3,000 evaluations
# (TARGET; README, "Fast preset").
#   experiments/fast_levers.sh                          # all arms, seed 1 (~25 min)
#   ARMS="small" SEEDS="2 3" experiments/fast_levers.sh  # a finalist's other seeds
source "$(dirname "$0")/_lib.sh"
NAME=$(exp_name fast-levers)
OUT=${OUT:-outputs/$NAME}
SEEDS=${SEEDS:-1}
ARMS=${ARMS:-"preset itrs50 itrs100 itrs200 itrs500 small holdout"}
TARGET=${TARGET:-8563}
BUDGET=2000
EXTRA=()
[[ $SMOKE == 1 ]] && { BUDGET=200; EXTRA=(algo.inner_itrs=20); }
mkdir -p "$OUT"

arm() {   # arm <name>: the overrides of one arm
  case $1 in
    preset) echo "" ;;
    itrs50|itrs100|itrs200|itrs500) echo "algo.inner_patience=null algo.inner_itrs=${1#itrs}" ;;
    small) echo "surrogate=occupancy_small" ;;
    holdout) echo "surrogate.training.holdout=0.2 surrogate.training.steps=200 surrogate.training.occ_steps=100" ;;
    *) echo "unknown arm $1" >&2; exit 2 ;;
  esac
}

for a in $ARMS; do arm "$a" >/dev/null; done
for a in $ARMS; do
  for s in $SEEDS; do
    # shellcheck disable=SC2046
    timed_one "$OUT" "$a-s$s" experiment=fast algo=dsas domain=teleop "seed=$s" \
      "budget=$BUDGET" "tracking.experiment=$NAME" "+study.arm=$a" "${EXTRA[@]}" $(arm "$a")
  done
done
report "$NAME" "group_by=[study.arm]" "target=[$TARGET]"
