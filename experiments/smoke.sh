#!/usr/bin/env bash
# Every paper study at a tiny budget (SMOKE=1: budget $SMOKE_BUDGET, seeds $SMOKE_SEEDS; SAS and
# DSAS also algo.inner_itrs=5, algo.initial_sols=20), each followed by its report; MLflow experiments
# are named <study>-smoke. DSAS/SAS sweeps are skipped with a warning while sasgen.surrogates
# is not importable.
#   experiments/smoke.sh                          # all studies
#   experiments/smoke.sh ablation_reg main        # some (main blend human_search ablation_reg high_team)
#   URI=sqlite:////tmp/smoke.db SMOKE_SEEDS=1 experiments/smoke.sh main
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
studies=("$@")
if [[ ${#studies[@]} -eq 0 ]]; then
  studies=(main blend human_search ablation_reg high_team)
fi
for study in "${studies[@]}"; do
  if [[ ! -f $here/$study.sh ]]; then
    echo "unknown study $study (have: main blend human_search ablation_reg high_team)" >&2
    exit 2
  fi
  echo "=== smoke: $study"
  SMOKE=1 bash "$here/$study.sh"
done
