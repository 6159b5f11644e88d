"""Each stage's body through ``task.fn`` (no Prefect server): it loads its stored inputs, makes one
library call and stores its outputs, which read back as the library's own results."""

import json
import shutil

import numpy as np
import pandas as pd
import pytest

from planner import PlannerData, build_model
from planner.reporting.tables import read_table
from tasks.stages import (
    analyse_plan_links,
    build_milp,
    build_tin_stage,
    diagnose_milp,
    ingest_dem,
    load_array,
    load_plan,
    save_array,
    solve_milp,
    tighten_rcon,
    write_run_reports,
)
from tasks.store import sha256_file, store_file
from terrain import EnuFrame, load_terrain, read_grid_geotiff
from terrain.frame import Box
from terrain.tin_io import load_tin

from .pipeline_inputs import ORIGIN, write_inputs


@pytest.fixture
def stored(tmp_path, monkeypatch):
    monkeypatch.setenv("DTNPLAN_ARTIFACTS", str(tmp_path / "artifacts"))
    from planner import load_scenario

    scenario_path, dem = write_inputs(tmp_path)
    scenario = load_scenario(scenario_path)
    lim = scenario.limits
    box = (lim.x_min_m, lim.x_max_m, lim.y_min_m, lim.y_max_m)
    frame = EnuFrame(*ORIGIN).as_dict()
    grid = ingest_dem.fn(store_file(dem, "dem"), frame, box, scenario.tin.cell_m, local_metric=True)
    return scenario, dem, box, frame, grid


def test_ingest_and_tin_bodies_store_what_the_library_computes(stored):
    scenario, dem, box, frame, grid_ref = stored
    grid = read_grid_geotiff(grid_ref.path)
    direct = load_terrain(dem, EnuFrame(**frame), Box(*box), scenario.tin.cell_m, local_metric=True)
    np.testing.assert_allclose(grid.z_m, direct.z_m)
    tin = load_tin(build_tin_stage.fn(grid_ref, scenario.tin.max_error_m, scenario.tin.max_triangles).path)
    assert 2 <= tin.n_triangles <= scenario.tin.max_triangles


def test_milp_solve_links_tightening_and_report_bodies_read_back(stored, tmp_path):
    scenario, _, _, _, grid_ref = stored
    tin_ref = build_tin_stage.fn(grid_ref, scenario.tin.max_error_m, scenario.tin.max_triangles)
    n = len(scenario.node_names)
    r_con = save_array(np.full((n, n, scenario.n_steps + 1), scenario.communication.r_con_initial_m), "r-con")
    sj = scenario.model_dump_json()
    model = build_milp.fn(sj, tin_ref, r_con)
    assert model["size"] == build_model(PlannerData(scenario, load_tin(tin_ref.path), r_con_m=load_array(r_con))).size()
    solver = {"time_limit_s": 20.0, "mip_gap": 0.05, "threads": 1, "seed": 0, "progress": False}
    solved = solve_milp.fn(sj, tin_ref, grid_ref, r_con, None, solver)
    assert solved["summary"]["start"] == "afresh" and solved["n_checker_violations"] == 0
    plan = load_plan(solved["plan"])
    assert plan.mission_s == solved["mission_s"] and set(plan.trajectory.vehicle) == {"uav1", "uav2"}
    values = json.loads(open(solved["solution"].path).read())
    assert values["tasks__eta"] == plan.mission_steps
    resumed = solve_milp.fn(sj, tin_ref, grid_ref, r_con, solved["solution"], solver)
    assert resumed["summary"]["start"] != "afresh" and resumed["mission_s"] == solved["mission_s"]  # kept as it was
    links = pd.read_parquet(analyse_plan_links.fn(sj, solved["plan"], grid_ref, r_con).path)
    assert {"tx", "rx", "step", "loss_db"} <= set(links.columns) and links.step.min() >= 1
    tight = tighten_rcon.fn(sj, analyse_plan_links.fn(sj, solved["plan"], grid_ref, r_con), r_con, solved["plan"],
                            grid_ref)
    new = load_array(tight["r_con"])
    assert (new <= load_array(r_con)).all() and np.array_equal(new, new.transpose(1, 0, 2))  # shrink, per pair
    assert 2 * len(tight["changes"]) == int((new < load_array(r_con)).sum())  # each change: both directions
    run_dir = tmp_path / "run"
    run_dir.mkdir()
    (run_dir / "scenario.json").write_text(sj)
    shutil.copyfile(grid_ref.path, run_dir / "terrain.tif")
    links_ref = analyse_plan_links.fn(sj, solved["plan"], grid_ref, r_con)
    reports = write_run_reports.fn(str(run_dir), sj, [{"iteration": 1, "solved": solved, "links": links_ref,
                                                        "changes": tight["changes"]}], grid_ref)
    for name in ("trajectory", "links", "iterations"):
        assert reports[f"{name}.parquet"] == sha256_file(run_dir / f"{name}.parquet")
    assert len(read_table(run_dir, "trajectory")) == len(plan.trajectory)
    assert read_table(run_dir, "iterations").mission_s.tolist() == [solved["mission_s"]]
    assert any(k.startswith("figures/top_view_iteration_1") for k in reports)


def test_diagnosis_body_names_the_cause(stored, tmp_path):
    scenario, _, _, _, grid_ref = stored
    one = scenario.model_copy(update={"vehicles": scenario.vehicles[:1]})  # no relay: t_delay 0 cannot be met
    tin_ref = build_tin_stage.fn(grid_ref, one.tin.max_error_m, one.tin.max_triangles)
    out = diagnose_milp.fn(one.model_dump_json(), tin_ref, None, 8.0)
    assert any(c.startswith("communication (43)-(57): feasible without it") for c in out["causes"])
