"""The surrogate error tables (paper Table 1's form) have one MAE column per measure.

The per-run table (:func:`~sasgen.report.tables.logged_surrogate_table`, the report's
``surrogate_logged.*``) and the cross-run one (:func:`~sasgen.report.surrogate_table.
aggregate_pairs`, ``surrogate_table.*``) both go through
:func:`~sasgen.report.tables.surrogate_markdown`. The paper's two measures give the output
pinned here byte for byte; one and three measures give one and three columns. The objective's
column carries the unit of the domain's objective (``Objective.unit``, logged as
``facts.objective_unit``): seconds for the paper's domains.
"""

from __future__ import annotations

import pandas as pd
import pytest

from sasgen.report.runs import Group, RunRecord
from sasgen.report.surrogate_table import aggregate_pairs
from sasgen.report.tables import logged_surrogate_table, surrogate_markdown

TELEOP = ("goal_distance", "variation")


#: The objective's unit per domain (the paper's in seconds, the test domains' without one).
UNITS = {"teleop": "s", "threemeasuredomain": "", "onemeasuredomain": ""}

THREE = ("length", "mean_x", "mean_y")


def _md(df: pd.DataFrame, title: str = "T", note: str = "N") -> str:
    """The table's Markdown with the domains' objective units, as the report gives them."""
    return surrogate_markdown(df, title=title, note=note, objective_units=UNITS)

#: Final logged metrics of two seeds (measure MAEs by measure name).
LOGGED = [
    {"mae_objective": 0.5, "cell_hit": 0.25, "cell_manhattan": 3.0,
     "goal_distance": 0.01, "variation": 0.002, "length": 0.1, "mean_x": 0.2, "mean_y": 0.3},
    {"mae_objective": 0.7, "cell_hit": 0.5, "cell_manhattan": 2.0,
     "goal_distance": 0.03, "variation": 0.004, "length": 0.3, "mean_x": 0.4, "mean_y": 0.5},
]


def _group(domain: str, names) -> Group:
    runs = []
    for seed, m in enumerate(LOGGED, start=1):
        metrics = {"surrogate/mae_objective": m["mae_objective"],
                   "surrogate/cell_hit": m["cell_hit"],
                   "surrogate/cell_manhattan": m["cell_manhattan"]}
        metrics.update({f"surrogate/mae_{n}": m[n] for n in names})
        runs.append(RunRecord(run_id=f"{domain}{seed}", experiment_id="1", name=f"r{seed}",
                              algo="sas", domain=domain, seed=seed, params={},
                              metrics=metrics, tags={}, label="sas"))
    return Group(domain=domain, label="sas", algo="sas", runs=runs)


def _pairs(domain: str, names) -> pd.DataFrame:
    rows = []
    for (a, b), m in zip((("a", "b"), ("b", "a")), LOGGED):
        rows.append({"domain": domain, "algo": "sas", "label": "sas", "test_run": a,
                     "test_seed": 1, "model_run": b, "model_seed": 2,
                     "mae_objective": m["mae_objective"], "cell_hit": m["cell_hit"],
                     "cell_manhattan": m["cell_manhattan"], "n": 2, "n_finite": 2,
                     **{f"mae_{n}": m[n] for n in names}})
    return pd.DataFrame(rows)


HEADER_2 = ("| Domain | Algorithm | n | objective MAE (s) | measure 1 MAE | measure 2 MAE | "
            "cell hit | Manhattan distance |\n|---|---|---|---|---|---|---|---|\n")
ROW_2 = ("| teleop | SAS | 2 | 0.600 ± 0.100 | goal_distance: 0.0200 ± 0.0100 | "
         "variation: 0.0030 ± 0.0010 | 0.375 ± 0.125 | 2.50 ± 0.50 |\n")
CSV_2 = ("domain,algo,label,n,mae_objective_mean,mae_objective_se,measure_1,mae_measure_1_mean,"
         "mae_measure_1_se,measure_2,mae_measure_2_mean,mae_measure_2_se,cell_hit_mean,"
         "cell_hit_se,manhattan_mean,manhattan_se\n")
VALUES_2 = "0.6,0.09999999999999998,goal_distance,0.02,0.01,variation,0.003,0.001,0.375,0.125,2.5,0.5\n"


def test_two_measures_per_run_table_is_pinned():
    df = logged_surrogate_table([_group("teleop", TELEOP)], measure_names={"teleop": TELEOP})
    assert _md(df) == f"# T\n\nN\n\n{HEADER_2}{ROW_2}"
    assert df.to_csv(index=False) == CSV_2 + "teleop,sas,sas,2," + VALUES_2


def test_two_measures_cross_run_table_is_pinned():
    df = aggregate_pairs(_pairs("teleop", TELEOP), {"teleop": TELEOP})
    assert _md(df, "X", "Y") == f"# X\n\nY\n\n{HEADER_2}{ROW_2}"
    assert df.to_csv(index=False) == (CSV_2.replace(",n,", ",n,n_runs,")
                                      + "teleop,sas,sas,2,2," + VALUES_2)


def test_empty_table_is_pinned():
    df = logged_surrogate_table([], measure_names={})
    assert _md(df, "E") == "# E\n\nN\n\n(no run with a surrogate)\n"
    assert df.to_csv(index=False) == CSV_2


def test_metric_names_stand_in_for_the_domain_facts():
    """Without the domain's names, the logged ``surrogate/mae_<measure>`` keys name them."""
    df = logged_surrogate_table([_group("teleop", TELEOP)])
    assert _md(df) == f"# T\n\nN\n\n{HEADER_2}{ROW_2}"


ROW_3 = ("| threemeasuredomain | SAS | 2 | 0.600 ± 0.100 | length: 0.2000 ± 0.1000 | "
         "mean_x: 0.3000 ± 0.1000 | mean_y: 0.4000 ± 0.1000 | 0.375 ± 0.125 | 2.50 ± 0.50 |\n")
HEADER_3 = ("| Domain | Algorithm | n | objective MAE | measure 1 MAE | measure 2 MAE | "
            "measure 3 MAE | cell hit | Manhattan distance |\n"
            "|---|---|---|---|---|---|---|---|---|\n")


@pytest.mark.parametrize("table", ["logged", "cross-run"])
def test_three_measures_get_three_columns(table):
    names = {"threemeasuredomain": THREE}
    if table == "logged":
        df = logged_surrogate_table([_group("threemeasuredomain", THREE)], measure_names=names)
    else:
        df = aggregate_pairs(_pairs("threemeasuredomain", THREE), names)
    assert _md(df) == f"# T\n\nN\n\n{HEADER_3}{ROW_3}"
    assert list(df["measure_3"]) == ["mean_y"]
    assert df["mae_measure_3_mean"].iloc[0] == pytest.approx(0.4)
    assert list(df.columns[-4:]) == ["cell_hit_mean", "cell_hit_se", "manhattan_mean",
                                     "manhattan_se"]


def test_domains_of_two_and_three_measures_share_a_table():
    """The columns follow the domain of most measures; the others' cells show a dash."""
    groups = [_group("teleop", TELEOP), _group("threemeasuredomain", THREE)]
    df = logged_surrogate_table(groups, measure_names={"teleop": TELEOP,
                                                       "threemeasuredomain": THREE})
    text = _md(df)
    assert text == (f"# T\n\nN\n\n{HEADER_3}"
                    + ROW_2.replace(" | 0.375", " | – | 0.375").replace("0.100 |", "0.100 s |")
                    + ROW_3)


def test_one_measure_gets_one_column():
    df = logged_surrogate_table([_group("onemeasuredomain", ("length",))])
    text = _md(df)
    assert "| measure 1 MAE | cell hit |" in text and "measure 2" not in text
    assert "| length: 0.2000 ± 0.1000 | 0.375 ± 0.125 |" in text


def test_the_objective_column_takes_the_domains_unit():
    """The header names the objective's unit, not seconds for every domain: a domain in metres
    gets metres, one without a unit (or a table given no units) gets none."""
    df = logged_surrogate_table([_group("teleop", TELEOP)], measure_names={"teleop": TELEOP})

    def header(**kwargs) -> str:
        return surrogate_markdown(df, title="T", note="N", **kwargs).split("\n")[4]

    assert header(objective_units={"teleop": "s"}) == HEADER_2.split("\n")[0]
    assert "| objective MAE (m) |" in header(objective_units={"teleop": "m"})
    assert "| objective MAE |" in header(objective_units={"teleop": ""})
    assert "| objective MAE |" in header()
    assert "(s)" not in header()
