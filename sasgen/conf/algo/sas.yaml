# SAS: surrogate + CMA-MAE inner loop (docs/algorithms.md §3.3, §4, §5).
_target_: sasgen.algorithms.surrogate_assisted.SAS
name: sas
num_emitters: 8
batch_size: 37
# The other settings are the defaults of its class's schema,
# SurrogateAssistedSettings (sasgen/algorithms/surrogate_assisted.py).
