"""The ``report`` runner: a static HTML page of a benchmark run directory (table and plots)."""

import html
import json
import os

from experiments.benchmark import table_rows

PAGE = """<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>excavator-gym benchmark</title>
<style>body{{font-family:sans-serif;margin:2em}}table{{border-collapse:collapse;font-size:12px}}
td,th{{border:1px solid #bbb;padding:2px 6px;text-align:right}}img{{max-width:100%}}</style>
</head><body>
<h1>excavator-gym benchmark</h1>
<p>{summary}</p>
<table id="results"><thead><tr>{header}</tr></thead><tbody>
{rows}
</tbody></table>
{figures}
<script>
// count the images that decoded, for headless checks (tests/test_benchmark.py)
window.addEventListener("load", () => {{
  const shown = [...document.images].filter((img) => img.complete && img.naturalWidth > 0);
  document.body.dataset.imagesRendered = String(shown.length);
}});
</script>
</body></html>
"""


def write_report(run_dir: str) -> str:
    """Write ``run_dir/report.html`` from its ``results.json`` and PNG plots; return its path."""
    path = os.path.join(run_dir, "results.json")
    if not os.path.exists(path):
        raise ValueError(
            f"report: {run_dir!r} holds no results.json (run `excavator-gym benchmark`)"
        )
    with open(path) as fh:
        records = json.load(fh)
    header, rows = table_rows(records)
    images = sorted(f for f in os.listdir(run_dir) if f.endswith(".png"))
    manifest = os.path.join(run_dir, "manifest.json")
    summary = f"{len(records)} records"
    if os.path.exists(manifest):
        with open(manifest) as fh:
            meta = json.load(fh)
        summary += f"; config SHA-256 {meta['config_sha256'][:12]}, {html.escape(meta['platform'])}"
    page = PAGE.format(
        summary=summary,
        header="".join(f"<th>{html.escape(h)}</th>" for h in header),
        rows="\n".join(
            "<tr>" + "".join(f"<td>{html.escape(c)}</td>" for c in row) + "</tr>" for row in rows
        ),
        figures="\n".join(
            f'<figure><img src="{html.escape(name)}" alt="{html.escape(name)}">'
            f"<figcaption>{html.escape(name)}</figcaption></figure>"
            for name in images
        ),
    )
    out = os.path.join(run_dir, "report.html")
    with open(out, "w") as fh:
        fh.write(page)
    return out
