# Dask distributed: a LocalCluster (workers = cores, 1 thread each) unless eval.address or
# eval.scheduler_file names an existing cluster, or eval.cluster=slurm starts the workers as
# SLURM jobs (preset eval=slurm, conf/eval/slurm.yaml). The other settings and their defaults
# are the schema's (EvalConfig in sasgen/config/schemas.py): chunk_size 16 solutions per task
# (measured best on teleop), timeout_s 60, dashboard false (true needs the dashboard extra,
# bokeh), host 127.0.0.1.
kind: dask
