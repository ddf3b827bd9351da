"""``python -m sasgen.report experiment=<name> [tracking_uri=...] [out=reports/<name>]``.

Writes the experiment report (see :mod:`sasgen.report.build`) to ``out`` and logs it as a new
``report`` run of the experiment. Exit status 0 on success, 2 on a usage error or when the
experiment has no finished runs.
"""

from __future__ import annotations

import logging
import sys

from sasgen.report.config import ReportConfig, UsageError, parse_args, usage


def main(argv: list[str] | None = None) -> int:
    """Command-line entry point."""
    argv = list(sys.argv[1:] if argv is None else argv)
    if any(a in ("-h", "--help", "help") for a in argv):
        print(__doc__)
        print(usage(ReportConfig, "python -m sasgen.report"))
        return 0
    logging.basicConfig(level=logging.INFO, format="[%(name)s] %(message)s")
    from sasgen.report.build import build_report

    try:
        cfg = parse_args(ReportConfig, "report", argv)
        outcome = build_report(cfg)
    except (UsageError, LookupError, ValueError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    print(f"report of {cfg.experiment}: {sum(len(g.runs) for g in outcome.groups)} runs, "
          f"{len(outcome.groups)} groups -> {outcome.out}")
    for f in outcome.files:
        print(f"  wrote {f}")
    if outcome.run_id:
        print(f"  logged as run {outcome.run_id} (artifacts report/)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
