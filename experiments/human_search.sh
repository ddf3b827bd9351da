#!/usr/bin/env bash
# App. G.2 (Table 3): collaboration I with human-policy search (collab1_human).
#   experiments/human_search.sh      SMOKE=1 experiments/human_search.sh
source "$(dirname "$0")/_lib.sh"
NAME=$(exp_name paper-human-search)
study "$NAME" human_baselines human_surrogate
