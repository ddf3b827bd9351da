"""Results of experiments: paper-style tables, curves, archive heatmaps and scenario replays.

Commands (``key=value`` arguments; defaults in :mod:`sasgen.report.config`, site overrides in
``conf/report.yaml``):

- ``python -m sasgen.report experiment=<name>``: QD-score table (Table 2 / 3), significance
  tests, QD-score curves, final-archive heatmaps (Fig. 8-9), logged surrogate errors
  (:mod:`sasgen.report.build`).
- ``python -m sasgen.report.surrogate_table experiment=<name>``: cross-run surrogate errors,
  the paper's Table 1 procedure (:mod:`sasgen.report.surrogate_table`).
- ``python -m sasgen.report.replay run_id=<id> [best | cell=i,j | measures=m1,m2]``:
  re-simulate an archived elite, check it reproduces, render it (:mod:`sasgen.report.replay`).
- ``python -m sasgen.report.explore run_id=<id> [top=K]``: the scenario explorer, one
  self-contained HTML page of the run's archive with pre-rendered, replay-checked scenarios
  (:mod:`sasgen.report.explore`).

Modules: ``config`` (settings, parser), ``runs`` (MLflow access, grouping), ``stats``,
``tables``, ``curves``, ``heatmaps``, ``domain_info``, ``surrogate_eval``, ``publish``,
``layout`` / ``topdown`` / ``animation`` (replay rendering), ``explore_model`` /
``explore_links`` (the explorer's page model and the report's links to it).
"""
