"""``python -m sasgen.report experiment=<name> [tracking.uri=...] [out=reports/<name>]``.

Writes the experiment report (see :mod:`sasgen.report.build`) to ``out`` and logs it as a new
``report`` run of the experiment. Exit status 0 on success, 2 on a usage error or when the
experiment has no finished runs.
"""

from __future__ import annotations

from sasgen.report.config import ReportConfig, print_written, run_command
from sasgen.report.tables import count


def main(argv: list[str] | None = None) -> int:
    """Command-line entry point."""

    def build(cfg):
        from sasgen.report.build import build_report

        return build_report(cfg)

    ran = run_command(argv, schema=ReportConfig, section="report", doc=__doc__,
                      command="python -m sasgen.report", build=build)
    if isinstance(ran, int):
        return ran
    cfg, outcome = ran
    print(f"report of {cfg.experiment}: {count(sum(len(g.runs) for g in outcome.groups), 'run')}, "
          f"{count(len(outcome.groups), 'group')} -> {outcome.out}")
    print_written(outcome.files, outcome.run_id)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
