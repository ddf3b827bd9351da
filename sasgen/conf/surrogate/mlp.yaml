# Ablation: no occupancy stage; solution -> objective and measures with an MLP
# (the reference's unused occ_input=False variant, search.md §6.2):
# d -> 128 -> 256 -> 256 -> 256 -> 128 (Linear + BatchNorm + ReLU) -> Linear(128, 3).
name: mlp
model: mlp
reproduce_metadata_bug: false

architecture:
  mlp:
    hidden: [128, 256, 256, 256, 128]

training:
  epochs: 100                    # only the downstream net is trained (pred_epochs)
  occ_epochs: null
  pred_epochs: null
  lr: 1.0e-4
  occ_lr: null
  pred_lr: null
  batch_size: 64
  drop_last: true
  optimizer: adamw
  weight_decay: 0.01
  betas: [0.9, 0.999]
  warm_start: true
  max_loss: 1.0e8

inference:
  fast: true
  dtype: float32                 # no convolutions; the MLP always runs in float32
  channels_last: false
  jacobian_dtype: float32
  num_threads: null
  max_batch: 8192
