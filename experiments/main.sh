#!/usr/bin/env bash
# Main comparison (paper Sec. 5, Table 1, Table 2, Fig. 8-9): DSAS, SAS (5 trials) and CMA-MAE,
# MAP-Elites, random search (10 trials) on teleop, collab1 and collab2, 10,000 evaluations each.
#   experiments/main.sh                 # paper budget (120 runs)
#   SMOKE=1 experiments/main.sh         # quick check (budget 60, 2 seeds)
source "$(dirname "$0")/_lib.sh"
NAME=$(exp_name paper-main)
study "$NAME" main_baselines main_surrogate
