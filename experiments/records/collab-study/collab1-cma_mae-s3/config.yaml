algo:
  _target_: sasgen.algorithms.model_free.CMAMAE
  name: cma_mae
  num_emitters: 8
  batch_size: 37
  ranker: imp
  selection_rule: mu
  restart_rule: basic
domain:
  _target_: sasgen.domains.collab.CollabDomain
  name: collab1
  label: Collaboration I
  x0:
  - 0.0
  - 0.0
  - 0.0
  - 0.0
  - 0.0
  - 0.0
  - 0.0
  - 0.0
  - 0.0
  sigma0: 1.0
  theta_scale: none
  map_elites:
    x0:
    - 0.0
    - 0.6
    - 0.05
    - 0.0
    - 0.6
    - 0.05
    - 0.0
    - 0.6
    - 0.05
    sigma:
    - 0.1
    batch_size: 30
  final_archive:
    dims:
    - 27
    - 65
    ranges:
    - - 0.05
      - 0.32
    - - 0.35
      - 1.0
    learning_rate: null
    threshold_min: null
  search_archive:
    dims:
    - 27
    - 65
    - 2
    - 2
    - 2
    ranges:
    - - 0.05
      - 0.32
    - - 0.35
      - 1.0
    - - -0.16
      - 0.16
    - - -0.16
      - 0.16
    - - -0.16
      - 0.16
    learning_rate: 0.1
    threshold_min: 0.0
  downsample_dims:
  - 9
  - 13
  - 1
  - 1
  - 1
  objective_norm: 100.0
  reg_coeff: 1.0
  measures: dist_gp
  objective: time
  human_search: false
  max_time: 100.0
  human_vel_coeff: 0.5
  softmax_temperature: 1000.0
  self_collision: true
  collision_schedule: bounded
  human_penalty: reference
  shared_goal_cell: own_goal
  random_region: per_object
  user_command: drop_z_first
  repair:
    node_limit: 10000
    safety_time_limit_s: 30.0
    half_size: 0.025001000000000002
    seed: 0
surrogate:
  name: occupancy
  model: occupancy
  reproduce_metadata_bug: false
  architecture:
    occupancy:
      hidden:
      - 32
      - 16
      - 8
    predictor:
      fusion: auto
      conv_channels:
      - 16
      - 32
      - 64
      - 128
      leaky_slope: 0.01
      early:
        solution_hidden:
        - 128
        fused_hidden:
        - 256
        - 128
      late:
        solution_hidden:
        - 128
        - 256
        - 128
        fused_hidden: []
    mlp: null
  training:
    epochs: 100
    occ_epochs: null
    pred_epochs: null
    lr: 0.0001
    occ_lr: null
    pred_lr: null
    batch_size: 64
    drop_last: true
    optimizer: adamw
    weight_decay: 0.01
    betas:
    - 0.9
    - 0.999
    warm_start: true
    max_loss: 100000000.0
    standardize_targets: false
    min_steps: 0
    steps: null
    occ_steps: null
    new_share: 0.0
    holdout: 0.0
    holdout_every: 20
    holdout_patience: 2
    fast_layers: true
  inference:
    fast: true
    dtype: float32
    channels_last: true
    jacobian_dtype: float32
    num_threads: null
    max_batch: 8192
    tf32: false
eval:
  kind: local
  address: null
  scheduler_file: null
  n_workers: null
  chunk_size: 16
  timeout_s: 60.0
  timeout_retry_factor: 4.0
  dashboard: false
  host: 127.0.0.1
  isolation: process
  cluster: null
  jobs: 1
  cores: 1
  memory: 2GB
  walltime: 01:00:00
  queue: null
  wait_s: 600.0
tracking:
  enabled: true
  uri: sqlite:////work/collab_study/mlflow.db
  experiment: collab-study
  run_name: null
seed: 3
budget: 2000
device: auto
progress: false
resume: null
checkpoint: true
threads: 2
