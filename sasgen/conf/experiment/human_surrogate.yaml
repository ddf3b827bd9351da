# @package _global_
# App. G.2 (Table 3): collaboration I with human-policy search, DSAS and SAS, 5 trials each.
defaults:
  - override /algo: sas
  - override /domain: collab1_human
tracking:
  experiment: paper-human-search
hydra:
  sweeper:
    params:
      algo: dsas,sas
      domain: collab1_human
      seed: range(1,6)
