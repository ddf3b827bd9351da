# Random search: uniform samples over the nominal scenario space (docs/algorithms.md §3.6).
_target_: sasgen.algorithms.model_free.RandomSearch
name: random
# The other settings are the defaults of its class's schema,
# AlgoSettings (sasgen/algorithms/base.py).
