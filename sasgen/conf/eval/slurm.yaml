# Dask workers as SLURM jobs (dask-jobqueue's SLURMCluster; pip install -e ".[slurm]"). The
# scheduler runs in the sasgen process on eval.host; the jobs' settings and their defaults are
# the schema's (EvalConfig in sasgen/config/schemas.py): eval.jobs 1, eval.cores 1 (worker
# processes per job, one thread each), eval.memory 2GB, eval.walltime 01:00:00, eval.queue null
# (the default partition), eval.wait_s 600 for all workers to join.
#   python -m sasgen algo=dsas domain=collab1 eval=slurm eval.jobs=8 eval.cores=4 eval.host=$(hostname)
kind: dask
cluster: slurm
