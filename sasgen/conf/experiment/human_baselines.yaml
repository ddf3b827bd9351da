# @package _global_
# App. G.2 (Table 3): collaboration I with human-policy search (11-D solutions, stochastic human),
# model-free algorithms, 10 trials each. The surrogate half is `human_surrogate`.
defaults:
  - override /domain: collab1_human
tracking:
  experiment: paper-human-search
hydra:
  sweeper:
    params:
      algo: cma_mae,map_elites,random
      domain: collab1_human
      seed: range(1,11)
