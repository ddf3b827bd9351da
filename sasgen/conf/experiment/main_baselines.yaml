# @package _global_
# Main comparison (paper Sec. 5, Table 2, Fig. 8-9), model-free half: CMA-MAE, MAP-Elites and
# random search on teleop, collab1 and collab2, 10 trials each (docs/algorithms.md §9), 10,000 evaluations.
# The surrogate half is `main_surrogate`; both log to the same MLflow experiment.
#   python -m sasgen -m experiment=main_baselines      (or experiments/main.sh: both + report)
tracking:
  experiment: paper-main
hydra:
  sweeper:
    params:
      algo: cma_mae,map_elites,random
      domain: teleop,collab1,collab2
      seed: range(1,11)
