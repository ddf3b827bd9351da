"""The report's clickable heatmap grid: each heatmap links to the scenario explorer of its run.

``python -m sasgen.report`` writes ``heatmaps.html`` beside ``heatmaps.png``: the same final
archives, one picture per (algorithm, domain), each a link to the explorer page
(:mod:`sasgen.inspect.explore`) that the run holds as its artifact ``explorer/index.html``. A run
whose explorer has not been built yet shows the command that builds it. The pictures are
embedded, so the page is one self-contained file.
"""

from __future__ import annotations

import base64
import html
import tempfile
from collections.abc import Sequence
from pathlib import Path

from sasgen.report.heatmaps import ArchivePanel, heatmap_run_of, plot_heatmap_grid
from sasgen.report.runs import BUILTIN_NAMES, Group, Names, RunRecord

__all__ = ["explorer_link", "write_heatmap_index"]

#: The explorer page inside a run's artifacts.
EXPLORER_PAGE = "explorer/index.html"


def explorer_link(client, run: RunRecord, tracking_uri: str = "") -> tuple[str | None, bool]:
    """Where a run's explorer page is, and whether it exists.

    Args:
        client: An ``MlflowClient``.
        run: The run.
        tracking_uri: The tracking URI (an ``http(s)`` server gets a link to the run's
            artifact view in the MLflow UI).

    Returns:
        ``(href, built)``: a ``file://`` URI of the page for local artifact stores, the
        MLflow UI's artifact view of the run for a tracking server, else None.
    """
    try:
        built = any(f.path == EXPLORER_PAGE for f in client.list_artifacts(run.run_id, "explorer"))
        artifact_uri = client.get_run(run.run_id).info.artifact_uri or ""
    except Exception:  # noqa: BLE001 - an unreachable store only loses the link
        return None, False
    if not built:
        return None, False
    if artifact_uri.startswith("file:"):
        return artifact_uri.rstrip("/") + "/" + EXPLORER_PAGE, True
    if tracking_uri.startswith(("http://", "https://")):
        return (f"{tracking_uri.rstrip('/')}/#/experiments/{run.experiment_id}/runs/"
                f"{run.run_id}/artifacts"), True
    return None, True


def write_heatmap_index(
    client,
    panels: Sequence[ArchivePanel],
    groups: Sequence[Group],
    *,
    how: str,
    path: str | Path,
    title: str,
    tracking_uri: str = "",
    scale: str = "range",
    names: Names = BUILTIN_NAMES,
) -> Path:
    """Writes the clickable heatmap grid (see the module docstring).

    Args:
        client: An ``MlflowClient``.
        panels: The report's heatmaps (:func:`sasgen.report.build.heatmap_panels`).
        groups: The run groups the panels came from.
        how: Which run of a group the panels show (``first_seed`` or ``best``).
        path: The HTML file.
        title: Page title.
        tracking_uri: The tracking URI (see :func:`explorer_link`).
        scale: Colour scale of each heatmap, as in the grid.
        names: The report's names of algorithms and domains (the heatmaps' titles).
    """

    shown = {(g.domain, g.label): heatmap_run_of(g, how) for g in groups}
    domains = list(dict.fromkeys(p.domain for p in panels))
    labels = list(dict.fromkeys(p.label for p in panels))
    by_key = {(p.domain, p.label): p for p in panels}
    rows = []
    with tempfile.TemporaryDirectory(prefix="sasgen-report-") as tmp:
        for label in labels:
            cells = []
            for k, domain in enumerate(domains):
                panel = by_key.get((domain, label))
                run = shown.get((domain, label))
                if panel is None or run is None:
                    cells.append("<td></td>")
                    continue
                png = plot_heatmap_grid([panel], Path(tmp) / f"{len(rows)}_{k}.png",
                                        scale=scale, names=names)
                data = base64.b64encode(png.read_bytes()).decode("ascii")
                img = (f'<img alt="final archive of run {html.escape(run.run_id)}" '
                       f'src="data:image/png;base64,{data}">')
                href, built = explorer_link(client, run, tracking_uri)
                if href:
                    body = (f'<a class="explorer" data-run="{html.escape(run.run_id)}" '
                            f'href="{html.escape(href)}">{img}</a>'
                            f'<div>run {html.escape(run.run_id[:8])}: '
                            f'<a href="{html.escape(href)}">open the scenario explorer</a></div>')
                else:
                    note = ("explorer in the run's artifacts (explorer/index.html)" if built
                            else "no explorer yet, build it with")
                    body = (f'{img}<div>run {html.escape(run.run_id[:8])}: {note}'
                            f'<br><code>python -m sasgen.inspect.explore '
                            f'run_id={html.escape(run.run_id)}</code></div>')
                cells.append(f"<td>{body}</td>")
            rows.append("<tr>" + "".join(cells) + "</tr>")
    doc = (
        "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">"
        f"<title>{html.escape(title)}</title><style>body{{font-family:system-ui,sans-serif;"
        "margin:16px}}td{vertical-align:top;padding:6px}img{max-width:420px;border:1px solid "
        "#ccc}code{font-size:12px}</style></head><body>"
        f"<h1>{html.escape(title)}</h1><p>Click a heatmap to browse the scenarios of its run.</p>"
        "<table>" + "".join(rows) + "</table></body></html>\n")
    path = Path(path)
    path.write_text(doc, encoding="utf-8")
    return path
