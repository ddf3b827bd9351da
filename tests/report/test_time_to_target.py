"""Time to target (``target=``): first crossings on hand-made histories, then the whole report.

The hand-made experiment: two groups of three seeds on one domain, logged every 10 evaluations
(steps 0, 10, 20, 30; ``time/total_s`` not logged at step 0, as ``sasgen.run`` does):

======  =================  ========================
run     QD-score           time/total_s (s)
======  =================  ========================
sas 1   0, 50, 100, 150    –, 5, 10, 15
sas 2   0, 80, 120, 160    –, 4, 9, 14
sas 3   0, 30, 60, 90      –, 6, 12, 18
cma 1   0, 20, 40, 60      –, 1, 2, 3
cma 2   0, 30, 100, 110    –, 1.5, 2.5, 3.5
cma 3   0, 10, 20, 30      –, 1, 2, 3
======  =================  ========================

Target 100: sas 1 reaches it exactly at 20 evaluations (10 s), sas 2 at 20 (9 s), sas 3 never;
cma 2 exactly at 20 (2.5 s), the others never.
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest
from report_support import REPORT_EXPERIMENT, png_is_nontrivial

from sasgen.report.config import ReportConfig, parse_args
from sasgen.report.curves import curves_on_grid
from sasgen.report.runs import Group, Names, RunRecord, metric_history
from sasgen.report.time_to_target import (
    CPU_COUNT_TAG,
    CPU_MODEL_TAG,
    break_even,
    check_references,
    crossings_frame,
    first_crossing,
    history_from_metrics,
    machine_note,
    parse_target,
    plot_time_curves,
    resolve_targets,
    time_curves,
    time_to_target_markdown,
    time_to_target_table,
    value_at,
)

STEPS = (0, 10, 20, 30)
FAKE = {
    ("sas", 1): ([0, 50, 100, 150], [5, 10, 15]),
    ("sas", 2): ([0, 80, 120, 160], [4, 9, 14]),
    ("sas", 3): ([0, 30, 60, 90], [6, 12, 18]),
    ("cma_mae", 1): ([0, 20, 40, 60], [1, 2, 3]),
    ("cma_mae", 2): ([0, 30, 100, 110], [1.5, 2.5, 3.5]),
    ("cma_mae", 3): ([0, 10, 20, 30], [1, 2, 3]),
}


def _record(algo: str, seed: int, *, budget: int = 30, tags: dict | None = None,
            label: str | None = None) -> RunRecord:
    qd = FAKE[(algo, seed)][0]
    return RunRecord(run_id=f"{algo}-{seed}", experiment_id="0", name="", algo=algo,
                     domain="toy", seed=seed, params={"budget": str(budget)},
                     metrics={"archive/qd_score": float(qd[-1])}, tags=dict(tags or {}),
                     label=label or algo)


@pytest.fixture
def fake():
    """``(groups, histories)`` of the table in the module docstring."""
    groups = [Group(domain="toy", label=algo, algo=algo, budget=30,
                    runs=[_record(algo, s) for s in (1, 2, 3)]) for algo in ("sas", "cma_mae")]
    histories = {}
    for (algo, seed), (qd, secs) in FAKE.items():
        histories[f"{algo}-{seed}"] = history_from_metrics(
            run_id=f"{algo}-{seed}", qd=dict(zip(STEPS, map(float, qd))),
            evals={s: float(s) for s in STEPS}, seconds=dict(zip(STEPS[1:], map(float, secs))))
    return groups, histories


# ---------------------------------------------------------------------------------- pure parts


def test_parse_target_forms():
    assert parse_target("8915").value == 8915.0 and parse_target("8915").reference is None
    t = parse_target(" cma_mae@3000 ")
    assert (t.text, t.reference, t.at_evals, t.value) == ("cma_mae@3000", "cma_mae", 3000, None)
    t = parse_target("cma_mae (budget=300)@1_000")
    assert (t.reference, t.at_evals) == ("cma_mae (budget=300)", 1000)
    assert (parse_target("cma_mae").reference, parse_target("cma_mae").at_evals) == ("cma_mae",
                                                                                   None)
    for bad in ("", "nan", "inf", "@300", "cma_mae@", "cma_mae@lots"):
        with pytest.raises(ValueError, match="target="):
            parse_target(bad)


def test_cli_accepts_target_lists():
    base = ["experiment=x"]
    assert list(parse_args(ReportConfig, "report", base).target) == []
    assert list(parse_args(ReportConfig, "report", base + ["target=cma_mae"]).target) == [
        "cma_mae"]
    cfg = parse_args(ReportConfig, "report", base + ["target=cma_mae@3000,8915"])
    assert list(cfg.target) == ["cma_mae@3000", "8915"]
    cfg = parse_args(ReportConfig, "report", base + ["target=[sas,random@20]"])
    assert list(cfg.target) == ["sas", "random@20"]


def test_history_alignment_fills_only_step_zero(fake):
    _, histories = fake
    h = histories["sas-1"]
    np.testing.assert_array_equal(h.evals, [0, 10, 20, 30])
    np.testing.assert_array_equal(h.qd, [0, 50, 100, 150])
    np.testing.assert_array_equal(h.seconds, [0, 5, 10, 15])  # 0 s before the first iteration
    gap = history_from_metrics(run_id="g", qd={0: 0.0, 10: 5.0, 20: 9.0},
                               evals={0: 0.0, 10: 10.0, 20: 20.0}, seconds={20: 3.0})
    assert gap.seconds[0] == 0.0 and math.isnan(gap.seconds[1]) and gap.seconds[2] == 3.0
    # No evals/total history: the step is the evaluation count.
    bare = history_from_metrics(run_id="b", qd={0: 0.0, 7: 1.0}, evals={}, seconds={7: 2.0})
    np.testing.assert_array_equal(bare.evals, [0, 7])


def test_first_crossing_known_values(fake):
    _, hs = fake
    cross = {rid: first_crossing(evals=h.evals, qd=h.qd, seconds=h.seconds, target=100.0)
             for rid, h in hs.items()}
    assert cross["sas-1"] == (20.0, 10.0)  # exactly equal counts as reached
    assert cross["sas-2"] == (20.0, 9.0)  # 80 < 100 at 10, 120 at 20: no interpolation
    assert cross["cma_mae-2"] == (20.0, 2.5)
    for rid in ("sas-3", "cma_mae-1", "cma_mae-3"):
        assert all(math.isnan(v) for v in cross[rid]), rid
    h = hs["sas-1"]
    assert first_crossing(evals=h.evals, qd=h.qd, seconds=h.seconds, target=0.0) == (0.0, 0.0)
    assert first_crossing(evals=h.evals, qd=h.qd, seconds=h.seconds, target=100.5) == (30., 15.)
    assert all(math.isnan(v) for v in first_crossing(evals=h.evals, qd=h.qd, seconds=h.seconds,
                                                     target=math.nan))


def test_value_at_is_the_last_logged_point_not_above(fake):
    _, hs = fake
    h = hs["sas-2"]
    assert value_at(evals=h.evals, qd=h.qd, at=15) == 80.0
    assert value_at(evals=h.evals, qd=h.qd, at=20) == 120.0  # a point at exactly 20 counts
    assert value_at(evals=h.evals, qd=h.qd, at=1000) == 160.0
    assert math.isnan(value_at(evals=h.evals, qd=h.qd, at=-1))


def test_targets_from_reference_groups(fake):
    groups, hs = fake
    specs = [parse_target(t) for t in ("cma_mae", "sas@15", "70")]
    final, at15, fixed = resolve_targets(specs, groups=groups, histories=hs)
    assert final.value == pytest.approx((60 + 110 + 30) / 3)
    assert "mean final QD-score of CMA-MAE (n=3 runs)" in final.definition
    assert at15.value == pytest.approx((50 + 80 + 30) / 3)
    assert "at 15 evaluations" in at15.definition and "n=3 of 3" in at15.definition
    assert fixed.value == 70.0 and fixed.definition == "fixed QD-score 70"
    # A run whose budget is below the reading point is not part of the reference mean.
    short = Group(domain="toy", label="sas", algo="sas", budget=None,
                  runs=[_record("sas", 1), _record("sas", 2), _record("sas", 3, budget=10)])
    (t,) = resolve_targets([parse_target("sas@15")], groups=[short], histories=hs)
    assert t.value == pytest.approx((50 + 80) / 2) and "n=2 of 3" in t.definition
    (t,) = resolve_targets([parse_target("sas@40")], groups=[short], histories=hs)
    assert not t.defined and "budget ≥ 40" in t.definition


def test_reference_errors(fake):
    groups, hs = fake
    with pytest.raises(ValueError, match="no group 'map_elites' in any domain"):
        check_references([parse_target("map_elites")], groups=groups)
    two = [Group(domain="toy", label=f"sas (budget={b})", algo="sas", budget=b,
                 runs=[_record("sas", 1, budget=b)]) for b in (30, 40)]
    with pytest.raises(ValueError, match="2 groups of sas"):
        resolve_targets([parse_target("sas")], groups=two, histories=hs)
    (t,) = resolve_targets([parse_target("sas (budget=40)")], groups=two, histories=hs)
    assert t.value == 150.0
    # Named in one domain only: undefined (not an error) in the other.
    other = Group(domain="other", label="random", algo="random", budget=30,
                  runs=[_record("sas", 1)])
    targets = resolve_targets([parse_target("cma_mae")], groups=[*groups, other], histories=hs)
    assert [t.defined for t in targets] == [True, False]


def test_table_mean_se_and_n_reached(fake):
    groups, hs = fake
    targets = resolve_targets([parse_target("100"), parse_target("1000")], groups=groups,
                              histories=hs)
    df = time_to_target_table(targets, groups=groups, histories=hs)
    assert list(df["label"]) == ["sas", "cma_mae", "sas", "cma_mae"]
    sas = df[(df["target"] == "100") & (df["label"] == "sas")].iloc[0]
    assert (sas["n_reached"], sas["n_total"]) == (2, 3)
    assert (sas["evals_mean"], sas["evals_se"]) == (20.0, 0.0)
    # Seconds 10 and 9: mean 9.5, SE = std(ddof=1) / sqrt(2) = |10 - 9| / 2.
    assert sas["seconds_mean"] == pytest.approx(9.5)
    assert sas["seconds_se"] == pytest.approx(0.5)
    cma = df[(df["target"] == "100") & (df["label"] == "cma_mae")].iloc[0]
    assert (cma["n_reached"], cma["evals_mean"], cma["seconds_mean"]) == (1, 20.0, 2.5)
    assert math.isnan(cma["seconds_se"])
    never = df[df["target"] == "1000"]
    assert list(never["n_reached"]) == [0, 0] and never["evals_mean"].isna().all()

    md = time_to_target_markdown(df, experiment="toy", machine=machine_note(
        [r for g in groups for r in g.runs]))
    assert "| SAS | 30 | 2 / 3 | 20 ± 0 | 9.5 ± 0.5 |" in md
    assert "| CMA-MAE | 30 | 1 / 3 | 20 | 2.5 |" in md
    assert "| SAS | 30 | 0 / 3 | not reached | not reached |" in md
    assert "Target QD-score **100.00**: fixed QD-score 100." in md
    assert "not recorded" in md and "never imputed" in md

    runs = crossings_frame(targets, groups=groups, histories=hs)
    assert len(runs) == 2 * 6
    hit = runs[(runs["target"] == "100") & runs["reached"]]
    assert sorted(hit["run_id"]) == ["cma_mae-2", "sas-1", "sas-2"]


def test_break_even_cases():
    # 8 s of surrogate work and 20 evaluations vs 0.3 s and 30: equal at 7.7 / 10 s per eval.
    c, kind = break_even(evals=20, other=8.0, ref_evals=30, ref_other=0.3)
    assert kind == "above" and c == pytest.approx(0.77)
    assert break_even(evals=20, other=0.1, ref_evals=30, ref_other=0.3)[1] == "always"
    c, kind = break_even(evals=40, other=0.1, ref_evals=30, ref_other=0.3)  # more evals, less other
    assert kind == "below" and c == pytest.approx(0.02)
    assert break_even(evals=40, other=1.0, ref_evals=30, ref_other=0.3)[1] == "never"
    assert break_even(evals=30, other=1.0, ref_evals=30, ref_other=0.3)[1] == "never"
    assert break_even(evals=30, other=0.1, ref_evals=30, ref_other=0.3)[1] == "always"
    c, kind = break_even(evals=math.nan, other=1.0, ref_evals=30, ref_other=0.3)
    assert kind == "" and math.isnan(c)


def test_break_even_against_the_reference_group():
    """sas: QD 0, 50, 100, 150 at 5, 10, 15 s, 1 s of real evaluations per iteration;
    cma_mae: QD 0, 20, 40, 60 at 1, 2, 3 s, 0.9 s per iteration. Target ``cma_mae`` (60):
    sas crosses at 20 evaluations (10 s, 2 s evaluating: 8 s other), cma_mae at 30 (3 s,
    2.7 s evaluating: 0.3 s other) -> break-even (8 - 0.3) / (30 - 20) = 0.77 s."""
    steps = (0, 10, 20, 30)
    spec = {"sas": ([0, 50, 100, 150], [5, 10, 15], 1.0),
            "cma_mae": ([0, 20, 40, 60], [1, 2, 3], 0.9)}
    groups, hs = [], {}
    for algo, (qd, secs, per_itr) in spec.items():
        rec = RunRecord(run_id=algo, experiment_id="0", name="", algo=algo, domain="toy",
                        seed=1, params={"budget": "30"},
                        metrics={"archive/qd_score": float(qd[-1])}, tags={}, label=algo)
        groups.append(Group(domain="toy", label=algo, algo=algo, budget=30, runs=[rec]))
        hs[algo] = history_from_metrics(
            run_id=algo, qd=dict(zip(steps, map(float, qd))),
            evals={s: float(s) for s in steps}, seconds=dict(zip(steps[1:], map(float, secs))),
            eval_seconds={s: per_itr for s in steps[1:]})
    np.testing.assert_allclose(hs["cma_mae"].eval_seconds, [0, 0.9, 1.8, 2.7])
    targets = resolve_targets([parse_target("cma_mae"), parse_target("60")], groups=groups,
                              histories=hs)
    df = time_to_target_table(targets, groups=groups, histories=hs)
    named = df[df["target"] == "cma_mae"].set_index("label")
    assert named.loc["sas", "break_even"] == "above"
    assert named.loc["sas", "break_even_s"] == pytest.approx(0.77)
    assert named.loc["sas", "eval_cost_s"] == pytest.approx(2.0 / 20)
    assert named.loc["cma_mae", "break_even"] == "reference"
    assert named.loc["cma_mae", "other_seconds_mean"] == pytest.approx(0.3)
    assert (df[df["target"] == "60"]["break_even"] == "").all()  # a number names no reference
    md = time_to_target_markdown(df, experiment="toy", machine="")
    assert "| SAS | 30 | 1 / 1 | 20 | 10.0 | 0.1000 | > 0.77 s |" in md
    assert "| CMA-MAE | 30 | 1 / 1 | 30 | 3.0 | 0.0900 | (reference) |" in md
    fixed = md[md.index("target `60`"):]
    assert "when an evaluation takes" not in fixed


def test_machine_note_only_reports_what_runs_carry():
    bare = [_record("sas", 1, tags={"sasgen.host": "node1", "threads": "4"})]
    note = machine_note(bare)
    assert "not recorded" in note and "`node1` (1 runs)" in note and "threads `4`" in note
    tagged = [_record("sas", s, tags={CPU_MODEL_TAG: "AMD EPYC 7763", CPU_COUNT_TAG: "16"})
              for s in (1, 2)]
    note = machine_note(tagged)
    assert "`AMD EPYC 7763` (2 runs)" in note and "`16` (2 runs)" in note
    assert "not recorded" not in note


def test_wall_time_curves_and_figure(fake, tmp_path):
    groups, hs = fake
    wall = time_curves(hs, groups=groups, grid_points=7)  # grid 0, 3, ..., 18 s
    sas = next(c for c in wall if c.label == "sas")
    np.testing.assert_allclose(sas.grid, np.linspace(0, 18, 7))
    assert sas.mean[0] == 0.0
    # At 6 s: sas 1 60 (between 5 s and 10 s), sas 2 96 (between 4 s and 9 s), sas 3 30.
    assert sas.mean[2] == pytest.approx((60 + 96 + 30) / 3) and sas.n[2] == 3
    evals = curves_on_grid(groups, {rid: (h.evals, h.qd) for rid, h in hs.items()},
                           grid_points=7)
    targets = resolve_targets([parse_target("cma_mae"), parse_target("100")], groups=groups,
                              histories=hs)
    path = plot_time_curves(tmp_path / "t.png", eval_curves=evals, wall_curves=wall,
                            targets=targets, title="toy")
    assert png_is_nontrivial(path)


# ---------------------------------------------------------------------------------- end to end


@pytest.fixture(scope="module")
def target_report(store, tmp_path_factory):
    from sasgen.report.__main__ import main

    out = tmp_path_factory.mktemp("ttt-out")
    rc = main([f"experiment={REPORT_EXPERIMENT}", f"tracking_uri={store.uri}", f"out={out}",
               "grid_points=20", "log_to_mlflow=false", "target=[cma_mae,random@20,0]"])
    assert rc == 0
    return out


def test_report_writes_time_to_target(target_report, store):
    out = target_report
    for name in ("time_to_target.md", "time_to_target.csv", "time_to_target_runs.csv",
                 "qd_time_curves.png", "qd_time_curves.csv", "qd_curves.png"):
        assert (out / name).is_file(), name
    assert png_is_nontrivial(out / "qd_time_curves.png")
    df = pd.read_csv(out / "time_to_target.csv")
    assert list(df["target"].unique()) == ["cma_mae", "random@20", "0"]
    for _, sub in df.groupby("target"):
        assert list(sub["label"]) == ["cma_mae", "random"] and list(sub["n_total"]) == [2, 2]
    zero = df[df["target"] == "0"]  # every run starts at QD 0: reached at 0 evaluations, 0 s
    assert list(zero["n_reached"]) == [2, 2] and (zero["evals_mean"] == 0).all()
    assert (zero["seconds_mean"] == 0).all()

    client = store.client()
    finals = [metric_history(client, store.runs[("cma_mae", "teleop", s)], "archive/qd_score")
              for s in (1, 2)]
    want = np.mean([h[max(h)] for h in finals])
    got = df[df["target"] == "cma_mae"].iloc[0]["target_value"]
    assert got == pytest.approx(want)
    at20 = [metric_history(client, store.runs[("random", "teleop", s)], "archive/qd_score")[20]
            for s in (1, 2)]
    assert df[df["target"] == "random@20"].iloc[0]["target_value"] == pytest.approx(
        np.mean(at20))
    # Each run's crossing, by hand from its MLflow histories.
    runs = pd.read_csv(out / "time_to_target_runs.csv")
    for _, r in runs[runs["target"] == "cma_mae"].iterrows():
        qd = metric_history(client, r["run_id"], "archive/qd_score")
        secs = metric_history(client, r["run_id"], "time/total_s")
        hit = [s for s in sorted(qd) if qd[s] >= got]
        assert bool(r["reached"]) == bool(hit)
        if hit:
            assert r["evals"] == hit[0] and r["seconds"] == pytest.approx(secs[hit[0]])

    md = (out / "time_to_target.md").read_text()
    # the domain's title is the one its runs logged (domain.label)
    logged = client.get_run(store.runs[("cma_mae", "teleop", 1)]).data.params["domain.label"]
    title = Names(domain_labels={"teleop": logged}).domain("teleop")
    for target in ("cma_mae", "random@20", "0"):
        assert f"## {title}: target `{target}`" in md
    assert "CMA-MAE" in md and "Random Search" in md
    # the runs tag the machine their times were measured on (sasgen.run.machine_tags)
    from sasgen.threads import cpu_model

    assert f"Machine: CPU `{cpu_model()}`" in md
    readme = (out / "README.md").read_text()
    assert "## Time to target" in readme and "[time_to_target.md](time_to_target.md)" in readme
    wall = pd.read_csv(out / "qd_time_curves.csv")
    assert set(wall["label"]) == {"cma_mae", "random"} and wall["seconds"].min() == 0.0


def test_no_target_no_section_and_unknown_target_fails(store, tmp_path, capsys):
    from sasgen.report.__main__ import main

    base = [f"experiment={REPORT_EXPERIMENT}", f"tracking_uri={store.uri}",
            "log_to_mlflow=false", "grid_points=10", "algos=[random]"]
    assert main(base + [f"out={tmp_path / 'none'}", "target=map_elites"]) == 2
    assert "no group 'map_elites'" in capsys.readouterr().err
    assert not (tmp_path / "none").exists()
    assert main(base + [f"out={tmp_path / 'plain'}"]) == 0
    assert not (tmp_path / "plain" / "time_to_target.md").exists()
    assert "Time to target" not in (tmp_path / "plain" / "README.md").read_text()
