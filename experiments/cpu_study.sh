#!/usr/bin/env bash
# CPU study (issue: a CPU setting that keeps the surrogate's advantage): DSAS and SAS under
# candidate CPU settings against CMA-MAE and random search on teleop, 3 seeds, at equal real-
# evaluation budgets of 2,000 and 3,000. The surrogate runs go to 3,000 evaluations; their
# 2,000-evaluation figures are read from the same runs (100 evaluations per outer iteration,
# so the archive at 2,000 is exactly that of a 2,000-budget run). The baselines run at both
# budgets (CMA-MAE's batch of 296 does not stop at 2,000 otherwise). Ends with the report's
# table and the study table (experiments/cpu_study_table.py: mean ± SEM, n, wall time).
#   experiments/cpu_study.sh                  # 3 seeds, candidate "cpu" (about 1.5 h on 2 cores)
#   SMOKE=1 experiments/cpu_study.sh          # budget 300/200, 20 inner iterations, 1 seed
#   CANDIDATES="old_preset levers" SKIP_BASELINES=1 experiments/cpu_study.sh   # more settings
# Jobs run two at a time (hydra/launcher=local_parallel, one thread each: sasgen/threads.py).
source "$(dirname "$0")/_lib.sh"
NAME=$(exp_name cpu-study)
SEEDS=${SEEDS:-1,2,3}
BIG=3000
SMALL=2000
INNER_SMOKE=()
if [[ $SMOKE == 1 ]]; then
  SEEDS=${SMOKE_SEEDS%%,*}; BIG=300; SMALL=200; INNER_SMOKE=(algo.inner_itrs=20 surrogate.training.epochs=2)
fi
CANDIDATES=${CANDIDATES:-"cpu"}

# candidate <name>: the overrides of a CPU setting on top of experiment=cpu_preset.
candidate() {
  case $1 in
    cpu) echo "" ;;   # the preset this study chose (conf/experiment/cpu_preset.yaml)
    # the preset before the study: 1,000 inner iterations, 20 epochs, no levers, paper DSAS
    old_preset) echo "algo.inner_itrs=1000 surrogate.training.epochs=20 surrogate.training.min_steps=0 surrogate.training.standardize_targets=false algo.zero_parent=keep" ;;
    # the old preset with the two training levers
    levers) echo "algo.inner_itrs=1000 surrogate.training.epochs=20 surrogate.training.min_steps=500 algo.zero_parent=keep" ;;
    *) echo "unknown candidate $1" >&2; exit 2 ;;
  esac
}

run_sweep() {   # run_sweep <overrides...>
  local args=(-m "tracking.uri=$URI" "tracking.experiment=$NAME" "progress=false"
              "hydra/launcher=local_parallel"
              "hydra.sweep.dir=$SWEEP_ROOT/$NAME/\${now:%Y-%m-%d_%H-%M-%S}")
  echo "+ $PYTHON -m sasgen ${args[*]} $*"
  "$PYTHON" -m sasgen "${args[@]}" "$@"
}

# Baselines: cheap, both budgets (SKIP_BASELINES=1: already in the store).
if [[ ${SKIP_BASELINES:-0} != 1 ]]; then
  run_sweep algo=cma_mae,random domain=teleop "seed=$SEEDS" "budget=$SMALL,$BIG" "+study.candidate=baseline"
fi
for c in $CANDIDATES; do
  # shellcheck disable=SC2046
  run_sweep experiment=cpu_preset algo=dsas,sas domain=teleop "seed=$SEEDS" "budget=$BIG" \
    "tracking.experiment=$NAME" "+study.candidate=$c" "${INNER_SMOKE[@]}" $(candidate "$c")
done
report "$NAME" "group_by=[study.candidate,budget]"
"$PYTHON" "$(dirname "$0")/cpu_study_table.py" "experiment=$NAME" "tracking.uri=$URI" \
  "budgets=[$SMALL,$BIG]" "out=$REPORT_DIR/$NAME/cpu_study.md"
