# @package _global_
# CPU preset for SAS / DSAS on a small machine (2 cores, no GPU), chosen by the CPU study
# (experiments/cpu_study.sh; README, "CPU preset"): on teleop, 3 seeds, it gives DSAS and SAS a
# higher mean QD-score than CMA-MAE and random search at 2,000 and 3,000 evaluations, in about
# 25-30 min per 3,000-evaluation run with two runs side by side.
#   python -m sasgen experiment=cpu_preset algo=dsas domain=teleop
# Departures from the paper's settings (README, "Deviations"):
# - 500 inner iterations (paper: 10,000) and 10 training epochs per network and outer iteration
#   (paper: 100), raised to at least 300 optimizer steps per retrain (min_steps; with 100
#   samples the paper's 100 epochs are only 100 AdamW steps at lr 1e-4);
# - per-output standardised surrogate targets (the measures' variances are far below
#   objective/N's, so an unweighted MSE barely trains them);
# - the DSAS zero-parent fix (algo.zero_parent=skip): with 500 inner iterations an emitter
#   stuck at the origin is lost for the rest of the inner loop;
# - bfloat16 convolutions where the CPU has them (inference.dtype=auto; float32 elsewhere).
budget: 2000
device: cpu
algo:
  inner_itrs: 500
  zero_parent: skip
surrogate:
  training:
    epochs: 10
    min_steps: 300
    standardize_targets: true
  inference:
    dtype: auto
