"""The run's report tables: one Parquet file per table, all iterations in one file with an
``iteration`` column, written atomically. Column names carry their units."""

from __future__ import annotations

from pathlib import Path

import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq

from terrain.atomic import atomic_path

SCHEMAS = {
    "trajectory": ["iteration", "vehicle", "step", "t_s", "x_m", "y_m", "z_m", "vx_mps", "vy_mps", "vz_mps",
                   "speed_mps", "sensing", "task", "ground_m", "clearance_m"],
    "visits": ["iteration", "task", "waypoint", "vehicle", "step"],
    "links": ["iteration", "step", "t_s", "tx", "rx", "distance_m", "r_con_m", "planned_rate_mbps", "itm_db",
              "fspl_db", "loss_db", "l_max_db", "carries_data", "violated"],
    "flows": ["iteration", "step", "tx", "rx", "source", "created_step", "rate_mbps"],
    "buffers": ["iteration", "step", "node", "stored_mbit"],
    "iterations": ["iteration", "status", "objective", "bound", "gap", "mission_s", "solve_s", "n_violations",
                   "n_rcon_changes"],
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
