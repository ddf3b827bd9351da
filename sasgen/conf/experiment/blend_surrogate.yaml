# @package _global_
# App. G.1 (Table 3): shared control teleoperation with policy blending, DSAS and SAS, 5 trials.
defaults:
  - override /algo: sas
  - override /domain: teleop_blend
tracking:
  experiment: paper-blend
hydra:
  sweeper:
    params:
      algo: dsas,sas
      domain: teleop_blend
      seed: range(1,6)
