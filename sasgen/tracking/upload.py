"""Uploads runs' local records to an MLflow store: ``python -m sasgen.tracking.upload``.

Every run keeps its local record in its folder (:class:`~sasgen.tracking.base.JsonlSink`):
``metrics.jsonl``, ``params.json``, ``tags.json`` and ``artifacts.json``. This command turns
such a folder into an MLflow run with the same params, tags, metric rows (steps and values)
and artifacts, so that the report and the UI read it like any tracked run:

- a run made with ``tracking.enabled=false``, or on a node that could not reach the store;
- a study kept as run folders (a study that spans several machines or sessions copies each
  finished run's record and merges them into one store at the end).

A record already in the experiment is skipped: the run itself, tracked there live (its
``sasgen.run_uid`` tag), or an earlier upload (that tag, or ``sasgen.record``, a digest of the
record's params and metrics), so the command can be rerun over a growing folder. A run whose folder
has no ``DONE`` file is uploaded with the status its record names (``killed``, ``failed``;
``running`` becomes KILLED). Artifacts listed in ``artifacts.json`` that are no longer in the
folder (say a surrogate's weights left out of a copy) are named and skipped.

    python -m sasgen.tracking.upload tracking.uri=sqlite:///mlflow.db \\
        tracking.experiment=collab-study outputs/collab-study        # every run folder under it
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import logging
import sys
from collections.abc import Sequence
from pathlib import Path

from sasgen.tracking.base import RECORD_FILES, RUN_UID_TAG, metric_rows

log = logging.getLogger("sasgen")

__all__ = ["UploadResult", "find_records", "main", "upload_record"]

#: Tag holding the digest of the record an MLflow run was uploaded from.
RECORD_TAG = "sasgen.record"
_STATUS = {"finished": "FINISHED", "failed": "FAILED", "killed": "KILLED"}


@dataclasses.dataclass(frozen=True)
class UploadResult:
    """One record's upload.

    Attributes:
        folder: The run folder.
        run_id: The MLflow run holding it (the earlier one when skipped).
        skipped: True when the experiment held the record already.
        missing: Artifacts the record lists that are not in the folder.
    """

    folder: Path
    run_id: str
    skipped: bool
    missing: tuple[str, ...] = ()


def find_records(paths: Sequence[str | Path]) -> list[Path]:
    """The run folders among ``paths`` and their subfolders (a folder with ``params.json``
    and ``metrics.jsonl``), sorted.

    Raises:
        FileNotFoundError: A path does not exist, or holds no record.
    """
    out: list[Path] = []
    for p in map(Path, paths):
        if not p.exists():
            raise FileNotFoundError(f"{p}: no such folder")
        found = sorted(f.parent for f in p.rglob(RECORD_FILES["params"])
                       if (f.parent / "metrics.jsonl").exists())
        if not found:
            raise FileNotFoundError(
                f"{p}: no run record under it (a run folder holds {RECORD_FILES['params']} and "
                f"metrics.jsonl; runs of before the local record kept params can be resumed "
                f"with tracking on instead: README, \"Resume\")")
        out.extend(found)
    return sorted(dict.fromkeys(out))


def _read(folder: Path, name: str) -> dict:
    path = folder / RECORD_FILES[name]
    return json.loads(path.read_text()) if path.exists() else {}


def _digest(folder: Path) -> str:
    h = hashlib.sha256()
    for name in (RECORD_FILES["params"], "metrics.jsonl"):
        h.update((folder / name).read_bytes())
    return h.hexdigest()[:32]


def upload_record(folder: str | Path, *, uri: str, experiment: str) -> UploadResult:
    """Uploads one run folder's record as a new MLflow run of ``experiment`` (see the module
    docstring); skips it when the experiment holds it already."""
    from sasgen.tracking.mlflow_sink import MlflowSink, runs_tagged

    folder = Path(folder)
    params, tags = _read(folder, "params"), _read(folder, "tags")
    if not params:
        raise FileNotFoundError(f"{folder}: no {RECORD_FILES['params']}")
    missing_keys = [k for k in ("algo.name", "domain.name", "seed") if k not in params]
    if missing_keys:
        raise ValueError(f"{folder}: {RECORD_FILES['params']} lacks {missing_keys}")
    digest = _digest(folder)
    uid = tags.get(RUN_UID_TAG)
    earlier = ((runs_tagged(uri, experiment, RUN_UID_TAG, uid) if uid else [])
               or runs_tagged(uri, experiment, RECORD_TAG, digest))
    if earlier:
        return UploadResult(folder=folder, run_id=earlier[0], skipped=True)
    algo, domain, seed = params["algo.name"], params["domain.name"], params["seed"]
    sink = MlflowSink(uri=uri, experiment=experiment, run_name=f"{algo}-{domain}-s{seed}",
                      tags={"algo": algo, "domain": domain, "seed": seed, RECORD_TAG: digest})
    sink.log_params(params)
    sink.set_tags({**tags, "sasgen.uploaded_from": str(folder.resolve())})
    for step, metrics in metric_rows(folder / "metrics.jsonl"):
        sink.log_metrics(metrics, step)
    missing = []
    for rel, artifact_dir in _read(folder, "artifacts").items():
        path = folder / rel
        if path.exists():
            sink.log_artifact(path, artifact_dir or None)
        else:
            missing.append(rel)
    done = (folder / "DONE").exists()
    status = "FINISHED" if done else _STATUS.get(tags.get("status", ""), "KILLED")
    if status == "FINISHED" and not done:
        status = "KILLED"
    sink.finish(status)
    return UploadResult(folder=folder, run_id=sink.run_id, skipped=False,
                        missing=tuple(missing))


def _parse(argv: Sequence[str]) -> tuple[str, str, list[str]]:
    uri, experiment, paths = "sqlite:///mlflow.db", "sasgen", []
    for arg in argv:
        key, eq, value = arg.partition("=")
        if eq and key == "tracking.uri":
            uri = value
        elif eq and key == "tracking.experiment":
            experiment = value
        elif eq and "/" not in key:
            raise SystemExit(f"unknown setting {key!r}: the settings are tracking.uri= and "
                             f"tracking.experiment=; the rest are run folders")
        else:
            paths.append(arg)
    if not paths:
        raise SystemExit("usage: python -m sasgen.tracking.upload tracking.uri=URI "
                         "tracking.experiment=NAME RUN_FOLDER...")
    return uri, experiment, paths


def main(argv: Sequence[str] | None = None) -> int:
    uri, experiment, paths = _parse(sys.argv[1:] if argv is None else argv)
    try:
        folders = find_records(paths)
    except FileNotFoundError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    new = 0
    for folder in folders:
        result = upload_record(folder, uri=uri, experiment=experiment)
        new += not result.skipped
        what = "already there, skipped" if result.skipped else "uploaded"
        print(f"{folder}: {what} (run {result.run_id})")
        if result.missing:
            print(f"  not in the folder, not uploaded: {', '.join(result.missing)}")
    print(f"{new} of {len(folders)} run(s) uploaded to experiment {experiment!r} at {uri}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
