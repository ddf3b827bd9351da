#!/usr/bin/env bash
# App. G.3: objective regularization ablation on collaboration I. CMA-MAE and MAP-Elites,
# 10 trials, with domain.reg_coeff = 0 and 1; the report groups by reg_coeff and its Welch
# t-tests compare each algorithm with and without regularization.
#   experiments/ablation_reg.sh      SMOKE=1 experiments/ablation_reg.sh
source "$(dirname "$0")/_lib.sh"
NAME=$(exp_name paper-ablation-reg)
sweep ablation_reg "$NAME"
report "$NAME" "group_by=[domain.reg_coeff]"
