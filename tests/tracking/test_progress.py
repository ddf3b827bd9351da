"""The progress bar (phase, ETA, values), its ETA format, and the closing summary of a sweep."""

from __future__ import annotations

import io
import json

import yaml

from sasgen.tracking.hydra_callback import sweep_summary
from sasgen.tracking.progress import Progress, format_eta


class _Terminal(io.StringIO):
    def isatty(self) -> bool:
        return True


def _last_line(stream: io.StringIO) -> str:
    return stream.getvalue().replace("\r", "\n").strip().splitlines()[-1]


def test_format_eta():
    assert format_eta(None) == "?" and format_eta(float("nan")) == "?"
    assert format_eta(0) == "00:00" and format_eta(771) == "12:51"
    assert format_eta(3 * 3600 + 130) == "3:02:10"
    assert format_eta(104.2 * 3600) == "104 h"


def test_bar_shows_phase_eta_and_values_and_redraws_on_phase_steps():
    stream, asked = _Terminal(), []

    def eta(shown: int) -> float | None:
        asked.append(shown)
        return None if shown < 10 else 125.0

    bar = Progress(total=100, desc="dsas/teleop s1", file=stream, eta=eta)
    assert bar.active and "ETA ?" in _last_line(stream)
    bar.advance(10)  # the evaluator's chunks
    assert "10/100" in _last_line(stream) and "ETA 02:05" in _last_line(stream)
    bar.set(10, qd=609.8, cov=0.0376)
    bar.phase("train", 0, 300)
    line = _last_line(stream)
    assert "train 0/300" in line and "qd=609.8, cov=0.0376" in line and "ETA 02:05" in line
    bar.REDRAW_S = 0.0  # every step redraws: the bar moves while nothing is evaluated
    bar.phase("train", 150, 300)
    assert "train 150/300" in _last_line(stream)
    bar.phase("inner", 7, 500)
    assert "inner 7/500" in _last_line(stream) and "train" not in _last_line(stream)
    bar.set(40)  # an outer iteration ended: no phase until the next one starts
    assert "40/100" in _last_line(stream) and "inner" not in _last_line(stream)
    assert asked[-1] == 40
    bar.close()


def test_bar_is_silent_off_a_terminal():
    stream = io.StringIO()
    bar = Progress(total=10, file=stream, eta=lambda n: 1.0)
    bar.phase("train", 1, 2)
    bar.advance(3)
    bar.set(5, qd=1.0)
    assert not bar.active and stream.getvalue() == ""


def _job(sweep, num, overrides, metrics=None, done=True):
    d = sweep / f"{num}_{','.join(overrides)}"
    (d / ".hydra").mkdir(parents=True)
    (d / ".hydra" / "overrides.yaml").write_text(yaml.safe_dump(overrides))
    if metrics is not None:
        lines = [json.dumps({"step": 0, "archive/qd_score": 0.0}), json.dumps(metrics)]
        (d / "metrics.jsonl").write_text("\n".join(lines) + "\n")
    if done:
        (d / "DONE").write_text("done\n")


def test_sweep_summary_has_one_line_per_job_in_job_order(tmp_path):
    m = {"step": 300, "archive/qd_score": 1234.5, "archive/coverage": 0.1234,
         "evals/total": 300, "time/total_s": 61.4}
    for num in (10, 2):  # job 10 sorts after job 2
        _job(tmp_path, num, [f"seed={num}", "algo=random"], m)
    _job(tmp_path, 3, ["seed=3"], m, done=False)  # killed after some iterations
    _job(tmp_path, 4, ["seed=4"], None, done=False)  # died before its first iteration
    (tmp_path / "mlflow_parent_run_id").write_text("x\n")
    lines = sweep_summary(tmp_path).splitlines()
    assert lines[0] == f"sweep: 4 jobs, 2 finished ({tmp_path})"
    assert lines[1] == ("  #2 seed=2 algo=random: QD-score 1234.50, coverage 0.123, "
                        "300 evaluations, 61 s, FINISHED")
    assert lines[2].startswith("  #3 seed=3: QD-score 1234.50") and lines[2].endswith("STOPPED")
    assert lines[3] == "  #4 seed=4: no outer iteration finished, FAILED"
    assert lines[4].startswith("  #10 seed=10 algo=random:") and lines[4].endswith("FINISHED")
