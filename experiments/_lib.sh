# Shared helpers of the experiment scripts (sourced, not run). Settings, from the environment:
#   URI=sqlite:///mlflow.db      MLflow tracking URI of the runs and the reports
#   SMOKE=0|1                    1: tiny budget, 5 inner iterations, 20 initial solutions,
#                                seeds $SMOKE_SEEDS, MLflow experiment "<name>-smoke"
#   SMOKE_BUDGET=60  SMOKE_SEEDS=1,2
#   LAUNCHER=                    Hydra launcher preset, e.g. local_parallel (conf/hydra/launcher)
#   REPORT_DIR=reports           where the reports go (reports/<experiment>)
#   SWEEP_ROOT=multirun          Hydra sweep folders (SWEEP_ROOT/<experiment>/<time>)
#   PYTHON=python
#   DRY_RUN=0|1                  1: print the sweep / report commands without running them
#                                (tests/config/test_experiments.py validates every smoke job)
set -euo pipefail

URI=${URI:-sqlite:///mlflow.db}
SMOKE=${SMOKE:-0}
SMOKE_BUDGET=${SMOKE_BUDGET:-60}
SMOKE_SEEDS=${SMOKE_SEEDS:-1,2}
LAUNCHER=${LAUNCHER:-}
REPORT_DIR=${REPORT_DIR:-reports}
SWEEP_ROOT=${SWEEP_ROOT:-multirun}
PYTHON=${PYTHON:-python}
DRY_RUN=${DRY_RUN:-0}

# exp_name <paper experiment name>: the MLflow experiment (suffix -smoke in smoke mode).
exp_name() {
  if [[ $SMOKE == 1 ]]; then echo "$1-smoke"; else echo "$1"; fi
}

# sweep <conf/experiment config> <MLflow experiment> [extra Hydra overrides...]
# tracking.experiment is passed explicitly: conf/config.yaml lists _self_ after the experiment
# group, so the primary config's tracking.experiment would otherwise win. A sweep of SAS /
# DSAS passes $(smoke_surrogate) as extra overrides: the baselines have no inner loop, and
# their settings schemas refuse algo.inner_itrs and algo.initial_sols.
sweep() {
  local config=$1 name=$2
  shift 2
  local args=(-m "experiment=$config" "tracking.uri=$URI" "tracking.experiment=$name"
              "hydra.sweep.dir=$SWEEP_ROOT/$name/\${now:%Y-%m-%d_%H-%M-%S}_$config")
  if [[ $SMOKE == 1 ]]; then
    args+=("budget=$SMOKE_BUDGET" "seed=$SMOKE_SEEDS" "progress=false")
  fi
  if [[ -n $LAUNCHER ]]; then
    args+=("hydra/launcher=$LAUNCHER")
  fi
  echo "+ $PYTHON -m sasgen ${args[*]} $*"
  if [[ $DRY_RUN == 1 ]]; then return 0; fi
  "$PYTHON" -m sasgen "${args[@]}" "$@"
}

# smoke_surrogate: the smoke overrides of a SAS / DSAS sweep (none outside smoke mode).
smoke_surrogate() {
  if [[ $SMOKE == 1 ]]; then echo "algo.inner_itrs=5 algo.initial_sols=20"; fi
}

# report <MLflow experiment> [report args...]: tables, curves, heatmaps, tests.
report() {
  local name=$1
  shift
  echo "+ $PYTHON -m sasgen.report experiment=$name tracking.uri=$URI out=$REPORT_DIR/$name $*"
  if [[ $DRY_RUN == 1 ]]; then return 0; fi
  "$PYTHON" -m sasgen.report "experiment=$name" "tracking.uri=$URI" "out=$REPORT_DIR/$name" "$@"
}

# surrogate_report <MLflow experiment> [args...]: the cross-run surrogate table (Table 1).
surrogate_report() {
  local name=$1
  shift
  if [[ $DRY_RUN == 1 ]]; then return 0; fi
  "$PYTHON" -m sasgen.report.surrogate_table "experiment=$name" "tracking.uri=$URI" \
    "out=$REPORT_DIR/$name" "$@"
}

# replay_best <MLflow experiment> [replay args...]: replays the best elite of every job run.
replay_best() {
  local name=$1
  shift
  if [[ $DRY_RUN == 1 ]]; then echo "+ replay the best elite of every run of $name"; return 0; fi
  local ids
  ids=$("$PYTHON" - "$URI" "$name" <<'PY'
import sys
from sasgen.report.runs import client_for, fetch_runs
for r in fetch_runs(client_for(sys.argv[1], must_exist=True), [sys.argv[2]]):
    print(r.run_id)
PY
)
  for id in $ids; do
    "$PYTHON" -m sasgen.inspect.replay "run_id=$id" best "tracking.uri=$URI" \
      "out=$REPORT_DIR/$name/replays/$id" "$@" || echo "WARNING: replay of $id did not reproduce" >&2
  done
}

# study MLFLOW_EXPERIMENT BASELINES_CONFIG SURROGATE_CONFIG: the baseline sweep, the surrogate
# sweep (when sasgen.surrogates is usable), then the report and the surrogate error table.
study() {
  local name=$1 baselines=$2 surrogates=$3
  sweep "$baselines" "$name"
  # shellcheck disable=SC2046  # word splitting intended: zero or two overrides
  sweep "$surrogates" "$name" $(smoke_surrogate)
  report "$name"
  surrogate_report "$name"
}

# timed_one <out dir> <key> [overrides...]: one run in <out dir>/<key>, skipped when it
# finished (its DONE file); a run that died starts again from scratch, so its clock stays one
# piece. The scripts that time their runs call it one run after another (each run alone).
# Every timed run gets threads=$TIMED_THREADS (default: the CPUs it may use): without it the
# threads rule counts the CPUs busy when the run starts, so another process at that moment
# would give the run fewer evaluation processes and a clock that is not comparable
# (docs/studies.md §6).
timed_one() {
  local dir="$1/$2" key=$2
  shift 2
  if [[ -e $dir/DONE ]]; then echo "= $key: finished, skipped"; return 0; fi
  rm -rf "$dir"
  local args=("tracking.uri=$URI" "progress=false" "hydra.run.dir=$dir"
              "threads=${TIMED_THREADS:-$(env -u OMP_NUM_THREADS -u OMP_THREAD_LIMIT nproc)}")
  echo "+ $PYTHON -m sasgen ${args[*]} $*"
  "$PYTHON" -m sasgen "${args[@]}" "$@"
}

# keep_record <run dir> <dest>: a copy of a finished run's local record (metrics, params, tags,
# config, final archive, failures), without its checkpoint, search archive, surrogate weights
# and dataset and figures (about 0.2 MB a collaboration run): small enough to keep in git, and `python -m sasgen.tracking.upload` makes it an MLflow
# run again. A study that spans machines or sessions keeps its finished runs this way.
keep_record() {
  rm -rf "$2"
  mkdir -p "$2"
  cp -r "$1/." "$2/"
  rm -rf "$2/checkpoint.pkl" "$2/surrogate" "$2/heatmaps" "$2/sasgen.log" \
    "$2/archive/search_archive.parquet"
}

# upload_kept <dir> <MLflow experiment>: the kept records under <dir> into $URI (those the store
# holds already, live-tracked or uploaded before, are skipped).
upload_kept() {
  echo "+ $PYTHON -m sasgen.tracking.upload tracking.uri=$URI tracking.experiment=$2 $1"
  if [[ $DRY_RUN == 1 || ! -d $1 ]]; then return 0; fi
  "$PYTHON" -m sasgen.tracking.upload "tracking.uri=$URI" "tracking.experiment=$2" "$1"
}
