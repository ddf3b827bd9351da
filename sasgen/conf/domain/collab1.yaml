# Shared workspace collaboration I: min goal distance x max wrong-goal probability
# (docs/domains.md §4, docs/algorithms.md §2.2). Solution: 3 x [dead, x_i, y_i].
_target_: sasgen.domains.collab.CollabDomain
name: collab1
label: Collaboration I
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
reg_coeff: 1.0
# the simulation (CollabSettings in sasgen/domains/collab/domain.py)
measures: dist_gp
objective: time
human_search: false
max_time: 100.0                 # episode cap (s)
human_vel_coeff: 0.5
softmax_temperature: 1000.0     # human MDP softmax inverse temperature
self_collision: true
# bounded: skip link pairs that provably cannot touch (exact, faster); every_tick: all pairs
collision_schedule: bounded
# human search (App. G.2): reference = (dst² + dv²)², the released code's double square;
# single = dst² + dv²
human_penalty: reference
# Two repaired goals in one human-MDP cell (the MIQP keeps 0.05 m, a cell is 0.0513 m wide):
# own_goal: each goal's grid keeps its own goal cell, so the scenario simulates (a fix,
# docs/deviations.md §14); error: the reference, the scenario fails (docs/domains.md §4.4)
shared_goal_cell: own_goal
# Random search and the initial surrogate samples: per_object picks one region per goal, so
# every sample is inside a region (a deviation, docs/deviations.md §4); per_coordinate is the
# reference: a goal's x and y pick their regions independently, often outside both
random_region: per_object
# The human's UserBot command order. Its target is the next MDP cell at the hand's own height
# (z = 0.96), so both orders give the same command; the released one is kept.
user_command: drop_z_first
repair:                         # MIQP repair (App. C, docs/domains.md §4.2)
  # Deterministic work limit (SCIP limits/nodes) instead of the reference's 2 s of wall time,
  # so that the repaired goals do not depend on the machine's load (docs/deviations.md §15).
  # At the limit the best feasible solution is used. The hardest of 3,300 CMA-style repairs
  # needed 40 nodes (docs/benchmarks.md §11); 10,000 nodes take longer than 2 s here.
  node_limit: 10000
  # Wall-clock safety net (SCIP limits/time), far above what node_limit needs: hitting it is a
  # counted scenario failure ("repair failed: safety time limit ..."), never a different result.
  safety_time_limit_s: 30.0
  half_size: 0.025001000000000002   # 0.025 + 1e-6: goal half size and the MIQP's margin
  seed: 0                           # SCIP randomization/randomseedshift (determinism)
