# @package _global_
# CPU preset for SAS / DSAS on a small machine (2 cores, no GPU): 2,000 evaluations with
# 1,000 inner iterations (paper: 10,000) and 20 training epochs per network and outer
# iteration (paper: 100). See README, "CPU preset", for the expected figures.
#   python -m sasgen experiment=cpu_preset algo=dsas domain=teleop
budget: 2000
device: cpu
algo:
  inner_itrs: 1000
surrogate:
  training:
    epochs: 20
tracking:
  experiment: cpu-preset
