"""``dtnplan tin``: ingest a DEM (or the built-in terrain) and print its TIN's size and true error."""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import terrain
from tasks.settings import artifacts_root
from terrain.builtin import RELIEFS

from ..errors import CommandError


def add_parser(sub) -> None:
    p = sub.add_parser("tin", help="build the TIN of a DEM (default: the built-in terrain)",
                       description="Ingest a DEM into the local ENU frame and simplify it into a TIN "
                                   "by greedy-insertion Delaunay triangulation.")
    p.add_argument("dem", nargs="?", help=f"GeoTIFF or SRTM .hgt file, or a built-in terrain: {', '.join(RELIEFS)} "
                   "(default: builtin)")
    p.add_argument("--box", nargs=4, type=float, metavar=("XMIN", "XMAX", "YMIN", "YMAX"),
                   help="ENU box [m] (default: the paper's mission area for the built-in terrain, "
                        "else the DEM's extent)")
    p.add_argument("--origin", nargs=3, type=float, metavar=("LAT", "LON", "H"),
                   help="ENU origin: latitude, longitude [deg] and height in the DEM's datum [m] "
                        "(default: the built-in origin, else the DEM's centre at 0 m)")
    p.add_argument("--cell", type=float,
                   help="largest ENU grid spacing [m] (default: the DEM's own ground resolution; 10 m built in)")
    p.add_argument("--max-error", type=float,
                   help="stop at this vertical error [m] (default 10; given alone, no triangle budget applies)")
    p.add_argument("--max-triangles", type=int,
                   help="triangle budget (default 32, unless --max-error is given alone)")
    p.add_argument("--max-grid-nodes", type=int, default=terrain.ingest.MAX_GRID_NODES,
                   help=f"refuse a box needing more grid nodes (default {terrain.ingest.MAX_GRID_NODES:,})")
    p.add_argument("--no-lift", action="store_true", help="do not lift the TIN above the DEM")
    p.add_argument("--lift", choices=terrain.tin.LIFT_MODES, default="vertex",
                   help="conservative lift: least per-vertex (default) or uniform")
    p.add_argument("--local-metric", action="store_true",
                   help="the DEM has no CRS: its coordinates are ENU metres")
    p.add_argument("--vertical-datum", help="the DEM's vertical datum, where the file does not say")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(handler=run)


def tin_targets(max_error_m: float | None, max_triangles: int | None) -> tuple[float, int | None]:
    """The error target [m] and triangle budget: 10 m and 32 triangles by default; an explicit
    error target given alone is honoured with no budget."""
    if max_error_m is not None and max_triangles is None:
        return max_error_m, None
    return (10.0 if max_error_m is None else max_error_m), (32 if max_triangles is None else max_triangles)


def run(args: argparse.Namespace) -> int:
    t0 = time.perf_counter()
    if args.dem is None or args.dem in RELIEFS:
        dem = terrain.builtin_dem_path(artifacts_root() / "builtin", name=args.dem or "builtin")
        frame = terrain.BUILTIN_FRAME if args.origin is None else terrain.EnuFrame(*args.origin)
        box = terrain.BUILTIN_BOX if args.box is None else terrain.Box(*args.box)
    else:
        dem = Path(args.dem)
        if args.origin is not None:
            frame = terrain.EnuFrame(*args.origin)
        elif args.local_metric:
            raise CommandError("--origin LAT LON H is required with --local-metric")
        else:
            frame = terrain.EnuFrame(*terrain.dem_centre(dem), 0.0)
        box = terrain.Box(*args.box) if args.box else terrain.dem_enu_extent(
            dem, frame, local_metric=args.local_metric)
    cell_m = args.cell or max(1.0, terrain.dem_resolution_m(dem, local_metric=args.local_metric))
    max_error_m, max_triangles = tin_targets(args.max_error, args.max_triangles)
    grid = terrain.load_terrain(dem, frame, box, cell_m, local_metric=args.local_metric,
                                vertical_datum=args.vertical_datum, max_grid_nodes=args.max_grid_nodes)
    t1 = time.perf_counter()
    tin = terrain.build_tin(grid, max_error_m, max_triangles, conservative=not args.no_lift, lift=args.lift)
    t2 = time.perf_counter()
    result = {
        "dem": str(dem), "builtin": args.dem is None or args.dem in RELIEFS, "frame": frame.as_dict(),
        "box_m": list(grid.box.as_tuple()), "cell_m": cell_m, "grid_nodes": list(grid.shape[::-1]),
        "max_error_target_m": max_error_m, "max_triangles": max_triangles,
        "vertical_datum": grid.source.vertical_datum, "filled_void_cells": grid.source.filled_void_cells,
        **tin.summary(), "ingest_s": t1 - t0, "tin_s": t2 - t1,
    }
    if args.json:
        print(json.dumps(result))
        return 0
    nx, ny = grid.shape[::-1]
    b = grid.box
    print(f"TIN of {dem}{' (built-in synthetic terrain)' if args.dem is None else ''}")
    print(f"  ENU origin {frame.lat_deg:.5f} deg N, {frame.lon_deg:.5f} deg E, {frame.h_m:g} m; box x "
          f"[{b.x_min_m:.0f}, {b.x_max_m:.0f}] m, y [{b.y_min_m:.0f}, {b.y_max_m:.0f}] m; grid {nx} x {ny} nodes")
    print(f"  vertical datum: {grid.source.vertical_datum}")
    stop = "triangle budget" if tin.stop_reason == "max_triangles" else "error target"
    print(f"  {tin.n_vertices} vertices, {tin.n_triangles} triangles (stopped at the {stop})")
    print(f"  true max error {tin.max_error_m:.2f} m over all {nx * ny} grid nodes ({cell_m:.3g} m cell)")
    if tin.stop_reason == "max_triangles" and tin.max_error_m > max_error_m:
        print(f"  WARNING: the triangle budget ({max_triangles}) stopped the TIN at {tin.max_error_m:.1f} m, "
              f"short of the {max_error_m:g} m error target: raise --max-triangles, or give --max-error alone")
    if args.no_lift:
        print("  not lifted: the TIN lies up to {:.2f} m below the DEM".format(tin.max_below_m))
    else:
        print(f"  conservative {args.lift} lift: up to {tin.max_lift_m:.2f} m; nowhere below the DEM, "
              f"at most {tin.max_above_m:.2f} m above it")
    print(f"  time: ingest {t1 - t0:.2f} s, TIN {t2 - t1:.2f} s")
    return 0
