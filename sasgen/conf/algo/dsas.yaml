# DSAS: surrogate + CMA-MAEGA inner loop with surrogate gradients (docs/algorithms.md §3.2, §4, §5).
_target_: sasgen.algorithms.surrogate_assisted.DSAS
name: dsas
num_emitters: 8
batch_size: 37
selection_rule: filter
# Zero-parent quirk: with 'filter' selection and lr 1 an iteration without any new elite sends
# the solution point to the origin. keep (default): pyribs' and the paper's behaviour;
# skip: stay put (a fix; README, "Deviations").
# The other settings are the defaults of its class's schema,
# SurrogateAssistedSettings (sasgen/algorithms/surrogate_assisted.py).
