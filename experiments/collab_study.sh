#!/usr/bin/env bash
# Collaboration study (README, "Collaboration study"): the ordering of all five algorithms on
# both measure sets, in evaluations and in seconds. Random search, MAP-Elites, CMA-MAE, and SAS
# and DSAS with experiment=fast, on collab1 and collab2, seeds 1-3, 2,000 real evaluations each.
#   - every run is timed, so every run runs ALONE, one after another, with all the job's CPUs
#     (eval=local, one evaluation process per CPU);
#   - checkpointed and resumable: every run writes into $OUT/<domain>-<algo>-s<seed>, and a
#     rerun of the script skips the runs that finished (their DONE file). A run that died is
#     started again from scratch, not resumed, so its clock stays one piece. The runs go seed
#     by seed (seed 1 of every cell first), so a study cut short still has whole seeds;
#   - then the report: final tables and pairwise tests (Welch, Holm), the QD-score, coverage
#     and normalized QD-score at 1,000 and 2,000 evaluations (at_evals), evaluations and
#     seconds to CMA-MAE's and random search's 2,000-evaluation scores, the QD-vs-evaluations
#     and QD-vs-seconds curves, one seed's heatmap per algorithm; and the surrogate error table
#     (paper Table 1's form) of the SAS and DSAS runs' final surrogates.
#   experiments/collab_study.sh                       # 30 runs, about 3 h on 2 cores
#   SEEDS=1 experiments/collab_study.sh               # one seed of every cell
#   DOMAINS=collab2 ALGOS="cma_mae dsas" experiments/collab_study.sh
#   REPORT_ONLY=1 experiments/collab_study.sh         # the report of the runs so far
#   SMOKE=1 experiments/collab_study.sh               # 1 seed, 60 evaluations, 5 inner iterations
#   KEEP=experiments/records/collab-study experiments/collab_study.sh
#     # a study over several machines or sessions: each finished run's record is copied to
#     # $KEEP (no checkpoint, no surrogate weights; small enough for git), a run with a kept
#     # record is skipped, and the kept records are uploaded to $URI before the report
#     # (docs/studies.md §6)
source "$(dirname "$0")/_lib.sh"
NAME=$(exp_name collab-study)
OUT=${OUT:-outputs/$NAME}
DOMAINS=${DOMAINS:-"collab1 collab2"}
SEEDS=${SEEDS:-"1 2 3"}
ALGOS=${ALGOS:-"random map_elites cma_mae sas dsas"}
PRESET=${PRESET:-fast}
REPORT_ONLY=${REPORT_ONLY:-0}
KEEP=${KEEP:-}
BUDGET=2000
AT="1000,2000"
EXTRA=()
if [[ $SMOKE == 1 ]]; then
  SEEDS=${SMOKE_SEEDS%%,*}; BUDGET=$SMOKE_BUDGET; AT="$((SMOKE_BUDGET / 2)),$SMOKE_BUDGET"
  EXTRA=(algo.inner_itrs=5 algo.initial_sols=20)
fi
mkdir -p "$OUT"

one() {   # one <key> <overrides...>: a single timed run, alone; skipped when finished
  local key=$1
  shift
  if [[ -n $KEEP && -e $KEEP/$key/DONE ]]; then echo "= $key: kept record, skipped"; return 0; fi
  if [[ $DRY_RUN == 1 ]]; then
    echo "+ $PYTHON -m sasgen tracking.experiment=$NAME budget=$BUDGET $*"
    return 0
  fi
  timed_one "$OUT" "$key" "tracking.experiment=$NAME" "budget=$BUDGET" "$@" \
    || { echo "WARNING: run $key failed" >&2; return 0; }
  if [[ -n $KEEP ]]; then keep_record "$OUT/$key" "$KEEP/$key"; fi
}

if [[ $REPORT_ONLY != 1 ]]; then
  for s in $SEEDS; do
    for d in $DOMAINS; do
      for a in $ALGOS; do
        case $a in
          sas|dsas) one "$d-$a-s$s" "experiment=$PRESET" "algo=$a" "domain=$d" "seed=$s" \
                      "${EXTRA[@]}" ;;
          *) one "$d-$a-s$s" "algo=$a" "domain=$d" "seed=$s" ;;
        esac
      done
    done
  done
fi
if [[ -n $KEEP ]]; then upload_kept "$KEEP" "$NAME"; fi
report "$NAME" "target=[cma_mae@$BUDGET,random@$BUDGET]" "at_evals=[$AT]"
# the cross-run table (paper Table 1's procedure) needs the surrogates' weights, which kept
# records leave out: it covers the runs of this machine; the report's surrogate_logged table
# (each run's final errors on its new evaluations) covers every run
echo "+ $PYTHON -m sasgen.report.surrogate_table experiment=$NAME tracking.uri=$URI out=$REPORT_DIR/$NAME/surrogate"
if [[ $DRY_RUN != 1 ]]; then
  "$PYTHON" -m sasgen.report.surrogate_table "experiment=$NAME" "tracking.uri=$URI" \
    "out=$REPORT_DIR/$NAME/surrogate" \
    || echo "WARNING: no cross-run surrogate table (fewer than two surrogate runs with weights)" >&2
fi
