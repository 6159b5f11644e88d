"""Tiny scenarios solved end to end with HiGHS, checked by the independent checker."""

import math

import highspy
import pytest

from planner import FormulationOptions, PlannerData, SolveOptions, build_model, plan_once, write_mps
from planner.model.diagnose import diagnose_infeasibility
from planner.model.highs import INFEASIBLE
from planner.scenario.schema import ScenarioError

from .tiny import relay_scenario, scenario

QUIET = SolveOptions(time_limit_s=60.0, progress=False)


def test_hand_computed_mission_time(grid, tin):
    # Out along x to the cube at x >= 990 m and back to x <= 110 m. Each axis component of the
    # velocity is at most V_max = 28 m/s (the unit axes are among the directions of (2)), i.e.
    # 140 m per 5 s step: ceil(890 / 140) = 7 steps out, ceil(880 / 140) = 7 steps back.
    result = plan_once(scenario(), tin, grid=grid, solve_options=QUIET)
    assert result.solve.has_plan and result.checker_ok
    assert result.plan.mission_steps == 14
    assert result.solve.objective >= 1400.0


def test_relay_when_the_task_is_out_of_range(grid, tin):
    sc = relay_scenario(t_delay_s=0.0).model_copy(update={"horizon_s": 80.0})
    result = plan_once(sc, tin, grid=grid, solve_options=SolveOptions(time_limit_s=60.0, mip_gap=0.05, progress=False))
    assert result.solve.has_plan and result.checker_ok, result.violations
    flows = result.plan.flows
    relayed = flows[(flows.tx != "base") & (flows.rx.isin(["uav1", "uav2"]))]
    assert len(relayed) > 0, "a UAV must relay the data"
    step = int(relayed.step.iloc[0])
    assert ((flows.step == step) & (flows.rx == "base")).any()
    assert result.plan.buffers.stored_mbit.max() < 1e-6  # t_delay 0: nothing is stored


def test_ferry_when_delay_is_allowed(grid, tin):
    result = plan_once(relay_scenario(t_delay_s=30.0, vehicles=1), tin, grid=grid, solve_options=QUIET)
    assert result.solve.has_plan and result.checker_ok, result.violations
    assert result.plan.buffers.stored_mbit.max() == pytest.approx(10.0)  # dt * c_sensor, carried home
    sensed = result.plan.trajectory[result.plan.trajectory.sensing].step.tolist()
    assert result.plan.flows.step.min() > min(sensed)


def test_two_vehicles_land_apart_and_keep_their_distance(grid, tin):
    sc = scenario(vehicles=[dict(name="uav1", initial_position_m=[100.0, 100.0, 150.0]),
                            dict(name="uav2", initial_position_m=[100.0, 300.0, 250.0])],
                  tasks=[dict(name="A", waypoints_m=[[700.0, 100.0, 150.0]]),
                         dict(name="B", waypoints_m=[[700.0, 500.0, 250.0], [900.0, 500.0, 250.0]])],
                  t_separation_s=10.0)
    result = plan_once(sc, tin, grid=grid, solve_options=QUIET)
    assert result.solve.has_plan and result.checker_ok, result.violations
    traj = result.plan.trajectory
    lands = sorted(traj[traj.landed].groupby("vehicle").step.min())
    assert lands[1] - lands[0] >= 2
    assert set(result.plan.visits.vehicle.groupby(result.plan.visits.task).nunique()) == {1}


def test_big_m_values_do_not_cut_off_a_known_feasible_plan(grid, tin):
    # a plan found with the loosest bounds (box-derived big-M, nothing fixed) stays feasible, with the
    # same mission time, in the model whose big-M values come from the tightened reachable-set bounds
    sc = relay_scenario(t_delay_s=30.0, vehicles=1)
    loose = plan_once(sc, tin, grid=grid, solve_options=QUIET,
                      formulation=FormulationOptions(reachable_bounds=False, fix_unreachable_visits=False))
    assert loose.checker_ok
    tight = build_model(PlannerData(sc, tin))
    m = tight.model
    for row in loose.plan.trajectory.itertuples():
        for d, col in enumerate(("x_m", "y_m", "z_m")):
            if row.step > 0:
                m.vehicle__pos[0, row.step, d].fix(getattr(row, col))
    from planner import solve_model

    result = solve_model(m, QUIET)
    assert result.has_plan
    assert round(m.tasks__eta.value) == loose.plan.mission_steps


def test_model_written_as_mps_reads_into_highs(tmp_path, tin):
    built = build_model(PlannerData(scenario(), tin))
    path = write_mps(built.model, tmp_path / "tiny.mps")
    h = highspy.Highs()
    h.setOptionValue("output_flag", False)
    assert h.readModel(str(path)) == highspy.HighsStatus.kOk
    assert h.getNumCol() >= built.size()["binaries"]
    names = [h.getColName(k)[1] for k in range(20)]
    assert any(n.startswith("vehicle__pos") for n in names)


def test_waypoint_below_the_terrain_is_refused_before_a_solve(tin):
    # a waypoint 1 m above the ground: the terrain clearance (24) makes the task impossible
    sc = scenario(tasks=[dict(name="A", waypoints_m=[[1000.0, 100.0, 25.0]])])
    with pytest.raises(ScenarioError, match="terrain_clearance_m") as err:
        plan_once(sc, tin, solve_options=QUIET)
    assert err.value.field == "tasks[0].waypoints_m[0]"


def test_infeasible_scenario_is_a_status_with_a_diagnosis(tin):
    # a no-fly zone over the task's only waypoint: no plan can visit it
    zone = dict(name="over A", polygon_m=[[850.0, -50.0], [1100.0, -50.0], [1100.0, 250.0], [850.0, 250.0]])
    sc = scenario(no_fly_zones=[zone])
    result = plan_once(sc, tin, solve_options=QUIET)
    assert result.solve.status == INFEASIBLE and result.plan is None
    table = diagnose_infeasibility(PlannerData(sc, tin), time_limit_s=20.0)
    assert table[table.likely_cause].group.tolist() == ["nofly"]


def test_model_size_snapshot_per_group(tin):
    # an accidental change of formulation changes these counts (the paper's terrain formulation: one
    # binary per triangle, every triangle at every step)
    paper = FormulationOptions(terrain_encoding="one-hot", terrain_local_triangles=False)
    sizes = {}
    for skip in ((), ("collision",), ("terrain",)):
        built = build_model(PlannerData(relay_scenario(0.0), tin, options=paper), skip_groups=skip)
        sizes[skip] = built.size()
    full = sizes[()]
    assert full == {"binaries": 1709, "continuous": 915, "constraints": 5995}  # 5994 + the turns' cut
    assert full["binaries"] - sizes[("collision",)]["binaries"] == 6 * 24
    n_tri = tin.n_triangles
    assert full["binaries"] - sizes[("terrain",)]["binaries"] == 2 * 24 * n_tri
    # the log encoding: ceil(log2 T) bits per vehicle and step instead of T binaries, the weights
    # continuous, one code row per bit
    logged = build_model(PlannerData(relay_scenario(0.0), tin)).size()
    bits = 2 * 24 * math.ceil(math.log2(n_tri))
    assert logged["binaries"] == full["binaries"] - 2 * 24 * n_tri + bits
    assert logged["continuous"] == full["continuous"] + 2 * 24 * n_tri
    assert logged["constraints"] == full["constraints"] + bits


def test_no_fly_zone_is_flown_around(grid, tin):
    # a zone across the direct path forces a detour; it is wider (300 m) than one step can hop
    # (140 m): the zones, like all constraints, hold at the sample times
    zone = dict(name="wall", polygon_m=[[450.0, -100.0], [750.0, -100.0], [750.0, 350.0], [450.0, 350.0]])
    result = plan_once(scenario(no_fly_zones=[zone], horizon_s=150.0), tin, grid=grid, solve_options=QUIET)
    assert result.solve.has_plan and result.checker_ok, result.violations
    traj = result.plan.trajectory
    assert traj.y_m.max() >= 350.0 - 1e-6  # around the wall's northern end
    assert result.plan.mission_steps > 14
