# @package _global_
# Fast preset for SAS / DSAS on a CPU (README, "Fast preset"; docs/deviations.md §13): the CPU
# preset with the surrogate's cost per real evaluation cut, each lever chosen by time to target
# (experiments/time_to_target.sh) and kept only where the QD-score at equal real evaluations
# held (3 seeds).
#   python -m sasgen experiment=fast algo=dsas domain=teleop
# Departures from the paper's settings, beyond the CPU preset's (docs/deviations.md §11):
# - a fixed step budget per retrain (surrogate.training.steps / occ_steps) instead of epochs
#   over a growing dataset, half of each batch drawn from the newest evaluations (new_share);
# - inner loops that stop when the downsample blocks stop changing (algo.inner_patience,
#   inner_tol), capped at 500 iterations;
# - the retrain beside the inner loop in a second process, one outer iteration stale
#   (algo.pipeline=process);
# - float32 inference everywhere (the CPU preset's auto picks bfloat16 where the CPU has it).
# Like the CPU preset, it leaves tracking.experiment alone: its runs go where the run's go.
budget: 2000
device: cpu
algo:
  inner_itrs: 500
  inner_patience: 10
  inner_tol: 0.01
  pipeline: process
  zero_parent: skip
surrogate:
  training:
    epochs: 10
    steps: 80
    occ_steps: 40
    new_share: 0.5
    standardize_targets: true
  inference:
    dtype: float32
