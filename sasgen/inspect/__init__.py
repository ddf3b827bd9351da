"""Re-simulating archived scenarios: replay one elite, or explore a whole archive.

Unlike :mod:`sasgen.report` (MLflow -> tables and figures), these commands run the domain again
on stored solutions and seeds, check that the result reproduces, and draw it with the domain's
own hooks (:meth:`~sasgen.domains.Domain.draw_topdown`, :meth:`~sasgen.domains.Domain.animate`):

- ``python -m sasgen.inspect.replay run_id=<id> [best | cell=i,j | measures=m1,m2]``
  (:mod:`sasgen.inspect.replay`);
- ``python -m sasgen.inspect.explore run_id=<id> [top=K]``: the scenario explorer, one
  self-contained HTML page (:mod:`sasgen.inspect.explore`, page model in
  :mod:`sasgen.inspect.explore_model`).

Their settings are :mod:`sasgen.inspect.config`'s (site overrides in ``conf/report.yaml``); the
``key=value`` parser and the MLflow reader are the report's (:mod:`sasgen.report.config`,
:mod:`sasgen.report.runs`).
"""
