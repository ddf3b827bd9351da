# sasgen: one experiment = one algorithm on one domain (paper Sec. 5).
#   python -m sasgen algo=dsas domain=collab1
#   python -m sasgen -m algo=random,cma_mae domain=teleop seed=1,2,3
defaults:
  - config_schema
  - algo: cma_mae
  - domain: teleop
  - surrogate: occupancy
  - eval: local
  - optional tuning: ${algo}_${domain}
  - _self_
  - experiment: null   # last: an experiment bundle overrides everything above

seed: 0
budget: 10000          # total real evaluations (paper: 10,000)
device: auto           # auto | cpu | cuda (surrogate training and inference)
progress: true         # progress bar (silent when stdout is not a terminal)
resume: null           # path of a run dir to continue (see README, "Resume")
checkpoint: true

# tracking (enabled; uri $MLFLOW_TRACKING_URI when set, else sqlite:///mlflow.db; experiment
# sasgen): TrackingConfig's defaults

hydra:
  callbacks:
    mlflow_sweep:
      _target_: sasgen.tracking.hydra_callback.MlflowSweepCallback
  job:
    name: sasgen
    chdir: false
    config:
      override_dirname:
        exclude_keys: [resume, tracking.uri, tracking.experiment, hydra.sweep.dir]
  run:
    # pid: two identical launches in the same second still get folders of their own
    dir: outputs/${now:%Y-%m-%d}/${now:%H-%M-%S}_${hydra.runtime.choices.algo}_${hydra.runtime.choices.domain}_s${seed}_p${sasgen.pid:}
  sweep:
    dir: multirun/${now:%Y-%m-%d}/${now:%H-%M-%S}_p${sasgen.pid:}
    subdir: ${hydra.job.num}_${hydra.job.override_dirname}
