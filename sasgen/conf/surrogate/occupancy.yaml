# The paper's two-stage surrogate (App. B; search.md §6): occupancy predictor (deconvolution,
# 1x1 solution image -> 32x32 log-probabilities per channel) + downstream predictor (conv branch
# over the predicted log-occupancy + fully connected branch over the solution).
# Read by sasgen.surrogates.SurrogateModel (merged over its DEFAULT_CONFIG; unknown keys fail).
name: occupancy
model: occupancy                 # occupancy | mlp
reproduce_metadata_bug: false    # search.md §6.4: all grids of a batch = the first one's

architecture:
  occupancy:
    # ConvT(d->32, k4 s1 p0) 1->4, ConvT(32->16) 4->8, ConvT(16->8) 8->16 (k4 s2 p1), each
    # + BatchNorm + ReLU; ConvT(8->C) 16->32 + BatchNorm; log_softmax per channel (§6.1).
    hidden: [32, 16, 8]
  predictor:
    # auto: early fusion for 1 occupancy channel (teleop SAPredictNet), late fusion for 2
    # (collaboration PredictNet), search.md §6.2. Or force: early | late.
    fusion: auto
    # Conv(C->16) 32->16, Conv(16->32) 16->8, Conv(32->64) 8->4 (k4 s2 p1),
    # Conv(64->128, k4 s1 p0) 4->1; each + BatchNorm + LeakyReLU.
    conv_channels: [16, 32, 64, 128]
    leaky_slope: 0.01
    early:                       # solution -> 128 | concat conv (256) -> 256 -> 128 -> head(3)
      solution_hidden: [128]
      fused_hidden: [256, 128]
    late:                        # solution -> 128 -> 256 -> 128 | concat conv (256) -> head(3)
      solution_hidden: [128, 256, 128]
      fused_hidden: []

training:                        # search.md §6.3
  epochs: 100                    # per network and outer iteration (occ_epochs/pred_epochs override)
  occ_epochs: null
  pred_epochs: null
  lr: 1.0e-4
  occ_lr: null
  pred_lr: null
  batch_size: 64
  drop_last: true                # datasets smaller than one batch train on one batch of all data
  optimizer: adamw               # adamw (reference code) | adam (paper text; no weight decay)
  weight_decay: 0.01             # AdamW
  betas: [0.9, 0.999]
  warm_start: true               # weights + optimizer state persist across outer iterations
  max_loss: 1.0e8                # a batch loss above this (or NaN/inf) = divergence -> SurrogateError
  # CPU-setting levers (README, "CPU preset"); the paper's training has both off.
  standardize_targets: false     # learn per-output z-scores of [objective/N, m1, m2]
  min_steps: 0                   # raise the epochs of a retrain to at least this many steps
  fast_layers: true              # exact cheaper layer forms in training (sasgen/surrogates/fast_train.py)

inference:
  fast: true                     # BatchNorm-folded, sub-pixel FastSurrogateNet (same function, ~1e-5)
  # Convolution dtype: float32 | bfloat16 | float64 | auto (= bfloat16 where supported).
  # float32 (default) is the paper's precision. bfloat16 (AMX) makes the SAS / DSAS inner loop
  # 1.3-1.8x faster (benchmarks/inner_loop.py) but moves predictions by up to ~0.03-0.13 on
  # trained models: most elites change surrogate-archive cell, a third (collab1) to two thirds
  # (teleop) change downsample block -- less than the float32 surrogate's own in-sample error
  # against the true measures. README, "Surrogate inference precision". The CPU preset uses auto.
  dtype: float32
  channels_last: true
  jacobian_dtype: float32        # DSAS Jacobian net: float32 | float64
  num_threads: null              # torch.set_num_threads; null = torch default
  max_batch: 8192
