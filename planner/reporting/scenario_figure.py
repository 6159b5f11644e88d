"""A picture of a mission before its solve (``dtnplan scenario show --figure``): what the user wrote
over the terrain, and how far the TIN the MILP flies over lies above the DEM.

Left: the DEM's ground (shaded, with contours) in the flight box, the tasks' waypoints in order, the
starts, the landing, the base stations and the no-fly zones. Right: the TIN's height above the DEM
(TIN surface minus ground [m]: the conservative lift of eqs. (17)-(24), which the MILP's terrain
constraints use as the ground), its triangles' edges, and the same positions, each labelled with its
height above the TIN (the clearance the plan starts from).
"""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.patches import Polygon as PolygonPatch, Rectangle  # noqa: E402

from planner.reporting.figures import VEHICLE_COLOURS  # noqa: E402


def tin_above_dem_m(grid, tin) -> np.ndarray:
    """The TIN's height above the DEM at each node of the grid [m] (NaN outside the TIN)."""
    xx, yy = np.meshgrid(grid.x_m, grid.y_m)
    return tin.height_at(xx.ravel(), yy.ravel()).reshape(xx.shape) - grid.z_m


def _positions(ax, scenario, tin=None) -> None:
    """Tasks, starts, landing, bases and no-fly zones on one axis (labels: the height above the TIN)."""
    def above(p) -> str:
        if tin is None:
            return ""
        h = float(tin.height_at(np.atleast_1d(p[0]), np.atleast_1d(p[1]))[0])
        return "" if np.isnan(h) else f" {p[2] - h:+.0f} m"
    for zone in scenario.no_fly_zones:
        ax.add_patch(PolygonPatch(np.asarray(zone.polygon_m), closed=True, fc="red", alpha=0.25, ec="darkred",
                                  lw=1.2, label=None))
        c = np.asarray(zone.polygon_m).mean(axis=0)
        ax.annotate(zone.name, c, fontsize=7, color="darkred", ha="center")
    for task in scenario.tasks:
        wp = np.asarray(task.waypoints_m, dtype=float)
        ax.plot(wp[:, 0], wp[:, 1], "k-", lw=1.0, alpha=0.7)
        ax.plot(wp[:, 0], wp[:, 1], "ko", mfc="white", ms=5)
        ax.annotate(f"{task.name}{above(wp[0])}", wp[0, :2], textcoords="offset points", xytext=(5, 5), fontsize=7)
    for k, v in enumerate(scenario.vehicles):
        p = v.initial_position_m
        ax.plot(p[0], p[1], "^", color=VEHICLE_COLOURS[k % len(VEHICLE_COLOURS)], mec="k", ms=9,
                label=f"{v.name} start")
    ax.plot(*scenario.landing_m[:2], "ks", mfc="none", ms=10, label="landing")
    ax.annotate(f"landing{above(scenario.landing_m)}", scenario.landing_m[:2], textcoords="offset points",
                xytext=(5, -10), fontsize=7)
    for b in scenario.base_stations:
        ax.plot(*b.position_m[:2], "o", color="gold", mec="k", ms=10, label=b.name)
    lim = scenario.limits
    ax.add_patch(Rectangle((lim.x_min_m, lim.y_min_m), lim.x_max_m - lim.x_min_m, lim.y_max_m - lim.y_min_m,
                           fill=False, ec="k", lw=1.5, ls="--"))
    ax.set_xlim(lim.x_min_m, lim.x_max_m)
    ax.set_ylim(lim.y_min_m, lim.y_max_m)
    ax.set_aspect("equal")
    ax.set_xlabel("east [m]")
    ax.set_ylabel("north [m]")


def scenario_figure(scenario, grid, tin, dem_name: str = ""):
    """The mission over the DEM, and the TIN's height above the DEM (the module's docstring)."""
    wide = (scenario.limits.x_max_m - scenario.limits.x_min_m) > (scenario.limits.y_max_m - scenario.limits.y_min_m)
    fig, axes = plt.subplots(2 if wide else 1, 1 if wide else 2, figsize=(11, 10) if wide else (13, 6.5))
    ground, lift = axes
    cell_m = float(grid.x_m[1] - grid.x_m[0])
    shade = matplotlib.colors.LightSource(azdeg=315, altdeg=45).hillshade(grid.z_m, dx=cell_m, dy=cell_m)
    extent = (grid.x_m[0], grid.x_m[-1], grid.y_m[0], grid.y_m[-1])
    ground.imshow(shade, cmap="gray", origin="lower", extent=extent, alpha=0.6)
    im = ground.imshow(grid.elevation_m, cmap="terrain", origin="lower", extent=extent, alpha=0.55)
    cs = ground.contour(grid.x_m, grid.y_m, grid.elevation_m, levels=10, colors="k", linewidths=0.4, alpha=0.6)
    ground.clabel(cs, fontsize=6, fmt="%.0f")
    fig.colorbar(im, ax=ground, shrink=0.8, label="ground [m above the DEM's datum]")
    _positions(ground, scenario)
    ground.legend(fontsize=7, loc="upper right")
    ground.set_title(f"{scenario.name}: {len(scenario.vehicles)} UAVs, {len(scenario.tasks)} tasks, "
                     f"N = {scenario.n_steps}" + (f"\nover {dem_name}" if dem_name else ""), fontsize=9)
    above = tin_above_dem_m(grid, tin)
    im = lift.imshow(above, cmap="magma_r", origin="lower", extent=extent, vmin=0.0,
                     vmax=max(float(np.nanmax(above)), 1.0))
    v = tin.vertices_m
    lift.triplot(v[:, 0], v[:, 1], tin.triangles, color="0.3", lw=0.3, alpha=0.6)
    fig.colorbar(im, ax=lift, shrink=0.8, label="TIN above the DEM [m]")
    _positions(lift, scenario, tin)
    lift.set_title(f"TIN: {tin.n_triangles} triangles, up to {float(np.nanmax(above)):.0f} m above the DEM; "
                   "labels: height above the TIN", fontsize=9)
    fig.tight_layout()
    return fig
