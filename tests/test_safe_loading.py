"""Files from elsewhere never execute code: signed checkpoints, weights-only surrogate files."""

from __future__ import annotations

import os
import pickle

import pytest
import torch

from sasgen.checkpoint import CHECKPOINT_NAME, CheckpointError, load_checkpoint, save_checkpoint


class _Payload:
    """Unpickling this creates the marker file: proof that code ran."""

    def __init__(self, marker: str) -> None:
        self.marker = marker

    def __reduce__(self):
        return (open, (self.marker, "w"))


def test_crafted_checkpoint_is_refused_before_unpickling(tmp_path):
    marker = tmp_path / "pwned"
    (tmp_path / CHECKPOINT_NAME).write_bytes(pickle.dumps({"x": _Payload(str(marker))}))
    with pytest.raises(CheckpointError, match="not a checkpoint this sasgen wrote"):
        load_checkpoint(tmp_path, fingerprint="f")
    assert not marker.exists()


def test_tampered_or_foreign_signature_is_refused(tmp_path, monkeypatch):
    save_checkpoint(tmp_path, {"fingerprint": "f", "value": 1})
    assert load_checkpoint(tmp_path, fingerprint="f")["value"] == 1  # round trip
    path = tmp_path / CHECKPOINT_NAME
    raw = path.read_bytes()
    marker = tmp_path / "pwned"
    evil = pickle.dumps({"x": _Payload(str(marker))})
    # the header of a genuine checkpoint in front of another pickle
    path.write_bytes(raw[: len(raw) - len(raw.split(b"\n", 1)[1]) + 32] + evil)
    with pytest.raises(CheckpointError, match="signature"):
        load_checkpoint(tmp_path, fingerprint="f")
    assert not marker.exists()
    # a checkpoint signed by another user's key
    save_checkpoint(tmp_path, {"fingerprint": "f", "value": 2})
    monkeypatch.setenv("SASGEN_CHECKPOINT_KEY", str(tmp_path / "other.key"))
    with pytest.raises(CheckpointError, match="key"):
        load_checkpoint(tmp_path, fingerprint="f")
    # the key is created private
    save_checkpoint(tmp_path, {"fingerprint": "f"})
    assert oct(os.stat(tmp_path / "other.key").st_mode & 0o777) == "0o600"


def test_checkpoint_of_another_version_is_refused(tmp_path, monkeypatch):
    import sasgen

    save_checkpoint(tmp_path, {"fingerprint": "f"})
    monkeypatch.setattr(sasgen, "__version__", "99.0")
    with pytest.raises(CheckpointError, match="written by sasgen"):
        load_checkpoint(tmp_path, fingerprint="f")


def test_crafted_surrogate_file_does_not_run(tmp_path):
    from sasgen.report.surrogate_eval import load_model_file
    from sasgen.surrogates import SurrogateModel

    marker = tmp_path / "pwned"
    path = tmp_path / "model.pt"
    torch.save({"pred_net": {}, "x": _Payload(str(marker))}, path)
    model = SurrogateModel(solution_dim=9, occupancy_channels=1, objective_norm=10.0,
                           device="cpu")
    with pytest.raises(pickle.UnpicklingError):
        model.load(path)
    with pytest.raises(pickle.UnpicklingError):
        load_model_file(path)
    assert not marker.exists()
