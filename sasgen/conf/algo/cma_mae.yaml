# CMA-MAE: 8 EvolutionStrategyEmitters on the lr-0.1 search archive (docs/algorithms.md §3.4).
_target_: sasgen.algorithms.model_free.CMAMAE
name: cma_mae
num_emitters: 8
batch_size: 37
# The other settings are the defaults of its class's schema,
# EvolutionStrategySettings (sasgen/algorithms/model_free.py).
