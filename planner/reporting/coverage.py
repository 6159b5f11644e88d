"""Each base station's coverage in a run's reports: a figure beside the links that forced tightening,
and a GIS layer of the covered area (GeoJSON, WGS 84 lon/lat), as SPLAT! draws a station's coverage.

The maps are propagation.coverage's (max(ITM, free space) from each lattice point to the station,
planner.loop.shadows.coverage_maps). A point is covered where that loss is at most L_max; the shadow
is the rest of the lattice where a vehicle can fly. The figure shows the level nearest the final
plan's median flying height; the layer holds every level.
"""

from __future__ import annotations

import json
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from rasterio.features import shapes  # noqa: E402
from rasterio.transform import Affine  # noqa: E402
from shapely.geometry import mapping, shape  # noqa: E402

from planner.reporting.exports.geo import ELLIPSOID, MSL, to_geodetic  # noqa: E402
from propagation.coverage import CoverageMap  # noqa: E402
from terrain.atomic import atomic_path  # noqa: E402

#: covered areas are simplified by this much [m] (a third of the default 10 m cell) before export
SIMPLIFY_M = 3.0


def figure_level(cov: CoverageMap, plan) -> int:
    """The map level nearest the final plan's median flying height (the middle level without a plan)."""
    if plan is None or not len(plan.trajectory):
        return len(cov.z_m) // 2
    return int(np.abs(cov.z_m - float(np.median(plan.trajectory.z_m))).argmin())


def violated_at(changes_by_iteration: dict, base: str) -> list[tuple[int, list[float], str]]:
    """(iteration, the vehicle's position [m], rule) of every violated link to ``base``."""
    out = []
    for k, changes in sorted(changes_by_iteration.items()):
        for c in changes:
            if c.get("node_b") == base and c.get("position_a_m") is not None:
                out.append((k, c["position_a_m"], c.get("rule", "paper")))
            elif c.get("node_a") == base and c.get("position_b_m") is not None:
                out.append((k, c["position_b_m"], c.get("rule", "paper")))
    return out


def coverage_figure(scenario, grid, cov: CoverageMap, base: str, plan, changes_by_iteration: dict):
    """Top view of ``base``'s coverage at one level: loss minus L_max (covered below 0, shadow above),
    terrain contours, the final plan's tracks and where links to the base were violated."""
    l_max = scenario.communication.l_max_db
    k = figure_level(cov, plan)
    fig, ax = plt.subplots(figsize=(6.4, 7))
    margin = np.clip(cov.loss_db[k] - l_max, -30.0, 30.0)
    im = ax.pcolormesh(cov.x_m, cov.y_m, np.ma.masked_invalid(margin), cmap="RdYlGn_r", vmin=-30, vmax=30,
                       shading="nearest")
    fig.colorbar(im, ax=ax, shrink=0.7, label=f"loss - L_max [dB] (L_max {l_max:g} dB)")
    if np.isfinite(cov.loss_db[k]).any():
        ax.contour(cov.x_m, cov.y_m, np.nan_to_num(cov.loss_db[k] - l_max, nan=99.0), levels=[0.0], colors="k",
                   linewidths=1.2)
    ax.contour(grid.x_m, grid.y_m, grid.z_m, levels=10, colors="0.4", linewidths=0.4)
    if plan is not None:
        for vehicle, rows in plan.trajectory.groupby("vehicle"):
            ax.plot(rows.x_m, rows.y_m, "-", color="k", lw=0.8, alpha=0.7)
    marks = {"shadow": ("X", "tab:purple"), "paper": ("x", "k"), "itm": ("x", "k")}
    for it, pos, rule in violated_at(changes_by_iteration, base):
        m, c = marks.get(rule, ("x", "k"))
        ax.plot(pos[0], pos[1], m, color=c, ms=8)
        ax.annotate(str(it), pos[:2], textcoords="offset points", xytext=(4, 4), fontsize=7)
    node = cov.node_m
    ax.plot(node[0], node[1], "o", color="gold", mec="k", ms=10)
    ax.set_aspect("equal")
    ax.set_xlabel("east [m]")
    ax.set_ylabel("north [m]")
    ax.set_title(f"{scenario.name}: coverage of {base} at z = {cov.z_m[k]:.0f} m (ENU)\n"
                 "black line: loss = L_max; x: violated links (number: iteration; purple: in a link shadow)",
                 fontsize=8)
    return fig


def covered_polygons(cov: CoverageMap, l_max_db: float, level: int):
    """The covered area at one level as shapely polygons in ENU metres (cell-exact, then simplified)."""
    covered = (cov.loss_db[level] <= l_max_db).astype(np.uint8)
    cell = cov.cell_m
    transform = Affine(cell, 0.0, float(cov.x_m[0]) - cell / 2, 0.0, cell, float(cov.y_m[0]) - cell / 2)
    return [shape(geom).simplify(SIMPLIFY_M) for geom, value in shapes(covered, mask=covered.astype(bool),
                                                                         transform=transform) if value == 1]


def coverage_geojson(frame, cov: CoverageMap, base: str, l_max_db: float) -> dict:
    """An RFC 7946 FeatureCollection: one (Multi)Polygon feature per covered region and level,
    lon/lat on WGS 84, the level's height in the DEM's datum (MSL) and on the ellipsoid as properties."""
    features = []
    for k, z in enumerate(cov.z_m):
        for poly in covered_polygons(cov, l_max_db, k):
            geo = mapping(poly)

            def ring(coords):
                xyz = np.array([[x, y, float(z)] for x, y in coords])
                p = to_geodetic(frame, xyz)
                return [[round(float(lon), 7), round(float(lat), 7)] for lat, lon in zip(p.lat_deg, p.lon_deg)]

            centre = to_geodetic(frame, [[float(poly.centroid.x), float(poly.centroid.y), float(z)]])
            features.append({"type": "Feature", "geometry": {"type": "Polygon",
                                                             "coordinates": [ring(r) for r in geo["coordinates"]]},
                             "properties": {"base": base, "level": k, "z_enu_m": float(z),
                                            "height_msl_m": round(float(centre.msl_m[0]), 2),
                                            "height_ellipsoid_m": round(float(centre.ellipsoid_m[0]), 2),
                                            "l_max_db": l_max_db, "area_m2": round(float(poly.area), 1),
                                            "covered": True}})
    return {"type": "FeatureCollection", "name": f"coverage of {base}",
            "dtnplan": {"what": f"where a vehicle's link to {base} is within L_max = {l_max_db:g} dB "
                                "(max(ITM, free space)), one feature per region and level",
                        "cell_m": cov.cell_m, "levels_z_enu_m": [float(z) for z in cov.z_m],
                        "height_msl": MSL, "height_ellipsoid": ELLIPSOID},
            "features": features}


def write_coverage_reports(run_dir, scenario, grid, coverage: dict, plan, changes_by_iteration: dict) -> list[Path]:
    """figures/coverage_<base>.png and coverage/<base>.geojson for each base station's map."""
    from planner.reporting.figures import save_figure

    run_dir = Path(run_dir)
    paths = []
    for base, cov in coverage.items():
        paths.append(save_figure(coverage_figure(scenario, grid, cov, base, plan, changes_by_iteration),
                           run_dir / "figures" / f"coverage_{base}.png"))
        path = run_dir / "coverage" / f"{base}.geojson"
        path.parent.mkdir(parents=True, exist_ok=True)
        doc = coverage_geojson(grid.frame, cov, base, scenario.communication.l_max_db)
        with atomic_path(path, suffix=".geojson") as tmp:
            Path(tmp).write_text(json.dumps(doc), encoding="utf-8")
        paths.append(path)
    return paths
