#!/usr/bin/env bash
# App. G.1 (Table 3): shared control teleoperation with policy blending (teleop_blend).
#   experiments/blend.sh      SMOKE=1 experiments/blend.sh
source "$(dirname "$0")/_lib.sh"
NAME=$(exp_name paper-blend)
sweep blend_baselines "$NAME"
if use_surrogates blend_surrogate; then
  sweep blend_surrogate "$NAME"
fi
report "$NAME"
if use_surrogates blend_surrogate 2>/dev/null; then
  surrogate_report "$NAME"
fi
