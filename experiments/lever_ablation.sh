#!/usr/bin/env bash
# Which lever of the CPU preset gives its gain? DSAS on teleop at 2,000 evaluations, 3 seeds:
# the preset (experiment=cpu_preset) and the preset with ONE lever turned back to the paper's
# setting at a time: raw targets (standardize_targets=false), no minimum of optimizer steps
# (min_steps=0), the paper's zero-parent behaviour (zero_parent=keep), 10,000 inner iterations.
# Untimed: every (arm, seed) job is queued and PARALLEL jobs run side by side (one thread each),
# so the 9 or 12 jobs pack into rounds of two whatever the number of seeds per arm.
#   experiments/lever_ablation.sh                  # 4 arms x 3 seeds: ~1.6 h on 2 cores
#   ARMS="standardize_targets min_steps zero_parent" experiments/lever_ablation.sh
#   ARMS="inner_itrs" experiments/lever_ablation.sh     # the long arm (~20x the inner loop):
#     ~1.6 h per run two side by side; PARALLEL=3 runs its 3 seeds at once (~2.5-3 h here)
#   SMOKE=1 experiments/lever_ablation.sh          # budget 200, 20 inner iterations, 1 seed
source "$(dirname "$0")/_lib.sh"
NAME=$(exp_name lever-ablation)
SEEDS=${SEEDS:-"1 2 3"}
BUDGET=2000
PARALLEL=${PARALLEL:-2}
ARMS=${ARMS:-"preset standardize_targets min_steps zero_parent"}
EXTRA=()
if [[ $SMOKE == 1 ]]; then
  SEEDS=${SMOKE_SEEDS%%,*}; BUDGET=200; EXTRA=(algo.inner_itrs=20 surrogate.training.epochs=2)
fi

arm() {   # arm <name>: the preset with one lever back at the paper's setting
  case $1 in
    preset) echo "" ;;
    standardize_targets) echo "surrogate.training.standardize_targets=false" ;;
    min_steps) echo "surrogate.training.min_steps=0" ;;
    zero_parent) echo "algo.zero_parent=keep" ;;
    inner_itrs) echo "algo.inner_itrs=10000" ;;
    *) echo "unknown arm $1" >&2; exit 2 ;;
  esac
}

one() {   # one <arm> <seed>: a single untimed job with one thread
  local a=$1 s=$2
  local args=(experiment=cpu_preset algo=dsas domain=teleop "seed=$s" "budget=$BUDGET" threads=1
              "tracking.uri=$URI" "tracking.experiment=$NAME" "progress=false" "+study.arm=$a")
  # shellcheck disable=SC2046
  echo "+ $PYTHON -m sasgen ${args[*]} ${EXTRA[*]} $(arm "$a")"
  # shellcheck disable=SC2046
  "$PYTHON" -m sasgen "${args[@]}" "${EXTRA[@]}" $(arm "$a")
}

queue=()
for a in $ARMS; do arm "$a" >/dev/null; for s in ${SEEDS//,/ }; do queue+=("$a $s"); done; done
worker() {   # worker <k>: jobs k, k+PARALLEL, ... of the queue, one after another
  local i
  for ((i = $1; i < ${#queue[@]}; i += PARALLEL)); do
    # shellcheck disable=SC2086
    one ${queue[$i]} || echo "WARNING: job '${queue[$i]}' failed" >&2
  done
}
pids=()
for ((k = 0; k < PARALLEL; k++)); do worker "$k" & pids+=($!); done
wait "${pids[@]}"
report "$NAME" "group_by=[study.arm]"
