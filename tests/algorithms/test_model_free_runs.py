"""Every model-free algorithm end to end on every collaboration domain (tiny budgets)."""

from __future__ import annotations

import numpy as np
import pytest
from support import compose_config

from sasgen.run import run


@pytest.mark.parametrize("domain", ["collab1", "collab2", "collab1_human"])
@pytest.mark.parametrize("algo", ["random", "map_elites", "cma_mae"])
def test_model_free_on_collab(tmp_path, algo, domain):
    cfg = compose_config([f"algo={algo}", f"domain={domain}", "budget=12", "seed=2",
                          "progress=false", "tracking.enabled=false"])
    result = run(cfg, output_dir=tmp_path / "run")
    a = result.algorithm
    assert a.evals == 12
    final = a.final_archive.data()
    assert len(final["objective"]) > 0
    assert np.all((final["objective"] >= 0) & (final["objective"] <= 100))
    # the search archive is 5-D: final measures + one "which region" measure per goal
    search = a.search_archive.data()
    assert search["measures"].shape[1] == 5
    assert np.all(np.isin(np.sign(search["measures"][:, 2:]), [-1.0, 0.0, 1.0]))
    # regularized search objective never exceeds the raw objective (cost >= 0)
    assert np.all(final["search_objective"] <= final["objective"] + 1e-9)
    assert final["solution"].shape[1] == (11 if domain == "collab1_human" else 9)
