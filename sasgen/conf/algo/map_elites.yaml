# MAP-Elites: one pyribs GaussianEmitter on the soft search archive (docs/algorithms.md §3.5).
# sigma, x0 and batch size depend on the domain (domain.map_elites).
_target_: sasgen.algorithms.model_free.MapElites
name: map_elites
# The other settings are the defaults of its class's schema,
# AlgoSettings (sasgen/algorithms/base.py).
