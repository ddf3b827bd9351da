# A random walk from the final archive's elites (docs/extending.md §5), my_algorithm.py.
_target_: my_algorithm.RandomWalk   # its class, a dotted path (module.Class), as for a domain
name: my_random_walk
batch_size: 20
step_size: 0.1   # Gaussian step, a fraction of each θ entry's nominal range (RandomWalkSettings)
