"""The terrain model of (17)-(24): per vehicle and step the triangles its position bounds meet, the
triangle's choice in ceil(log2 T) bits (planner.model.terrain_sets); the same plans as the paper's
one-hot choice over the whole TIN, at a cost that does not grow with the whole TIN."""

import math

import numpy as np
import pytest

from planner import FormulationOptions, PlannerData, SolveOptions, build_model, plan_once
from planner.model.build import terrain_binaries
from planner.model.directions import polytope_factor, unit_directions
from planner.model.terrain_sets import morton_order, triangles_meeting
from planner.scenario.schema import ScenarioError
from terrain import EnuFrame, TerrainGrid, build_tin
from terrain.tin import locate

from .tiny import ridge_grid, ridge_height_m, scenario

EXACT = SolveOptions(time_limit_s=60.0, mip_gap=1e-6, progress=False)
ROUGH = SolveOptions(time_limit_s=30.0, mip_gap=0.05, progress=False)
PAPER = FormulationOptions(terrain_encoding="one-hot", terrain_local_triangles=False)


def over_the_ridge(**overrides):
    """One UAV from x = 100 m to a task beyond the ridge of tiny.ridge_grid and back, low (150 m):
    the ridge's top (220 m) needs 320 m with the clearance."""
    return scenario(tasks=[dict(name="A", waypoints_m=[[1000.0, 500.0, 150.0]])],
                    vehicles=[dict(name="uav1", initial_position_m=[100.0, 500.0, 150.0])],
                    landing_m=[100.0, 500.0, 150.0], horizon_s=120.0, **overrides)


@pytest.fixture(scope="module")
def ridge():
    grid = ridge_grid()
    return grid, build_tin(grid, max_error_m=0.5, max_triangles=64)


@pytest.mark.parametrize("options", [FormulationOptions(), FormulationOptions(terrain_encoding="one-hot"),
                                     FormulationOptions(terrain_local_triangles=False)],
                         ids=["log-local", "one-hot-local", "log-whole-tin"])
def test_every_encoding_gives_the_paper_formulations_optimum(ridge, options):
    grid, tin = ridge
    sc = over_the_ridge()
    paper = plan_once(sc, tin, grid=grid, solve_options=EXACT, formulation=PAPER)
    ours = plan_once(sc, tin, grid=grid, solve_options=EXACT, formulation=options)
    assert paper.solve.status == ours.solve.status == "optimal"
    assert ours.plan.mission_s == paper.plan.mission_s
    assert ours.solve.objective == pytest.approx(paper.solve.objective, rel=1e-5)
    assert ours.checker_ok
    over = ours.plan.trajectory
    assert (over.z_m.to_numpy() >= ridge_height_m(over.x_m.to_numpy()) + sc.terrain_clearance_m - 1e-3).all()
    assert over.z_m.max() > 150.0 + 1e-3  # it climbed for the ridge's flanks at the sample times


def test_the_triangle_sets_hold_every_position_the_bounds_allow(ridge):
    grid, tin = ridge
    data = PlannerData(over_the_ridge(), tin)
    rng = np.random.default_rng(3)
    order = morton_order(tin)
    assert sorted(order) == list(range(tin.n_triangles))
    some_smaller = False
    for (p, i), chosen in data.terrain_sets.items():
        b = data.position_bounds[p, i]
        x = rng.uniform(b[0, 0], b[0, 1], 200)
        y = rng.uniform(b[1, 0], b[1, 1], 200)
        tri, _ = locate(tin.vertices_m[:, :2], tin.triangles, x, y)
        assert set(tri[tri >= 0]) <= set(chosen.triangles.tolist()), (p, i)
        assert chosen.n_bits == (math.ceil(math.log2(len(chosen.triangles))) if len(chosen.triangles) > 1 else 0)
        codes = {tuple(c) for c in chosen.codes}
        assert len(codes) == len(chosen.triangles), "every triangle its own code"
        some_smaller |= len(chosen.triangles) < tin.n_triangles
    assert some_smaller, "the first steps' bounds leave triangles out"
    box = triangles_meeting(tin, order, 0.0, 10.0, 0.0, 10.0)
    assert 1 <= len(box) < tin.n_triangles


def rugged_grid(cell_m=20.0, size_m=2000.0):
    xs = np.arange(0.0, size_m + cell_m / 2, cell_m)
    gx, gy = np.meshgrid(xs, xs)
    z = 200 + 80 * np.sin(gx / 290.0) * np.cos(gy / 250.0) + 40 * np.sin((gx + 2 * gy) / 410.0)
    return TerrainGrid(x_m=xs, y_m=xs, z_m=z, elevation_m=z, frame=EnuFrame(60.0, 10.0))


def test_a_fine_tin_flies_150_m_above_rugged_ground_that_a_coarse_one_refuses():
    """150 m above the ground with 100 m of clearance: a coarse TIN lies too far above the ground at
    the waypoints (refused, naming the waypoint); a fine one (hundreds of triangles) is accepted and its
    model's terrain binaries stay at ceil(log2 T) per vehicle and step, where the paper's would be T."""
    grid = rugged_grid()
    ground = lambda x, y: float(grid.height_at([x], [y])[0])  # noqa: E731
    points = [(400.0, 400.0), (1000.0, 700.0), (1500.0, 1300.0)]
    sc = scenario(limits=dict(x_min_m=0, x_max_m=2000, y_min_m=0, y_max_m=2000, z_min_m=0, z_max_m=800),
                  vehicles=[dict(name="uav1", initial_position_m=[200.0, 200.0, ground(200, 200) + 150.0])],
                  landing_m=[200.0, 200.0, ground(200, 200) + 150.0], horizon_s=200.0,
                  tasks=[dict(name="A", waypoints_m=[[x, y, ground(x, y) + 150.0] for x, y in points])])
    coarse = build_tin(grid, max_error_m=0.5, max_triangles=16)
    assert coarse.max_lift_m > 50.0
    with pytest.raises(ScenarioError, match="terrain_clearance_m"):
        build_model(PlannerData(sc, coarse))
    fine = build_tin(grid, max_error_m=0.5, max_triangles=1024)
    assert fine.n_triangles > 512
    data = PlannerData(sc, fine)
    bits = terrain_binaries(data)
    assert bits <= data.n * math.ceil(math.log2(fine.n_triangles))
    assert terrain_binaries(PlannerData(sc, fine, options=PAPER)) == data.n * fine.n_triangles
    result = plan_once(sc, fine, grid=grid, solve_options=SolveOptions(time_limit_s=60.0, mip_gap=0.05,
                                                                       progress=False))
    assert result.plan is not None and result.checker_ok  # the checker's DEM clearance included
    traj = result.plan.trajectory
    agl = traj.z_m.to_numpy() - grid.height_at(traj.x_m.to_numpy(), traj.y_m.to_numpy())
    assert agl.min() >= sc.terrain_clearance_m - 1e-3


def test_auto_with_a_focus_follows_the_dem_near_the_mission_within_max_above_m(jacksboro_tif):
    """tin.focus_m and tin.max_above_m over the real DEM: "auto" goes on until the TIN lies within
    max_above_m of the DEM along the mission's ways, with fewer triangles than a TIN as close everywhere."""
    from planner.scenario.tin_budget import scenario_tin
    from planner.scenario.tin_focus import mission_segments_m, scenario_focus
    from terrain import Box, load_terrain

    grid = load_terrain(jacksboro_tif, EnuFrame(36.59, -84.25, 0.0), Box(0, 6000, 0, 6000), cell_m=90)
    ground = lambda x, y: float(grid.height_at([x], [y])[0])  # noqa: E731
    line = [(600.0, 600.0), (2400.0, 1900.0), (4200.0, 3500.0)]
    tin_options = {"max_triangles": "auto", "max_error_m": 1.0, "cell_m": 90.0, "focus_m": 300.0, "max_above_m": 25.0}
    sc = scenario(limits=dict(x_min_m=0, x_max_m=6000, y_min_m=0, y_max_m=6000, z_min_m=0, z_max_m=1500),
                  vehicles=[dict(name="uav1", initial_position_m=[400.0, 400.0, ground(400, 400) + 150.0])],
                  landing_m=[400.0, 400.0, ground(400, 400) + 150.0], horizon_s=300.0, tin=tin_options,
                  tasks=[dict(name="A", waypoints_m=[[x, y, ground(x, y) + 150.0] for x, y in line])])
    segments = mission_segments_m(sc)
    assert any(np.allclose(s, [600.0, 600.0, 2400.0, 1900.0]) for s in segments)  # along the line
    assert any(np.allclose(s, [400.0, 400.0, 600.0, 600.0]) for s in segments)  # start to the line's end
    focus = scenario_focus(sc, grid)
    focused = scenario_tin(sc, lambda budget, max_error_m=None: build_tin(grid, max_error_m or 1.0, budget, focus=focus))
    assert focused.max_above_focus_m <= 25.0
    everywhere = scenario_tin(sc.model_copy(update={"tin": sc.tin.model_copy(update={"focus_m": None})}),
                              lambda budget, max_error_m=None: build_tin(grid, max_error_m or 1.0, budget))
    assert everywhere.max_above_m <= 25.0
    assert focused.n_triangles < everywhere.n_triangles


def test_a_ridge_narrower_than_a_step_is_cleared_between_the_steps_with_between_steps(ridge):
    """The ridge of tiny.ridge_grid is 300 m wide at its foot, about two steps of flight: at the sample
    times alone a plan clears it while its straight way from one sample to the next cuts through the
    ridge (the per-step check misses it). With tin.between_steps the TIN lies above the DEM's highest
    point within a step's flight, and the plan clears the DEM along every way between the samples."""
    from planner.verify import between_steps_clearance_m

    grid, tin = ridge
    per_step = plan_once(over_the_ridge(), tin, grid=grid, solve_options=ROUGH)
    assert per_step.checker_ok  # every sample time clears: the checker of the model as the paper has it
    pos = per_step.plan.trajectory.sort_values("step")[["x_m", "y_m", "z_m"]].to_numpy()
    assert between_steps_clearance_m(pos, grid)[1:].min() < 100.0 - 1.0, "its way cuts the ridge"

    sc = over_the_ridge(tin={"max_triangles": 64, "max_error_m": 0.5, "between_steps": True})
    from planner.scenario.tin_focus import between_steps_m
    safe_tin = build_tin(grid, max_error_m=0.5, max_triangles=64, between_steps_m=between_steps_m(sc))
    assert between_steps_m(sc) == pytest.approx(28.0 * 5.0 * polytope_factor(unit_directions(8)))  # V_max dt, corners
    safe = plan_once(sc, safe_tin, grid=grid, solve_options=ROUGH)
    assert safe.checker_ok  # the checker now checks the ways between the samples too
    pos = safe.plan.trajectory.sort_values("step")[["x_m", "y_m", "z_m"]].to_numpy()
    assert between_steps_clearance_m(pos, grid)[1:].min() >= 100.0 - 1e-3
    assert safe.plan.trajectory.z_m.max() >= 320.0 - 1e-3  # over the ridge's top
    # and the checker catches the per-step plan's way through the ridge once the scenario asks for it
    from planner import verify_plan
    caught = verify_plan(sc, per_step.plan, grid=grid)
    assert "clearance_between_steps" in set(caught.check)
