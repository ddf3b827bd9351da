# Defaults of the report commands (not a Hydra app: key=value arguments are merged on top of the
# section of the command; schemas in sasgen/report/config.py).
#   python -m sasgen.report experiment=<name> [tracking_uri=...] [out=reports/<name>]
#   python -m sasgen.report.surrogate_table experiment=<name>
#   python -m sasgen.report.replay run_id=<id> [best | cell=i,j | measures=m1,m2]
#   python -m sasgen.report.explore run_id=<id> [top=K]
report:
  tracking_uri: sqlite:///mlflow.db
  out: null              # default reports/<experiment>
  domains: []            # e.g. [teleop, collab1, collab2]; empty = all, sorted
  algos: []              # empty = all, in the paper's order (dsas, sas, cma_mae, map_elites, random)
  group_by: []           # extra params that split groups, e.g. [domain.reg_coeff] (App. G.3)
  grid_points: 200       # common evaluation grid of the QD-score curves
  heatmap_run: first_seed   # first_seed | best (highest final QD-score)
  heatmap_scale: range      # range (the domain's objective_range) | data (min/max of the plotted archives)
  alpha: 0.05
  pool_budgets: false       # true: average runs of different budgets in one group (with a warning)
  log_to_mlflow: true
surrogate_table:
  tracking_uri: sqlite:///mlflow.db
  out: null
  domains: []
  algos: []
  group_by: []
  device: cpu
  batch_size: 1000
  log_to_mlflow: true
replay:
  tracking_uri: sqlite:///mlflow.db
  out: null              # default reports/replay/<run_id>/<pick>
  log_to_mlflow: true    # figures go under replay/<pick>/ of the replayed run
  gif:
    enabled: true
    frames: 60
    fps: 10
    width: 480
    height: 360
    trail: 40
explore:
  tracking_uri: sqlite:///mlflow.db
  out: null              # default reports/explore/<run_id>
  top: 10                # pre-render the 10 highest-objective (most challenging) elites ...
  blocks: true           # ... and the best elite of each downsample block
  downsample_dims: []    # empty = the domain's downsample_dims over the final archive
  log_to_mlflow: true    # the page goes under explorer/ of the explored run
  eval:
    kind: local          # dask: replays and pictures on Dask workers in parallel
    chunk_size: 1
    timeout_s: 60.0
  gif:
    enabled: true
    frames: 24
    fps: 8
    width: 320
    height: 240
    trail: 30
