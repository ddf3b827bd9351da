"""Checkpoint cost as a share of wall time (issue target: < 5% for a teleop CMA-MAE run).

    python benchmarks/checkpoint_overhead.py [RUN_DIR ...]

Reads ``metrics.jsonl`` of finished runs (``time/checkpoint_s`` is logged each iteration) or,
with no argument, runs a 1,200-evaluation CMA-MAE teleop run in a temporary directory first.
"""

from __future__ import annotations

import json
import os
import sys
import tempfile
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))


def share(run_dir: Path) -> tuple[float, float, int]:
    rows = [json.loads(line) for line in (run_dir / "metrics.jsonl").read_text().splitlines()]
    rows = [r for r in rows if "time/itr_s" in r]
    ckpt = sum(r.get("time/checkpoint_s") or 0.0 for r in rows)
    total = sum(r["time/itr_s"] for r in rows) + ckpt
    return ckpt, total, (run_dir / "checkpoint.pkl").stat().st_size


def main() -> None:
    dirs = [Path(a) for a in sys.argv[1:]]
    if not dirs:
        from support import compose_config

        from sasgen.run import run

        tmp = Path(tempfile.mkdtemp())
        cfg = compose_config(["algo=cma_mae", "domain=teleop", "budget=1200", "progress=false",
                              "tracking.enabled=false"])
        dirs = [run(cfg, output_dir=tmp / "run").output_dir]
    for d in dirs:
        ckpt, total, size = share(d)
        print(f"{d}: checkpoints {ckpt:.2f} s of {total:.1f} s wall = {100 * ckpt / total:.2f}% "
              f"(checkpoint file {size / 1e6:.2f} MB)")


if __name__ == "__main__":
    main()
