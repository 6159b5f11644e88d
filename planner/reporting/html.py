"""The run's ``report.html``: one self-contained page a reviewer opens without Python.

It holds the iterations table, the links that forced each R_con tightening (with their ITM loss
against L_max), the independent checker's verdict per iteration, every figure (embedded as PNG
data), and links to the run's tables, manifest and exports beside it. A small script marks on the
page's ``<body>`` how many figures loaded (``data-figures-loaded`` / ``data-figures-failed``), so that
a headless browser can check the page as a reader sees it.
"""

from __future__ import annotations

import base64
import html
from pathlib import Path

import pandas as pd

from terrain.atomic import atomic_path

_STYLE = """body{font-family:sans-serif;margin:2em;max-width:1200px}table{border-collapse:collapse;margin:1em 0}
td,th{border:1px solid #bbb;padding:3px 8px;text-align:right}th{background:#eee}img{max-width:100%;margin:1em 0}
.bad{color:#b00}.ok{color:#070}"""

_CHECK_SCRIPT = """window.addEventListener('load', function () {
  var imgs = Array.prototype.slice.call(document.querySelectorAll('img.figure'));
  var ok = imgs.filter(function (i) { return i.complete && i.naturalWidth > 0; }).length;
  document.body.setAttribute('data-figures-loaded', String(ok));
  document.body.setAttribute('data-figures-failed', String(imgs.length - ok));
});"""


def _table(rows: list[dict], columns: list[str]) -> str:
    head = "".join(f"<th>{html.escape(c)}</th>" for c in columns)
    body = "".join("<tr>" + "".join(f"<td>{html.escape(_cell(r.get(c)))}</td>" for c in columns) + "</tr>"
                   for r in rows)
    return f"<table><tr>{head}</tr>{body}</table>"


def _cell(value) -> str:
    if value is None:
        return "-"
    if isinstance(value, float):
        return f"{value:.4g}"
    return str(value)


def forcing_links(links: pd.DataFrame | None) -> list[dict]:
    """The violated links of one iteration's link table: step, tx, rx, distance, loss and L_max."""
    if links is None or not len(links):
        return []
    bad = links[links.violated]
    return [{"step": int(r.step), "link": f"{r.tx} -> {r.rx}", "distance_m": float(r.distance_m),
             "r_con_m": float(r.r_con_m), "loss_db": float(r.loss_db), "l_max_db": float(r.l_max_db)}
            for r in bad.itertuples()]


def write_report_html(run_dir: Path, manifest: dict, links_by_iteration: dict) -> Path:
    """Write ``run_dir/report.html`` (atomically) from the run's manifest, its figures folder and each
    iteration's link table (``links_by_iteration``: iteration -> DataFrame or None)."""
    run_dir = Path(run_dir)
    parts = [f"<h1>Run {html.escape(manifest['run_id'])}: {html.escape(manifest['scenario'])}</h1>",
             f"<p>Status: <b>{html.escape(str(manifest.get('status')))}</b>; created {html.escape(manifest['created'])}; "
             f"code version {html.escape(str(manifest.get('code_version')))}</p>"]
    rows = []
    for it in manifest["iterations"]:
        n = it.get("n_checker_violations")
        rows.append({"iteration": it["iteration"], "started from": it.get("started_from"), "solver": it["status"],
                     "objective": it.get("objective"), "bound": it.get("bound"),
                     "gap %": None if it.get("gap") is None else 100 * it["gap"], "mission s": it.get("mission_s"),
                     "solve s": it.get("solve_s"),
                     "checker": None if n is None else ("passes" if n == 0 else f"{n} constraint violations"),
                     "violated links": it.get("n_violated_links"), "R_con changes": it.get("n_rcon_changes"),
                     "links in shadows": it.get("n_shadow_links")})
    parts += ["<h2>Iterations</h2>", _table(rows, list(rows[0]) if rows else ["iteration"])]
    if manifest.get("diagnosis"):  # an infeasible model: which constraint group, and which inputs
        parts.append(f"<h2>Why iteration {manifest['diagnosis']['iteration']} has no plan</h2>")
        parts.append("<ul>" + "".join(f"<li>{html.escape(c)}</li>" for c in manifest["diagnosis"]["causes"]) + "</ul>")
    parts.append("<h2>Links that forced each tightening</h2>")
    for it in manifest["iterations"]:
        k = it["iteration"]
        forced = forcing_links(links_by_iteration.get(k))
        changes = it.get("r_con_changes") or []
        parts.append(f"<h3>Iteration {k}</h3>")
        if not forced:
            parts.append("<p class='ok'>No data-carrying link exceeded L_max.</p>")
            continue
        parts.append(_table(forced, ["step", "link", "distance_m", "r_con_m", "loss_db", "l_max_db"]))
        parts.append(_table([{"step": c["step"], "pair": f"{c['node_a']}-{c['node_b']}", "old_m": c["old_m"],
                              "new_m": c["new_m"], "rule": c.get("rule", "paper"), "exhausted": c["exhausted"],
                              "every_step": bool(c.get("pair_wide", False))}
                             for c in changes], ["step", "pair", "old_m", "new_m", "rule", "exhausted", "every_step"]))
    if manifest.get("oscillation"):
        parts += ["<h2 class='bad'>Violations that came back</h2>",
                  _table(manifest["oscillation"], ["node_a", "node_b", "step", "tightened_in", "fixed_in", "back_in"])]
    if manifest.get("kept_failing"):
        parts += ["<h2 class='bad'>What the loop kept failing on</h2>",
                  _table([{"pair": f"{r['node_a']}-{r['node_b']}", "iterations": r["iterations"], "steps": r["steps"],
                           "rules": ", ".join(r["rules"]), "region_m": _region(r["region_m"])}
                          for r in manifest["kept_failing"]], ["pair", "iterations", "steps", "rules", "region_m"])]
    covers = sorted((run_dir / "figures").glob("coverage_*.png"))
    if covers:
        parts.append("<h2>Coverage of the base stations</h2><p>Where a vehicle's link to each base station is "
                     "within L_max (max(ITM, free space), propagation.coverage), at the level nearest the final "
                     "plan's median height; the violated links above are marked. Every level is in "
                     "coverage/&lt;base&gt;.geojson.</p>")
        parts += [_figure(png) for png in covers]
    parts.append("<h2>Figures</h2>")
    for png in sorted(set((run_dir / "figures").glob("*.png")) - set(covers)):
        parts.append(_figure(png))
    files = sorted(p.relative_to(run_dir).as_posix() for p in run_dir.rglob("*")
                   if p.is_file() and p.suffix in (".parquet", ".json", ".tif", ".kml", ".geojson", ".plan",
                                                   ".waypoints", ".ionrc", ".csv"))
    parts += ["<h2>Files of this run</h2><ul>"] + [f"<li><a href='{html.escape(f)}'>{html.escape(f)}</a></li>"
                                                   for f in files] + ["</ul>"]
    page = (f"<!DOCTYPE html><html><head><meta charset='utf-8'><title>dtnplan {html.escape(manifest['run_id'])}</title>"
            f"<style>{_STYLE}</style><script>{_CHECK_SCRIPT}</script></head><body>{''.join(parts)}</body></html>")
    path = run_dir / "report.html"
    with atomic_path(path, suffix=".html") as tmp:
        Path(tmp).write_text(page, encoding="utf-8")
    return path


def _region(region: dict | None) -> str:
    """x, y, z ranges [m] of a region, as text."""
    if not region:
        return "-"
    return ", ".join(f"{axis[0]} {lo:.0f}..{hi:.0f}" for axis, (lo, hi) in region.items())


def _figure(png: Path) -> str:
    """A PNG figure inline, under its name."""
    data = base64.b64encode(png.read_bytes()).decode("ascii")
    return (f"<h3>{html.escape(png.stem.replace('_', ' '))}</h3>"
            f"<img class='figure' alt='{html.escape(png.name)}' src='data:image/png;base64,{data}'>")
