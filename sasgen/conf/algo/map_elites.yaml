# MAP-Elites: one pyribs GaussianEmitter on the soft search archive (search.md §2.4).
# sigma, x0 and batch size depend on the domain (domain.map_elites).
defaults:
  - algo_schema
  - _self_
name: map_elites
kind: map_elites
num_emitters: 1
