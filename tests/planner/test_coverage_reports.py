"""A run's coverage outputs (planner.reporting.coverage) and what a loop that stopped without
converging kept failing on (planner.loop.stopping.kept_failing).

The covered area's GeoJSON is read back by GDAL/OGR (pyogrio), as QGIS reads it: every covered
lattice point of a level lies inside that level's polygons and no shadowed one does, and the
polygons' areas add up to the covered cells'."""

from __future__ import annotations

import json

import matplotlib.image as mpimg
import numpy as np
import pyogrio
import pytest
from shapely import wkb
from shapely.geometry import Point
from shapely.ops import unary_union

from planner.loop.shadows import coverage_maps
from planner.loop.stopping import kept_failing, kept_failing_text
from planner.reporting.coverage import SIMPLIFY_M, coverage_geojson, write_coverage_reports
from planner.reporting.exports.geo import to_geodetic

from .test_shadows import ridge_relay_scenario
from .tiny import ridge_grid


@pytest.fixture(scope="module")
def mapped():
    sc = ridge_relay_scenario()
    grid = ridge_grid()
    return sc, grid, coverage_maps(sc, grid, cell_m=25.0)["base"]


def test_the_covered_area_read_back_by_ogr_holds_every_covered_point_and_no_shadowed_one(mapped, tmp_path):
    sc, grid, cov = mapped
    l_max = sc.communication.l_max_db
    path = tmp_path / "base.geojson"
    path.write_text(json.dumps(coverage_geojson(grid.frame, cov, "base", l_max)))
    info = pyogrio.read_info(path)
    assert info["geometry_type"] in ("Polygon", "MultiPolygon") and "4326" in info["crs"]
    meta, _, geometry, fields = pyogrio.raw.read(path)
    columns = dict(zip(meta["fields"], fields))
    assert info["features"] == len(geometry) > 0
    covered = cov.loss_db <= l_max
    assert (covered.any(axis=(1, 2)) == np.isin(np.arange(len(cov.z_m)), columns["level"])).all()
    gx, gy = np.meshgrid(cov.x_m, cov.y_m)
    half_cell_deg = 0.5 * cov.cell_m / 111_000.0
    for k, z in enumerate(cov.z_m):
        polys = [wkb.loads(g) for g, level in zip(geometry, columns["level"]) if level == k]
        if not polys:
            continue
        union = unary_union(polys)
        # the ENU areas of the level's features: the covered cells', to the simplification's tolerance
        area = sum(a for a, level in zip(columns["area_m2"], columns["level"]) if level == k)
        perimeter_cells = 4 * np.sqrt(covered[k].sum())
        assert abs(area - covered[k].sum() * cov.cell_m ** 2) <= perimeter_cells * cov.cell_m * SIMPLIFY_M
        rng = np.random.default_rng(k)
        for mask, inside in ((covered[k], True), (np.isfinite(cov.loss_db[k]) & ~covered[k], False)):
            j, i = np.nonzero(mask)
            for n in rng.choice(len(j), size=min(40, len(j)), replace=False) if len(j) else []:
                p = to_geodetic(grid.frame, [[gx[j[n], i[n]], gy[j[n], i[n]], z]])
                point = Point(float(p.lon_deg[0]), float(p.lat_deg[0]))
                if inside:
                    assert union.buffer(half_cell_deg * 0.2).contains(point)
                else:
                    assert not union.buffer(-half_cell_deg * 0.2).contains(point)


def test_the_figure_and_layer_are_written_for_each_base(mapped, tmp_path):
    sc, grid, cov = mapped
    changes = {1: [{"node_a": "uav1", "node_b": "base", "step": 3, "rule": "shadow",
                    "position_a_m": [700.0, 500.0, 150.0], "position_b_m": list(cov.node_m)}]}
    paths = write_coverage_reports(tmp_path, sc, grid, {"base": cov}, None, changes)
    assert sorted(p.relative_to(tmp_path).as_posix() for p in paths) == ["coverage/base.geojson",
                                                                        "figures/coverage_base.png"]
    assert mpimg.imread(tmp_path / "figures" / "coverage_base.png").shape[0] > 500
    assert not list(tmp_path.rglob(".incoming*")) and not list(tmp_path.rglob("*.tmp"))


def test_what_kept_failing_names_the_pair_its_iterations_and_region():
    def change(step, a, b, pos_a, rule="paper"):
        return {"step": step, "node_a": a, "node_b": b, "rule": rule, "exhausted": False,
                "position_a_m": pos_a, "position_b_m": [100.0, 500.0, 50.0] if b == "base" else [0.0, 0.0, 200.0]}

    history = [[change(4, "uav2", "base", [300.0, 900.0, 150.0], "shadow")],
               [change(21, "uav2", "base", [320.0, 950.0, 160.0]), change(9, "uav1", "uav2", [10.0, 20.0, 200.0])],
               [change(22, "uav2", "base", [310.0, 940.0, 140.0])]]
    rows = kept_failing(history, fixed_nodes={"base"})
    assert [(r["node_a"], r["node_b"]) for r in rows] == [("uav2", "base")]  # only what failed at the last
    r = rows[0]
    assert r["iterations"] == [1, 2, 3] and r["steps"] == [4, 21, 22] and r["rules"] == ["paper", "shadow"]
    assert r["region_m"] == {"x_m": [300.0, 320.0], "y_m": [900.0, 950.0], "z_m": [140.0, 160.0]}  # base left out
    text = kept_failing_text(rows)
    assert "uav2-base" in text and "x 300..320 m" in text and "[1, 2, 3]" in text
    assert kept_failing([], fixed_nodes={"base"}) == []
