"""The run's reports: one Parquet file per table, all iterations in one file with an ``iteration``
column, written atomically (column names carry their units), and the figures (planner.reporting.figures)."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq

from planner.model.solution import Plan
from terrain.atomic import atomic_path, sha256_file

SCHEMAS = {
    "trajectory": ["iteration", "vehicle", "step", "t_s", "x_m", "y_m", "z_m", "vx_mps", "vy_mps", "vz_mps",
                   "speed_mps", "sensing", "task", "ground_m", "clearance_m"],
    "visits": ["iteration", "task", "waypoint", "vehicle", "step"],
    "links": ["iteration", "step", "t_s", "tx", "rx", "distance_m", "r_con_m", "planned_rate_mbps", "itm_db",
              "fspl_db", "loss_db", "l_max_db", "carries_data", "violated"],
    "flows": ["iteration", "step", "tx", "rx", "source", "created_step", "rate_mbps"],
    "buffers": ["iteration", "step", "node", "stored_mbit"],
    "iterations": ["iteration", "status", "objective", "bound", "gap", "mission_s", "solve_s", "n_checker_violations",
                   "n_violated_links", "n_rcon_changes", "n_shadow_links"],
}


def trajectory_with_ground(trajectory: pd.DataFrame, grid) -> pd.DataFrame:
    """Add the ground height below each position (the DEM grid, ENU z) and the clearance above it."""
    out = trajectory.copy()
    out["ground_m"] = grid.height_at(out.x_m.to_numpy(), out.y_m.to_numpy())
    out["clearance_m"] = out.z_m - out.ground_m
    return out


def write_table(frames: list[pd.DataFrame], name: str, run_dir: str | Path) -> Path:
    """Concatenate per-iteration frames (each with an ``iteration`` column) into ``<name>.parquet``."""
    columns = SCHEMAS[name]
    present = [f for f in frames if f is not None and len(f)]
    df = pd.concat(present, ignore_index=True) if present else pd.DataFrame(columns=columns)
    extra = [c for c in df.columns if c not in columns]
    df = df[columns + extra]
    path = Path(run_dir) / f"{name}.parquet"
    with atomic_path(path) as tmp:
        pq.write_table(pa.Table.from_pandas(df, preserve_index=False), tmp)
    return path


def read_table(run_dir: str | Path, name: str) -> pd.DataFrame:
    return pq.read_table(Path(run_dir) / f"{name}.parquet").to_pandas()


@dataclass
class IterationOutputs:
    """What one iteration of the loop gave, for the reports: the solver's summary and trace, the plan
    (None without one), the link analysis and the R_con changes."""

    iteration: int
    summary: dict
    trace: list
    plan: Plan | None = None
    links: pd.DataFrame | None = None
    changes: list[dict] = field(default_factory=list)
    mission_s: float | None = None
    n_checker_violations: int | None = None


def write_reports(run_dir: str | Path, scenario, grid, iterations: list[IterationOutputs],
                  manifest: dict | None = None, coverage: dict | None = None) -> dict[str, str]:
    """The run's tables (one Parquet file each, all iterations) and figures (planner.reporting.figures) into
    ``run_dir``, each base station's coverage (``coverage``: base -> propagation.coverage.CoverageMap) as a
    figure and a GeoJSON layer (planner.reporting.coverage), and with the run's ``manifest`` (as written so
    far) its ``report.html`` (planner.reporting.html); returns each written file (and the run's
    scenario.json and terrain.tif) with its sha256."""
    from planner.reporting.figures import write_figures
    from planner.reporting.html import write_report_html

    run_dir = Path(run_dir)
    frames = {name: [] for name in SCHEMAS}
    plans = {}
    for it in iterations:
        s = it.summary
        frames["iterations"].append(pd.DataFrame([{
            "iteration": it.iteration, "status": s["status"], "objective": s["objective"], "bound": s["bound"],
            "gap": s["gap"], "mission_s": it.mission_s, "solve_s": s["solve_s"], "n_checker_violations": it.n_checker_violations,
            "n_violated_links": None if it.links is None else int(it.links.violated.sum()),
            "n_rcon_changes": len([c for c in it.changes if not c["exhausted"] and c.get("rule") != "shadow"]),
            "n_shadow_links": len([c for c in it.changes if c.get("rule") == "shadow"])}]))
        if it.plan is None:
            continue
        plans[it.iteration] = it.plan
        frames["trajectory"].append(trajectory_with_ground(it.plan.trajectory, grid).assign(iteration=it.iteration))
        for name in ("visits", "flows", "buffers"):
            frames[name].append(getattr(it.plan, name).assign(iteration=it.iteration))
        if it.links is not None:
            frames["links"].append(it.links.assign(iteration=it.iteration))
    out = {}
    for name, parts in frames.items():
        out[f"{name}.parquet"] = sha256_file(write_table(parts, name, run_dir))
    traces = {it.iteration: it.trace for it in iterations}
    for path in write_figures(run_dir / "figures", scenario, grid, plans, frames, traces):
        out[f"figures/{path.name}"] = sha256_file(path)
    if coverage:
        from planner.reporting.coverage import write_coverage_reports

        final = plans[max(plans)] if plans else None
        for path in write_coverage_reports(run_dir, scenario, grid, coverage, final,
                                           {it.iteration: it.changes for it in iterations}):
            out[path.relative_to(run_dir).as_posix()] = sha256_file(path)
    for name in ("scenario.json", "terrain.tif"):
        out[name] = sha256_file(run_dir / name)
    if manifest is not None:
        page = write_report_html(run_dir, manifest, {it.iteration: it.links for it in iterations})
        out["report.html"] = sha256_file(page)
    return out
