"""A run and a report over a domain of three measures, and of one, draw their archives.

The run's ``heatmaps/final_archive.png`` (the grid of 2-D max-projections for three measures,
pyribs' 1-D heatmap for one) is written and logged to MLflow, and the report's heatmap grid
draws the same archive from the store (``tests/report/test_heatmaps_nd.py`` checks the
pictures' contents).
"""

from __future__ import annotations

import pytest
from measure_domains import OneMeasureDomain, ThreeMeasureDomain, domain_config
from omegaconf import OmegaConf, open_dict


@pytest.mark.parametrize("cls", [ThreeMeasureDomain, OneMeasureDomain])
def test_run_and_report_draw_the_archive(tmp_path, mlflow_uri, cls):
    from mlflow.tracking import MlflowClient
    from PIL import Image
    from support import compose_config

    from sasgen.report.build import heatmap_panels
    from sasgen.report.domain_info import domain_info
    from sasgen.report.heatmaps import plot_heatmap_grid
    from sasgen.report.runs import fetch_runs, group_runs
    from sasgen.run import run

    experiment = f"heatmaps-{cls.__name__}"
    client = MlflowClient(tracking_uri=mlflow_uri)
    if client.get_experiment_by_name(experiment) is None:
        client.create_experiment(experiment, artifact_location=(tmp_path / "art").as_uri())
    cfg = compose_config(["algo=random", "algo.batch_size=20", "budget=40", "seed=1",
                          "progress=false", "checkpoint=false", "eval.isolation=none",
                          f"tracking.uri={mlflow_uri}", f"tracking.experiment={experiment}"])
    with open_dict(cfg):
        cfg.domain = OmegaConf.create(domain_config(cls))
    result = run(cfg, output_dir=tmp_path / "run")
    png = result.output_dir / "heatmaps" / "final_archive.png"
    assert png.is_file()
    logged = [f.path for f in client.list_artifacts(result.run_id, "heatmaps")]
    assert logged == ["heatmaps/final_archive.png"]
    with Image.open(png) as im:  # the projection grid is the larger picture
        assert im.size[1] > (1000 if cls is ThreeMeasureDomain else 300)

    groups = group_runs(fetch_runs(client, [experiment]))
    infos = {g.domain: domain_info(client, g.runs[0]) for g in groups}
    panels = heatmap_panels(client, groups, infos)
    assert len(panels) == 1 and len(panels[0].dims) == len(cls.measures)
    assert len(panels[0].measure_names) == len(cls.measures)
    assert plot_heatmap_grid(panels, tmp_path / "heatmaps.png").is_file()
