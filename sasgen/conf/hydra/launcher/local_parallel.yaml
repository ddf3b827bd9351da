# Local parallel sweep: joblib (loky) processes. Keep n_jobs x threads <= cores; every job
# evaluates serially with one thread (eval=local), so n_jobs = cores.
#   python -m sasgen -m hydra/launcher=local_parallel algo=cma_mae seed=1,2
defaults:
  - joblib
  - _self_
n_jobs: 2
backend: loky
prefer: processes
