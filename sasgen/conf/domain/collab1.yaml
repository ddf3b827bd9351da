# Shared workspace collaboration I: min goal distance x max wrong-goal probability
# (docs/domains.md §4, docs/algorithms.md §2.2). Solution: 3 x [dead, x_i, y_i].
defaults:
  - domain_schema
  - _self_
name: collab1
kind: collab
solution_dim: 9
x0: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
sigma0: 1.0
map_elites:
  x0: [0.0, 0.6, 0.05, 0.0, 0.6, 0.05, 0.0, 0.6, 0.05]
  sigma: [0.1]
  batch_size: 30
final_archive:
  dims: [27, 65]
  ranges: [[0.05, 0.32], [0.35, 1.0]]
search_archive:
  dims: [27, 65, 2, 2, 2]
  ranges: [[0.05, 0.32], [0.35, 1.0], [-0.16, 0.16], [-0.16, 0.16], [-0.16, 0.16]]
  learning_rate: 0.1
  threshold_min: 0.0
downsample_dims: [9, 13, 1, 1, 1]
objective_norm: 100.0
objective_range: [0.0, 100.0]
reg_coeff: 1.0
occupancy_channels: 2
collab:
  measures: dist_gp
  objective: time
  human_search: false
