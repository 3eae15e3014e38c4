"""The admin dashboard as one server-rendered HTML page: plain HTML and inline CSS, nothing fetched from
elsewhere, refreshed by the browser every :data:`REFRESH_S`. Every value is escaped on its way in."""

from __future__ import annotations

import html
import json
from collections.abc import Iterable, Mapping
from typing import Any

from schemas.learning import ModelOut
from schemas.records import DatasetStats, Distribution, JobRecord

REFRESH_S = 10
LINKS = (("/docs", "API docs"), ("/redoc", "ReDoc"), ("/jobs", "jobs (JSON)"), ("/stats", "stats (JSON)"),
         ("/models", "models (JSON)"), ("/readyz", "readiness"))
STYLE = """
body { font: 14px/1.4 system-ui, sans-serif; margin: 1.5rem; color: #222; }
h1 { margin: 0 0 .3rem; } h2 { margin-top: 1.6rem; border-bottom: 1px solid #ddd; }
table { border-collapse: collapse; margin: .4rem 0; } td, th { padding: .2rem .6rem; text-align: left; }
tr:nth-child(even) { background: #f5f5f5; } th { background: #e8e8e8; }
.state { font-weight: 600; } .done { color: #1a7f37; } .failed { color: #c62828; } .running { color: #1565c0; }
.cancelled { color: #777; } .error { color: #c62828; max-width: 40rem; white-space: pre-wrap; }
progress { width: 12rem; } .muted { color: #777; } nav a { margin-right: 1rem; }
img { max-width: 100%; border: 1px solid #ddd; margin: .3rem 0; } code { font-size: 12px; }
"""


def esc(value: object) -> str:
    return html.escape(str(value), quote=True)


def table(head: Iterable[str], rows: Iterable[Iterable[str]]) -> str:
    """A table of cells already escaped (or built of escaped parts)."""
    out = ["<table><tr>", *(f"<th>{esc(h)}</th>" for h in head), "</tr>"]
    for row in rows:
        out += ["<tr>", *(f"<td>{cell}</td>" for cell in row), "</tr>"]
    return "".join(out) + "</table>"


def counts(values: Mapping[str, int]) -> str:
    return table(["", *values], [["", *(esc(n) for n in values.values())]]) if values else "<p class=muted>none</p>"


def _job_row(job: JobRecord) -> list[str]:
    share = f"{100 * job.done / job.total:.0f} %" if job.total else "–"
    progress = f'<progress value="{esc(job.done)}" max="{esc(max(job.total, 1))}"></progress> {esc(share)}'
    return [
        f'<a href="/jobs/{esc(job.job_id)}"><code>{esc(job.job_id[:16])}</code></a>',
        f'<span class="state {esc(job.state)}">{esc(job.state)}</span>',
        progress,
        f"{esc(job.done)} / {esc(job.total)}",
        esc(job.updated.strftime("%Y-%m-%d %H:%M:%S")),
        f'<div class="error">{esc(job.error)}</div>' if job.error else "",
    ]


def _distribution(d: Distribution) -> str:
    if not d.count:
        return "<span class=muted>–</span>"
    median = d.quantiles.get("p50")
    parts = [f"n={d.count}", f"mean {d.mean:.1f}" if d.mean is not None else "", f"median {median:.0f}" if median
             is not None else "", f"range {d.min:.0f}–{d.max:.0f}" if d.min is not None and d.max is not None else ""]
    return esc(", ".join(p for p in parts if p))


def _families(stats: DatasetStats) -> str:
    if not stats.families:
        return "<p class=muted>no plans yet</p>"
    rows = [
        [esc(name), esc(f.configurations), esc(f.plans), esc(json.dumps(f.by_status, sort_keys=True)),
         _distribution(f.originals), _distribution(f.replans), _distribution(f.full)]
        for name, f in sorted(stats.families.items())
    ]
    head = ["family", "configurations", "plans", "by status", "original makespans", "re-plan makespans",
            "full makespans"]
    plotted = [name for name, f in sorted(stats.families.items()) if f.originals.count + f.replans.count]
    images = [f'<img alt="makespans of {esc(n)}" src="/stats/plots/makespan_{esc(n)}.png">' for n in plotted]
    if plotted:
        images.append('<img alt="makespans per family" src="/stats/plots/makespan_families.png">')
    return table(head, rows) + "".join(f"<div>{img}</div>" for img in images)


def _models(models: list[ModelOut]) -> str:
    if not models:
        return "<p class=muted>no models registered</p>"
    rows = [
        [f'<a href="/models/{esc(m.version)}"><code>{esc(m.version)}</code></a>', esc(m.scope), esc(m.objective),
         "yes" if m.active else "", esc(m.plans_seen), esc(m.created.strftime("%Y-%m-%d %H:%M")),
         f"<code>{esc(json.dumps(m.metrics, sort_keys=True, default=str))}</code>"]
        for m in models
    ]
    return table(["version", "scope", "objective", "active", "plans seen", "created", "metrics"], rows)


def page(
    *, version: str, jobs: list[JobRecord], job_counts: Mapping[str, int], stats: DatasetStats, models: list[ModelOut]
) -> str:
    nav = "".join(f'<a href="{esc(href)}">{esc(text)}</a>' for href, text in LINKS)
    dataset = {"configurations": stats.configurations, "infeasible configurations": stats.infeasible_configurations,
               "plans": stats.plans, "files": stats.files}
    job_rows = [_job_row(j) for j in jobs]
    jobs_html = (table(["job", "state", "progress", "units", "updated (UTC)", "error"], job_rows) if job_rows
                 else "<p class=muted>no jobs yet</p>")
    body = [
        f"<h1>retamp</h1><p class=muted>version {esc(version)} · refreshes every {REFRESH_S} s</p><nav>{nav}</nav>",
        f"<h2>Jobs</h2>{counts(job_counts)}{jobs_html}",
        f"<h2>Dataset</h2>{counts(dataset)}<h3>Plans by status</h3>{counts(stats.by_status)}",
        f"<h2>Families</h2>{_families(stats)}",
        f"<h2>Models</h2>{_models(models)}",
    ]
    return (
        f'<!doctype html><html lang="en"><head><meta charset="utf-8"><meta http-equiv="refresh" content="{REFRESH_S}">'
        f"<title>retamp dashboard</title><style>{STYLE}</style></head><body>{''.join(body)}</body></html>"
    )


def model_outs(records: Iterable[Any]) -> list[ModelOut]:
    return [ModelOut.of(r) for r in records]
