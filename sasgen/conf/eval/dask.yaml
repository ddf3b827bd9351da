# Dask distributed: a LocalCluster (workers = cores, 1 thread each) unless an address or a
# scheduler file names an existing cluster (ecosystem.md §6).
kind: dask
address: null
scheduler_file: null
n_workers: null
chunk_size: 16         # solutions per task (measured best on teleop: 16)
timeout_s: 60.0
dashboard: false       # true needs the dashboard extra (bokeh): pip install -e ".[dashboard]"
host: 127.0.0.1        # interface of the LocalCluster's scheduler, workers and dashboard
