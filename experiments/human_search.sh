#!/usr/bin/env bash
# App. G.2 (Table 3): collaboration I with human-policy search (collab1_human).
#   experiments/human_search.sh      SMOKE=1 experiments/human_search.sh
source "$(dirname "$0")/_lib.sh"
NAME=$(exp_name paper-human-search)
sweep human_baselines "$NAME"
if use_surrogates human_surrogate; then
  sweep human_surrogate "$NAME"
fi
report "$NAME"
if use_surrogates human_surrogate 2>/dev/null; then
  surrogate_report "$NAME"
fi
