#!/usr/bin/env bash
# App. G.1 (Table 3): shared control teleoperation with policy blending (teleop_blend).
#   experiments/blend.sh      SMOKE=1 experiments/blend.sh
source "$(dirname "$0")/_lib.sh"
NAME=$(exp_name paper-blend)
study "$NAME" blend_baselines blend_surrogate
