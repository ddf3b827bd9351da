"""Cross-run surrogate errors (paper Table 1 procedure) on fake surrogate runs, checked by hand."""

from __future__ import annotations

import json
import math

import numpy as np
import pandas as pd
import pytest
from omegaconf import OmegaConf
from report_support import compose_config, ensure_experiment

from sasgen.report.config import SurrogateTableConfig, parse_args
from sasgen.report.runs import REPORT_TAG, client_for
from sasgen.report.surrogate_eval import load_dataset, predict_batched, prediction_errors
from sasgen.report.surrogate_table import build_surrogate_table

#: Teleop final archive: 25 x 100 cells over [0, 0.32] x [0, 0.112].
DX, DY = 0.32 / 25, 0.112 / 100


def centre(i: int, j: int) -> tuple[float, float]:
    """Measures at the centre of final-archive cell (i, j)."""
    return (i + 0.5) * DX, (j + 0.5) * DY


class ConstantModel:
    """A fake surrogate predicting one row for every input."""

    def __init__(self, row):
        self.row = np.asarray(row, dtype=np.float64)

    def predict(self, inputs):
        return np.tile(self.row, (len(inputs), 1))


def _archive():
    from sasgen.domains.base import ArchiveSpec
    from sasgen.qd.archives import make_archive

    return make_archive(ArchiveSpec(dims=(25, 100), ranges=((0.0, 0.32), (0.0, 0.112))),
                        solution_dim=1, seed=0)


def test_prediction_errors_by_hand():
    pred = np.array([[0.5, *centre(7, 44)]] * 3)
    true = np.array([[0.4, *centre(7, 44)], [0.7, *centre(8, 44)], [0.5, *centre(7, 47)]])
    err = prediction_errors(pred, true, objective_norm=10.0, archive=_archive(),
                            measure_names=("goal_distance", "variation"))
    assert err["mae_objective"] == pytest.approx(10 * (0.1 + 0.2 + 0.0) / 3)
    assert err["mae_goal_distance"] == pytest.approx(DX / 3)
    assert err["mae_variation"] == pytest.approx(3 * DY / 3)
    assert err["cell_hit"] == pytest.approx(1 / 3)
    assert err["cell_manhattan"] == pytest.approx((0 + 1 + 3) / 3)
    assert err["n"] == 3 and err["n_finite"] == 3


def test_batched_prediction():
    x = np.ones((5, 9))
    pred = predict_batched(ConstantModel([1.0, 2.0, 3.0]), x, batch_size=2)
    assert pred.shape == (5, 3) and (pred[:, 2] == 3.0).all()


def test_load_dataset_reads_a_saved_surrogate_dataset(tmp_path):
    from sasgen.surrogates import SurrogateDataset

    ds = SurrogateDataset(solution_dim=9, occupancy_channels=1)
    targets = np.array([[0.5, 0.1, 0.02], [0.7, 0.2, 0.05]])
    ds.add(np.ones((2, 9)), np.full((2, 1, 32, 32), 1 / 1024), targets)
    ds.save(tmp_path / "dataset.npz")
    inputs, got = load_dataset(tmp_path / "dataset.npz")
    assert inputs.shape == (2, 9) and got == pytest.approx(targets.astype(np.float32))


#: Three fake SAS runs: each run's constant prediction and its dataset's targets.
FAKE = {
    1: {"pred": [0.5, *centre(7, 44)],
        "targets": [[0.4, *centre(7, 44)], [0.7, *centre(8, 44)]]},
    2: {"pred": [0.3, *centre(8, 44)],
        "targets": [[0.3, *centre(8, 45)], [0.5, *centre(7, 44)]]},
    3: {"pred": [0.6, *centre(7, 46)],
        "targets": [[0.6, *centre(7, 46)], [0.2, *centre(10, 40)]]},
}


def _fake_runs(uri: str, root) -> dict[int, str]:
    client = client_for(uri)
    ensure_experiment(uri, "surrogate-fake", root / "art")
    exp = client.get_experiment_by_name("surrogate-fake").experiment_id
    cfg = compose_config(["algo=sas", "domain=teleop"])
    ids = {}
    for seed, spec in FAKE.items():
        rid = client.create_run(exp, tags={"algo": "sas", "domain": "teleop",
                                           "seed": str(seed)}).info.run_id
        d = root / f"s{seed}"
        (d / "surrogate").mkdir(parents=True)
        (d / "config.yaml").write_text(OmegaConf.to_yaml(cfg, resolve=True))
        (d / "surrogate" / "model.pt").write_text(json.dumps(spec["pred"]))
        targets = np.array(spec["targets"])
        np.savez(d / "surrogate" / "dataset.npz", inputs=np.zeros((len(targets), 9)),
                 targets=targets)
        client.log_artifact(rid, str(d / "config.yaml"), "config")
        client.log_artifact(rid, str(d / "surrogate" / "model.pt"), "surrogate")
        client.log_artifact(rid, str(d / "surrogate" / "dataset.npz"), "surrogate")
        client.set_terminated(rid, "FINISHED")
        ids[seed] = rid
    # A run without surrogate artifacts is ignored.
    other = client.create_run(exp, tags={"algo": "sas", "domain": "teleop", "seed": "9"})
    client.set_terminated(other.info.run_id, "FINISHED")
    return ids


def _load_model(path, device):
    assert device == "cpu"
    return ConstantModel(json.loads(open(path).read()))


def _load_data(path):
    with np.load(path) as z:
        return z["inputs"], z["targets"]


def test_cross_run_table_by_hand(tmp_path, mlflow_uri):
    ids = _fake_runs(mlflow_uri, tmp_path)
    cfg = parse_args(SurrogateTableConfig, "surrogate_table",
                     ["experiment=surrogate-fake", f"tracking_uri={mlflow_uri}",
                      f"out={tmp_path / 'out'}"])
    outcome = build_surrogate_table(cfg, load_model=_load_model, load_data=_load_data)
    pairs = outcome.pairs
    assert len(pairs) == 6 and set(pairs["test_run"]) == set(ids.values())
    assert not (pairs["test_run"] == pairs["model_run"]).any()
    archive = _archive()
    expected = []
    for a in FAKE:
        for b in FAKE:
            if a == b:
                continue
            t = np.array(FAKE[a]["targets"])
            p = np.tile(FAKE[b]["pred"], (len(t), 1))
            e = prediction_errors(p, t, objective_norm=10.0, archive=archive,
                                  measure_names=("goal_distance", "variation"))
            row = pairs[(pairs["test_seed"] == a) & (pairs["model_seed"] == b)].iloc[0]
            assert row["mae_objective"] == pytest.approx(e["mae_objective"])
            assert row["cell_hit"] == pytest.approx(e["cell_hit"])
            assert row["cell_manhattan"] == pytest.approx(e["cell_manhattan"])
            expected.append(e)
    # One pair by hand: model of run 2 on the data of run 1.
    row = pairs[(pairs["test_seed"] == 1) & (pairs["model_seed"] == 2)].iloc[0]
    assert row["mae_objective"] == pytest.approx(10 * (0.1 + 0.4) / 2)
    assert row["cell_hit"] == pytest.approx(0.5) and row["cell_manhattan"] == pytest.approx(0.5)
    table = outcome.table
    assert len(table) == 1 and table.iloc[0]["n"] == 6 and table.iloc[0]["n_runs"] == 3
    obj = [e["mae_objective"] for e in expected]
    assert table.iloc[0]["mae_objective_mean"] == pytest.approx(np.mean(obj))
    assert table.iloc[0]["mae_objective_se"] == pytest.approx(np.std(obj, ddof=1) / math.sqrt(6))
    assert table.iloc[0]["measure_1"] == "goal_distance"
    md = (outcome.out / "surrogate_table.md").read_text()
    assert "SAS" in md and "goal_distance" in md and "Manhattan" in md
    assert pd.read_csv(outcome.out / "surrogate_pairs.csv").shape[0] == 6
    run = client_for(mlflow_uri).get_run(outcome.run_id)
    assert run.data.tags[REPORT_TAG] == "true"


def test_no_surrogate_runs_is_an_error(store, capsys):
    from sasgen.report.surrogate_table import main

    assert main(["experiment=report-test", f"tracking_uri={store.uri}"]) == 2
    assert "surrogate/model.pt" in capsys.readouterr().err


@pytest.mark.slow
@pytest.mark.parametrize("domain, budget", [("teleop", 40), ("collab1", 24)])
def test_real_sas_surrogates_cross_evaluate(tmp_path, mlflow_uri, domain, budget):
    """Two tiny SAS runs, then the table with the real SurrogateModel / Dataset: teleop (one
    occupancy channel, early fusion) and Collaboration I (two channels, late fusion, the
    surrogate's extra region measures)."""
    from report_support import tiny_run

    name = f"sas-real-{domain}"
    ensure_experiment(mlflow_uri, name, tmp_path / "art")
    for seed in (1, 2):
        tiny_run(mlflow_uri, name, tmp_path / f"s{seed}",
                 ["algo=sas", f"domain={domain}", f"seed={seed}", f"budget={budget}",
                  f"algo.initial_sols={budget // 2}", "algo.inner_itrs=5", "device=cpu"])
    cfg = parse_args(SurrogateTableConfig, "surrogate_table",
                     [f"experiment={name}", f"tracking.uri={mlflow_uri}",
                      f"out={tmp_path / 'out'}"])
    outcome = build_surrogate_table(cfg)
    assert len(outcome.pairs) == 2
    row = outcome.table.iloc[0]
    assert row["domain"] == domain
    assert all(np.isfinite(row[k]) for k in row.index if k.startswith("mae_") and k.endswith("_mean"))
