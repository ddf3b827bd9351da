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
#   CANDIDATES="cpu levers preset" SKIP_BASELINES=1 experiments/cpu_study.sh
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

# candidate <name>: the overrides of a CPU setting, on top of experiment=cpu_preset's inner
# loop (1,000 iterations), training (20 epochs) and bfloat16 inference.
candidate() {
  case $1 in
    preset) echo "" ;;   # experiment=cpu_preset as it was before the study
    levers) echo "surrogate.training.standardize_targets=true surrogate.training.min_steps=500" ;;
    # the levers on a shorter inner loop and training (fits 30 min a run on 2 cores), with the
    # DSAS zero-parent fix: at 500 inner iterations an emitter stuck at the origin is lost
    cpu) echo "surrogate.training.standardize_targets=true surrogate.training.min_steps=300 algo.inner_itrs=500 surrogate.training.epochs=10 algo.zero_parent=skip" ;;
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
"$PYTHON" "$(dirname "$0")/cpu_study_table.py" "experiment=$NAME" "tracking_uri=$URI" \
  "budgets=[$SMALL,$BIG]" "out=$REPORT_DIR/$NAME/cpu_study.md"
