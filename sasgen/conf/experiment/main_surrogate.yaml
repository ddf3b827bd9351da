# @package _global_
# Main comparison (paper Sec. 5, Table 2, Table 1, Fig. 8-9), surrogate half: DSAS and SAS on
# teleop, collab1 and collab2, 5 trials each (docs/algorithms.md §9), 10,000 evaluations.
#   python -m sasgen -m experiment=main_surrogate      (or experiments/main.sh: both + report)
defaults:
  - override /algo: sas
tracking:
  experiment: paper-main
hydra:
  sweeper:
    params:
      algo: dsas,sas
      domain: teleop,collab1,collab2
      seed: range(1,6)
