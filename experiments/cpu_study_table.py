"""The CPU study's table: QD-score and coverage at equal real-evaluation budgets (mean ± SEM).

    python experiments/cpu_study_table.py experiment=cpu-study [tracking.uri=sqlite:///mlflow.db]
        [budgets=[2000,3000]] [out=reports/cpu-study/cpu_study.md]

Rows are (candidate, algorithm): the ``study.candidate`` param that experiments/cpu_study.sh
sets, and the run's algorithm. A model-free run counts at its own budget. A surrogate run
counts at its own budget and at every smaller one: there the value is the one logged at its
last outer iteration with at most B real evaluations (an outer iteration evaluates one pick
per covered downsample block, up to 100, so this is up to ~100 evaluations short of B, which
can only favour the baselines). The ``evals`` column gives the mean evaluations behind each
row; the wall time runs from the run's start to that point.
"""

from __future__ import annotations

import math
import sys
from collections import defaultdict
from pathlib import Path

from omegaconf import OmegaConf

from sasgen.algorithms.registry import BUILTINS
from sasgen.report.runs import client_for, fetch_runs, metric_history
from sasgen.report.stats import mean_se

DEFAULTS = {"experiment": "cpu-study", "tracking_uri": "sqlite:///mlflow.db",
            "budgets": [2000, 3000], "out": None}


def _at_budget(client, run, budget: int) -> dict[str, float] | None:
    history = client.get_metric_history(run.run_id, "evals/total")
    evals = {int(m.step): float(m.value) for m in sorted(history, key=lambda m: (m.step, m.timestamp))}
    steps = [s for s, v in sorted(evals.items()) if int(round(v)) <= budget]
    if not steps:
        return None
    step = steps[-1]
    qd = metric_history(client, run.run_id, "archive/qd_score")
    cov = metric_history(client, run.run_id, "archive/coverage")
    stamp = max(m.timestamp for m in history if m.step == step)
    start = client.get_run(run.run_id).info.start_time
    return {"qd": qd[step], "coverage": cov[step], "evals": evals[step],
            "wall_min": (stamp - start) / 60000.0}


def build_table(uri: str, experiment: str, budgets: list[int]) -> list[dict]:
    client = client_for(uri, must_exist=True)
    runs = fetch_runs(client, [experiment])
    cells: dict[tuple[str, str, int], list[dict]] = defaultdict(list)
    for run in runs:
        candidate = str(run.param("study.candidate", "?"))
        for budget in budgets:
            if int(run.param("budget", 0)) < budget:
                continue
            if run.algo in ("cma_mae", "random", "map_elites") and int(run.param("budget")) != budget:
                continue  # model-free runs count at their own budget only (batches overshoot)
            point = _at_budget(client, run, budget)
            if point is not None:
                cells[(candidate, run.algo, budget)].append({"seed": run.seed, **point})
    rows = []
    order = {b.name: i for i, b in enumerate(BUILTINS)}
    for (candidate, algo, budget), pts in sorted(
            cells.items(), key=lambda kv: (kv[0][2], kv[0][0] == "baseline", kv[0][0],
                                           order.get(kv[0][1], 99))):
        qd_m, qd_se, n = mean_se([p["qd"] for p in pts])
        cov_m, cov_se, _ = mean_se([p["coverage"] for p in pts])
        wall_m, wall_se, _ = mean_se([p["wall_min"] for p in pts])
        evals = sum(p["evals"] for p in pts) / len(pts)
        rows.append({"budget": budget, "candidate": candidate, "algo": algo, "n": n, "evals": evals,
                     "seeds": sorted(p["seed"] for p in pts), "qd": qd_m, "qd_se": qd_se,
                     "cov": cov_m, "cov_se": cov_se, "wall": wall_m, "wall_se": wall_se})
    return rows


def _pm(m: float, se: float, fmt: str) -> str:
    if not math.isfinite(se):
        return f"{m:{fmt}}"
    return f"{m:{fmt}} ± {se:{fmt}}"


def to_markdown(rows: list[dict]) -> str:
    lines = ["| budget | setting | algorithm | n | evals | QD-score | coverage | wall time (min) |",
             "|---|---|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['budget']:,} | {r['candidate']} | {r['algo']} | {r['n']} | "
                     f"{r['evals']:,.0f} | "
                     f"{_pm(r['qd'], r['qd_se'], ',.0f')} | {_pm(r['cov'], r['cov_se'], '.3f')} | "
                     f"{_pm(r['wall'], r['wall_se'], '.1f')} |")
    return "\n".join(lines) + "\n"


def main(argv: list[str]) -> int:
    # tracking.uri= (a run's key) is tracking_uri= here too (sasgen.report.config.KEY_ALIASES)
    argv = [f"tracking_uri={a.split('=', 1)[1]}" if a.startswith("tracking.uri=") else a
            for a in argv]
    cfg = OmegaConf.merge(OmegaConf.create(DEFAULTS), OmegaConf.from_dotlist(argv))
    rows = build_table(str(cfg.tracking_uri), str(cfg.experiment), [int(b) for b in cfg.budgets])
    text = to_markdown(rows)
    print(text, end="")
    if cfg.out:
        out = Path(str(cfg.out))
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text(text)
        print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
