# @package _global_
# CPU preset for SAS / DSAS on a small machine (2 cores, no GPU): 2,000 evaluations with
# 1,000 inner iterations (paper: 10,000) and 20 training epochs per network and outer
# iteration (paper: 100), and bfloat16 convolutions in the surrogate's inference path where
# the CPU has them (AMX / AVX512-BF16; float32 elsewhere): 1.3-1.8x faster inner loops, with
# predictions that stay closer to float32 than float32 is to the truth (README, "Surrogate
# inference precision"). See README, "CPU preset", for the expected figures.
#   python -m sasgen experiment=cpu_preset algo=dsas domain=teleop
budget: 2000
device: cpu
algo:
  inner_itrs: 1000
surrogate:
  training:
    epochs: 20
  inference:
    dtype: auto
tracking:
  experiment: cpu-preset
