# SLURM sweep through Hydra's submitit launcher (pip install -e ".[slurm]"): one job per
# config; point tracking.uri at an MLflow server reachable from the nodes (sqlite on NFS is
# fragile), e.g. tracking.uri=http://login-node:5000.
#   python -m sasgen -m hydra/launcher=slurm_cpu algo=dsas domain=collab1 seed=1,2,3,4,5
defaults:
  - submitit_slurm
  - _self_
timeout_min: 1440
cpus_per_task: 16
mem_gb: 32
tasks_per_node: 1
nodes: 1
array_parallelism: 64
partition: null
