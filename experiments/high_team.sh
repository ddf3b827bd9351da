#!/usr/bin/env bash
# App. I: high team performance scenarios (objective 100 - T) on collaboration I with SAS,
# 5 trials; then replays the best elite of every run (Fig. 10).
#   experiments/high_team.sh      SMOKE=1 experiments/high_team.sh
source "$(dirname "$0")/_lib.sh"
NAME=$(exp_name paper-high-team)
# shellcheck disable=SC2046  # word splitting intended: zero or two overrides
sweep high_team "$NAME" $(smoke_surrogate)
report "$NAME"
replay_best "$NAME"
