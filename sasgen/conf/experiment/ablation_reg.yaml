# @package _global_
# App. G.3: effect of objective regularization on collaboration I. CMA-MAE and MAP-Elites,
# 10 trials each, without (domain.reg_coeff=0) and with (1, the main setting) regularization, so
# that the study is self-contained; the report groups by domain.reg_coeff and runs Welch t-tests
# (paper: CMA-MAE significantly worse without regularization, MAP-Elites similar).
# To reuse the main experiment's reg_coeff=1 runs instead, sweep only the ablation
# (hydra.sweeper.params.domain.reg_coeff=0.0) and report on both experiments:
#   python -m sasgen.report experiment=paper-ablation-reg,paper-main domains=[collab1] \
#       algos=[cma_mae,map_elites] group_by=[domain.reg_coeff]
defaults:
  - override /domain: collab1
domain:
  reg_coeff: 0.0
tracking:
  experiment: paper-ablation-reg
hydra:
  sweeper:
    params:
      algo: cma_mae,map_elites
      domain: collab1
      domain.reg_coeff: 0.0,1.0
      seed: range(1,11)
