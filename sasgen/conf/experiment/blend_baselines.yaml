# @package _global_
# App. G.1 (Table 3): shared control teleoperation with policy blending (20 s limit), model-free
# algorithms, 10 trials each. The surrogate half is `blend_surrogate` (same MLflow experiment).
defaults:
  - override /domain: teleop_blend
tracking:
  experiment: paper-blend
hydra:
  sweeper:
    params:
      algo: cma_mae,map_elites,random
      domain: teleop_blend
      seed: range(1,11)
