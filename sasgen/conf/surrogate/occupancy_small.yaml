# A smaller two-stage surrogate (issue: the surrogate's cost per real evaluation, lever 6): the
# paper's architecture (conf/surrogate/occupancy.yaml, App. B) with every layer's width halved,
# about a quarter of its convolution FLOPs. Not the paper's network: README, "Fast preset".
#   python -m sasgen experiment=fast surrogate=occupancy_small algo=dsas domain=teleop
defaults:
  - occupancy
  - _self_
name: occupancy_small

architecture:
  occupancy:
    hidden: [16, 8, 4]
  predictor:
    conv_channels: [8, 16, 32, 64]
    early:
      solution_hidden: [64]
      fused_hidden: [128, 64]
    late:
      solution_hidden: [64, 128, 64]
      fused_hidden: []
