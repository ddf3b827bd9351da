#!/usr/bin/env bash
# Time to target (issue: the surrogate pays for itself in wall-clock time too): on teleop, does
# DSAS (CPU preset) reach CMA-MAE's score sooner in seconds, not only in evaluations?
#   - CMA-MAE, 3 seeds, 10,000 evaluations: its score at 3,000 is read from the same runs (the
#     archive and clock of a 10,000 run at 3,000 evaluations are those of a 3,000 run);
#   - DSAS and SAS (experiment=cpu_preset), 3 seeds, 2,000 evaluations (they pass CMA-MAE's
#     3,000-evaluation score at about 1,500), and seed 1 once more to 6,000 evaluations
#     (towards CMA-MAE's 10,000-evaluation score; a group of its own, budget=6000);
#   - every timed job runs ALONE, one after another (no launcher, all the job's CPUs);
#   - the report gives evaluations- and seconds-to-target (target=cma_mae@3000,cma_mae@10000)
#     with the machine (the runs' sasgen.cpu_model / sasgen.cpu_count tags).
#   experiments/time_to_target.sh            # about 2.5 h on a 2-core machine
#   LONG_ALGOS=dsas experiments/time_to_target.sh   # the 6,000-evaluation run of DSAS only
#   SMOKE=1 experiments/time_to_target.sh    # CMA-MAE 600, the others 300, 20 inner itrs, 1 seed
source "$(dirname "$0")/_lib.sh"
NAME=$(exp_name time-to-target)
SEEDS=${SEEDS:-"1 2 3"}
CMA=10000; SUR=2000; LONG=6000; AT=3000
LONG_ALGOS=${LONG_ALGOS:-"dsas sas"}
EXTRA=()
if [[ $SMOKE == 1 ]]; then
  SEEDS=1; CMA=600; SUR=300; LONG=400; AT=300; EXTRA=(algo.inner_itrs=20 surrogate.training.epochs=2)
fi

one() {   # one <overrides...>: a single timed run, alone
  local args=("tracking.uri=$URI" "tracking.experiment=$NAME" "progress=false" domain=teleop)
  echo "+ $PYTHON -m sasgen ${args[*]} $*"
  "$PYTHON" -m sasgen "${args[@]}" "$@"
}

for s in $SEEDS; do one algo=cma_mae "seed=$s" "budget=$CMA"; done
for a in dsas sas; do
  for s in $SEEDS; do
    one experiment=cpu_preset "algo=$a" "seed=$s" "budget=$SUR" "tracking.experiment=$NAME" "${EXTRA[@]}"
  done
done
for a in $LONG_ALGOS; do
  one experiment=cpu_preset "algo=$a" seed=1 "budget=$LONG" "tracking.experiment=$NAME" "${EXTRA[@]}"
done
report "$NAME" "target=[cma_mae@$AT,cma_mae]"
