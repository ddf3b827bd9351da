"""Tracker fan-out, JSONL records and the MLflow sink against a temporary sqlite store."""

from __future__ import annotations

import json

from sasgen.tracking import JsonlSink, MemorySink, Tracker
from sasgen.tracking.base import flatten


def test_flatten_nested_config():
    assert flatten({"a": {"b": 1, "c": {"d": [1, 2]}}, "e": "x", "f": {}}) == {
        "a.b": 1, "a.c.d": [1, 2], "e": "x", "f": {}}


def test_tracker_fans_out_and_jsonl_keeps_every_step(tmp_path):
    mem = MemorySink()
    tracker = Tracker([mem, JsonlSink(tmp_path / "m.jsonl")])
    tracker.log_params({"seed": 1})
    tracker.log_metrics({"archive/qd_score": 1.5}, step=1)
    tracker.log_metrics({"archive/qd_score": 2.5, "archive/obj_max": float("nan")}, step=2)
    tracker.finish("FINISHED")
    assert mem.series("archive/qd_score") == [(1, 1.5), (2, 2.5)]
    assert mem.params == {"seed": 1} and mem.status == "FINISHED"
    rows = [json.loads(line) for line in (tmp_path / "m.jsonl").read_text().splitlines()]
    assert [r["step"] for r in rows] == [1, 2] and rows[1]["archive/obj_max"] is None


def test_mlflow_sink_roundtrip(tmp_path, mlflow_uri):
    from mlflow.tracking import MlflowClient

    from sasgen.tracking.mlflow_sink import MlflowSink

    sink = MlflowSink(uri=mlflow_uri, experiment="tracker-test", run_name="r",
                      tags={"algo": "cma_mae"})
    tracker = Tracker([sink])
    tracker.log_params({"algo.name": "cma_mae", "budget": 10})
    tracker.log_metrics({"archive/qd_score": 3.0}, step=1)
    tracker.log_metrics({"archive/qd_score": 4.0, "archive/obj_max": float("nan")}, step=2)
    art = tmp_path / "a.txt"
    art.write_text("hello")
    tracker.log_artifact(art, "things")
    tracker.finish("FINISHED")
    client = MlflowClient(tracking_uri=mlflow_uri)
    run = client.get_run(sink.run_id)
    assert run.info.status == "FINISHED"
    assert run.data.params["budget"] == "10" and run.data.tags["algo"] == "cma_mae"
    hist = client.get_metric_history(sink.run_id, "archive/qd_score")
    assert [(m.step, m.value) for m in hist] == [(1, 3.0), (2, 4.0)]
    assert [f.path for f in client.list_artifacts(sink.run_id, "things")] == ["things/a.txt"]
    # resume: the same run continues
    again = MlflowSink(uri=mlflow_uri, experiment="tracker-test", run_id=sink.run_id)
    Tracker([again]).log_metrics({"archive/qd_score": 5.0}, step=3)
    hist = client.get_metric_history(sink.run_id, "archive/qd_score")
    assert [m.step for m in hist] == [1, 2, 3]
