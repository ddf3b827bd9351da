"""A run folder's local record uploads to MLflow as the same run (``sasgen.tracking.upload``).

The round trip: a tracked run's MLflow run and the run uploaded from its folder into another
store have the same params, tags, metric histories and artifacts, and the report reads the
same tables from both; an untracked run uploads too; a second upload is skipped; a run that
died keeps its status; a folder without a record is refused.
"""

from __future__ import annotations

import json

import pytest
from report_support import ensure_experiment
from support import compose_config

from sasgen.run import run
from sasgen.tracking.upload import find_records, main, upload_record

ARGS = ["algo=random", "domain=teleop", "budget=40", "algo.batch_size=20", "progress=false",
        "seed=3", "checkpoint=false"]
EXP = "upload"


def _store(tmp_path, name: str) -> str:
    uri = f"sqlite:///{tmp_path}/{name}.db"
    ensure_experiment(uri, EXP, tmp_path / f"{name}-artifacts")
    return uri


def _artifacts(client, run_id: str, path: str | None = None) -> set[str]:
    out = set()
    for f in client.list_artifacts(run_id, path):
        out |= _artifacts(client, run_id, f.path) if f.is_dir else {f.path}
    return out


def _histories(client, run) -> dict:
    return {k: [(m.step, m.value) for m in client.get_metric_history(run.info.run_id, k)]
            for k in run.data.metrics}


def test_an_uploaded_record_is_the_tracked_run(tmp_path):
    from mlflow.tracking import MlflowClient

    first = _store(tmp_path, "first")
    tracked = run(compose_config(ARGS + [f"tracking.uri={first}", f"tracking.experiment={EXP}"]),
                  output_dir=tmp_path / "run")
    second = _store(tmp_path, "second")
    result = upload_record(tmp_path / "run", uri=second, experiment=EXP)
    assert not result.skipped and not result.missing

    a, b = MlflowClient(tracking_uri=first), MlflowClient(tracking_uri=second)
    ra, rb = a.get_run(tracked.run_id), b.get_run(result.run_id)
    assert rb.info.status == "FINISHED" and rb.info.run_name == ra.info.run_name
    assert rb.data.params == ra.data.params and len(ra.data.params) > 30
    for key in ("algo", "domain", "seed", "output_dir", "threads", "status"):
        assert rb.data.tags[key] == ra.data.tags[key]
    assert _histories(b, rb) == _histories(a, ra)
    assert [s for s, _ in _histories(b, rb)["evals/total"]] == [0, 20, 40]
    files = _artifacts(a, tracked.run_id)
    assert "archive/final_archive.parquet" in files and _artifacts(b, result.run_id) == files

    # the store that tracked the run live holds it already
    live = upload_record(tmp_path / "run", uri=first, experiment=EXP)
    assert live.skipped and live.run_id == tracked.run_id
    assert rb.data.tags["sasgen.run_uid"] == ra.data.tags["sasgen.run_uid"]
    # rerun over the same folder: the record is there already
    again = upload_record(tmp_path / "run", uri=second, experiment=EXP)
    assert again.skipped and again.run_id == result.run_id
    assert len(b.search_runs([rb.info.experiment_id])) == 1

    # the report reads the same tables from both stores
    from sasgen.report.build import build_report
    from sasgen.report.config import ReportConfig, parse_args

    tables = []
    for uri, out in ((first, "rep-a"), (second, "rep-b")):
        cfg = parse_args(ReportConfig, "report", [f"experiment={EXP}", f"tracking.uri={uri}",
                                                  f"out={tmp_path / out}", "log_to_mlflow=false",
                                                  "grid_points=5"])
        tables.append((build_report(cfg).out / "qd_table.md").read_text())
    assert tables[0] == tables[1] and "Random Search" in tables[0]


def test_an_untracked_run_and_a_dead_one_upload_with_their_status(tmp_path, capsys):
    from mlflow.tracking import MlflowClient

    done = run(compose_config(ARGS + ["tracking.enabled=false"]), output_dir=tmp_path / "s" / "a")
    assert json.loads((done.output_dir / "params.json").read_text())["budget"] == "40"
    # another run's record that died mid-run (made here from a copy): its own uid, no DONE,
    # its last status tag "running", and the final archive not copied
    dead = tmp_path / "s" / "b"
    dead.mkdir()
    for name in ("params.json", "tags.json", "artifacts.json"):
        (dead / name).write_text((done.output_dir / name).read_text())
    rows = (done.output_dir / "metrics.jsonl").read_text().splitlines()
    (dead / "metrics.jsonl").write_text("\n".join(rows[:2]) + "\n")
    tags = json.loads((dead / "tags.json").read_text())
    (dead / "tags.json").write_text(json.dumps({**tags, "status": "running",
                                                   "sasgen.run_uid": "another-run"}))

    uri = _store(tmp_path, "store")
    assert find_records([tmp_path / "s"]) == [done.output_dir, dead]
    assert main([f"tracking.uri={uri}", f"tracking.experiment={EXP}", str(tmp_path / "s")]) == 0
    out = capsys.readouterr().out
    assert "2 of 2 run(s) uploaded" in out and "not in the folder, not uploaded" in out
    client = MlflowClient(tracking_uri=uri)
    exp = client.get_experiment_by_name(EXP).experiment_id
    by_status = {r.info.status: r for r in client.search_runs([exp])}
    assert set(by_status) == {"FINISHED", "KILLED"}
    assert by_status["FINISHED"].data.metrics["evals/total"] == 40
    assert by_status["KILLED"].data.metrics["evals/total"] == 20
    assert by_status["FINISHED"].data.params["tracking.enabled"] == "False"
    assert main([f"tracking.uri={uri}", f"tracking.experiment={EXP}", str(tmp_path / "s")]) == 0
    assert "0 of 2 run(s) uploaded" in capsys.readouterr().out


def test_a_folder_without_a_record_is_refused(tmp_path, capsys):
    (tmp_path / "empty").mkdir()
    assert main([f"tracking.uri=sqlite:///{tmp_path}/x.db", str(tmp_path / "empty")]) == 2
    assert "no run record under it" in capsys.readouterr().err
    with pytest.raises(SystemExit, match="unknown setting 'uri'"):
        main(["uri=sqlite:///x.db", str(tmp_path)])
