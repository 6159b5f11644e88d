"""``dtnplan scenario check|show|convert|list`` (and ``dtnplan scenarios``): a scenario's every check
without a solve, its positions in ENU and geographic form, its ENU form as a file, and the shipped
scenarios."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from tasks.settings import artifacts_root

from .common import add_scenario_and_terrain


def add_parser(sub) -> None:
    p = sub.add_parser("scenario", help="check a scenario without solving it, or list the shipped ones")
    actions = p.add_subparsers(dest="action", metavar="ACTION", required=True)
    check = actions.add_parser("check", help="run every check (schema, radio, terrain, TIN, clearance, horizon, "
                                             "size) without solving; exit 2 naming what is wrong")
    add_scenario_and_terrain(check)
    check.add_argument("--local-metric", action="store_true", help="the DEM has no CRS: its coordinates are ENU metres")
    check.add_argument("--json", action="store_true", help="print one JSON object")
    check.set_defaults(handler=run_check)
    show = actions.add_parser("show", help="every position of a scenario in ENU metres and as lat, lon and "
                                           "height (the DEM's datum and the ellipsoid), with the ground under it "
                                           "and the height above that ground")
    add_scenario_and_terrain(show)
    show.add_argument("--json", action="store_true", help="print one JSON object")
    show.add_argument("--figure", type=Path, metavar="PNG",
                      help="also draw the mission over the terrain and the TIN's height above the DEM into this PNG")
    show.set_defaults(handler=run_show)
    convert = actions.add_parser("convert", help="write the scenario in ENU form (a geographic scenario's positions "
                                                 "converted, every field explicit) as TOML or YAML")
    convert.add_argument("scenario", help="scenario name or file")
    convert.add_argument("-o", "--output", required=True, help="the file to write (.toml, .yaml or .yml)")
    convert.set_defaults(handler=run_convert)
    gen = actions.add_parser("generate", help="seeded scenario files of a family (planner.scenario.generator), each "
                                              "kept only where it passes every check")
    gen.add_argument("family", help="the family: " + ", ".join(f"{k} ({v.description})" for k, v in _families().items()))
    gen.add_argument("--seeds", default="0-9", help="seeds: N, A-B or a comma list (default 0-9)")
    gen.add_argument("-o", "--output", default=None, help="the folder to write (default artifacts/scenarios/FAMILY)")
    gen.add_argument("--terrain", choices=("builtin", "sample:jacksboro"), default=None,
                     help="every scenario over this terrain (default: the family's draw of it)")
    gen.set_defaults(handler=run_generate)
    listing = actions.add_parser("list", help="the shipped scenarios, one line each")
    listing.set_defaults(handler=run_list)
    sub.add_parser("scenarios", help="the shipped scenarios, one line each (as `dtnplan scenario list`)"
                   ).set_defaults(handler=run_list)


def scenario_positions(scenario) -> list[tuple[str, tuple[float, float, float]]]:
    """(field, ENU position [m]) of every position a scenario gives."""
    out = [(f"vehicles[{i}].initial_position_m ({v.name})", v.initial_position_m) for i, v in enumerate(scenario.vehicles)]
    out += [(f"base_stations[{i}].position_m ({b.name})", b.position_m) for i, b in enumerate(scenario.base_stations)]
    out += [(f"tasks[{t}].waypoints_m[{j}] ({task.name})", w) for t, task in enumerate(scenario.tasks)
            for j, w in enumerate(task.waypoints_m)]
    out.append(("landing_m", scenario.landing_m))
    return out


def run_show(args: argparse.Namespace) -> int:
    from planner import load_scenario
    from planner.scenario.terrain_setup import scenario_dem
    from terrain import Box, load_terrain

    scenario = load_scenario(args.scenario)
    dem, frame = scenario_dem(scenario, artifacts_root() / "builtin", args.terrain, args.origin)
    lim = scenario.limits
    grid = load_terrain(dem, frame, Box(lim.x_min_m, lim.x_max_m, lim.y_min_m, lim.y_max_m), scenario.tin.cell_m)
    frame = grid.frame  # as the ingest completes it: the geoid undulation N at the origin, and its model
    datum = grid.source.vertical_datum
    rows = []
    for field, (x, y, z) in scenario_positions(scenario):
        lat, lon, h = frame.enu_to_geodetic(x, y, z)
        ground_z = float(grid.height_at(x, y, "z"))
        rows.append({"field": field, "enu_m": [x, y, z], "lat_deg": float(lat), "lon_deg": float(lon),
                     "height_m": float(h), "height_ellipsoid_m": float(h) + frame.geoid_undulation_m,
                     "ground_m": float(grid.height_at(x, y, "elevation")), "above_ground_m": z - ground_z})
    from planner.reporting.exports.geo import heights_statement

    heights = {**heights_statement(datum, frame),
               "height_m": f"above the DEM's vertical datum ({datum})",
               "height_ellipsoid_m": "above the WGS 84 ellipsoid (height_m + geoid_undulation_m)",
               "ground_m": "the DEM's ground under the point (bilinear on the ingested grid), in its datum",
               "above_ground_m": "height above that ground"}
    figure = _show_figure(scenario, dem, frame, args.figure) if args.figure else None
    if args.json:
        print(json.dumps({"scenario": scenario.name, "origin": frame.as_dict(), "dem": str(dem), "heights": heights,
                          "positions": rows, **({"figure": str(figure)} if figure else {})}))
        return 0
    print(f"{scenario.name}: ENU origin {frame.lat_deg:.6f} N, {frame.lon_deg:.6f} E, {frame.h_m:g} m; DEM {dem.name}")
    print(f"  heights above the DEM's vertical datum: {datum}; ellipsoidal = datum + N, N = "
          f"{frame.geoid_undulation_m:+.2f} m ({frame.geoid_model or 'no geoid model'})")
    print(f"  {'field':<44} {'x_m':>9} {'y_m':>9} {'z_m':>7}  {'lat_deg':>11} {'lon_deg':>11} {'height_m':>9} "
          f"{'ellips_m':>9} {'ground_m':>9} {'AGL_m':>7}")
    for r in rows:
        x, y, z = r["enu_m"]
        print(f"  {r['field']:<44} {x:>9.1f} {y:>9.1f} {z:>7.1f}  {r['lat_deg']:>11.6f} {r['lon_deg']:>11.6f} "
              f"{r['height_m']:>9.1f} {r['height_ellipsoid_m']:>9.1f} {r['ground_m']:>9.1f} {r['above_ground_m']:>7.1f}")
    if figure:
        print(f"figure: {figure}")
    return 0


def _show_figure(scenario, dem, frame, path: Path) -> Path:
    """The mission over the DEM and the TIN's height above it (planner.reporting.scenario_figure) as a PNG."""
    from planner.reporting.figures import save_figure
    from planner.reporting.scenario_figure import scenario_figure
    from planner.scenario.terrain_setup import scenario_terrain

    grid, tin = scenario_terrain(scenario, dem, frame)  # the TIN the MILP would fly over
    return save_figure(scenario_figure(scenario, grid, tin, Path(dem).name), Path(path))


def run_check(args: argparse.Namespace) -> int:
    from planner import load_scenario
    from planner.scenario.checks import check_scenario

    scenario = load_scenario(args.scenario)
    found = check_scenario(scenario, artifacts_root() / "builtin", args.terrain, args.origin,
                           local_metric=args.local_metric)
    if args.json:
        print(json.dumps(found))
        return 0
    print(f"{scenario.name}: every check passed")
    print(f"  {found['vehicles']} UAVs, {found['tasks']} tasks, {found['base_stations']} base station(s), "
          f"N = {found['steps']} steps")
    print(f"  terrain {found['dem']}: grid {found['grid_nodes'][0]} x {found['grid_nodes'][1]}, TIN "
          f"{found['tin_triangles']} triangles (lift up to {found['tin_max_lift_m']:.0f} m, up to "
          f"{found['tin_max_above_dem_m']:.0f} m above the DEM"
          + (f", {found['tin_max_above_dem_in_focus_m']:.0f} m within tin.focus_m" if found["tin_focus_m"] else "")
          + "); every start, waypoint and landing clears it")
    print(f"  model: about {found['estimated_binaries']:,} binaries, {found['terrain_binaries']:,} of them the "
          f"terrain's (limit {found['max_binaries']:,})")
    if "free_space_reach_m" in found:
        print(f"  radio: L_max is met by free space up to {found['free_space_reach_m']:.0f} m "
              f"(R_con starts at {found['r_con_initial_m']:g} m)")
    return 0


def run_convert(args: argparse.Namespace) -> int:
    from planner import load_scenario
    from planner.scenario.files import write_scenario

    scenario = load_scenario(args.scenario, dem_directory=artifacts_root() / "builtin")
    path = write_scenario(scenario, args.output)
    print(f"{scenario.name}: ENU form written to {path}" + (" (geographic positions converted)" if scenario.geographic else ""))
    return 0


def _families() -> dict:
    from planner.scenario.generator import FAMILIES

    return FAMILIES


def parse_seeds(text: str) -> list[int]:
    """``7``, ``0-29`` or ``1,4,9`` as a list of seeds (CommandError naming --seeds otherwise)."""
    from flows.errors import CommandError

    seeds = []
    try:
        for part in text.split(","):
            lo, _, hi = part.strip().partition("-")
            seeds += list(range(int(lo), int(hi or lo) + 1))
    except ValueError:
        raise CommandError(f"--seeds {text!r}: give a seed, a range A-B or a comma list of them") from None
    if not seeds or min(seeds) < 0:
        raise CommandError(f"--seeds {text!r}: no seed, or a negative one")
    return seeds


def run_generate(args: argparse.Namespace) -> int:
    from flows.errors import CommandError
    from planner.scenario.generator import GenerationError, generate

    if args.family not in _families():
        raise CommandError(f"unknown family {args.family!r}; known: {', '.join(_families())}")
    seeds = parse_seeds(args.seeds)
    out = Path(args.output) if args.output else artifacts_root() / "scenarios" / args.family
    failed = 0
    for seed in seeds:
        try:
            made = generate(args.family, seed, out, dem_directory=artifacts_root() / "builtin", terrain=args.terrain)
        except GenerationError as exc:
            print(f"seed {seed}: {exc}")
            failed += 1
            continue
        c = made.checks
        print(f"{made.path}: {c['vehicles']} UAVs, {c['tasks']} tasks, {c['base_stations']} base station(s), "
              f"N = {c['steps']}, about {c['estimated_binaries']:,} binaries, over {Path(c['dem']).name} "
              f"(draw {made.attempts}; every check passed)")
    print(f"{len(seeds) - failed} of {len(seeds)} scenario(s) written to {out}")
    return 0 if failed == 0 else 2


def run_list(args: argparse.Namespace) -> int:
    from planner import load_scenario
    from planner.scenario.files import known_scenarios

    for name, path in sorted(known_scenarios().items()):
        s = load_scenario(path)
        print(f"{name:<14} {len(s.vehicles)} UAVs, {len(s.tasks)} tasks, horizon {s.horizon_s:g} s: {s.description or ''}")
    return 0
