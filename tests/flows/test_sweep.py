"""What-if sweeps: members from settings (planner.scenario.variants), and ``dtnplan sweep`` on a real 2-worker Dask
LocalCluster, its table and figures read back, the shared stages computed once."""

import json
from pathlib import Path

import matplotlib.image as mpimg
import pandas as pd
import pytest

from planner import ScenarioError, load_scenario
from planner.scenario.variants import members, parse_setting

from .pipeline_inputs import ORIGIN, write_inputs


def test_settings_give_the_cross_product_of_valid_members():
    s = load_scenario("paper-s1")
    out = members(s, [parse_setting("communication.t_delay_s=0,25"), parse_setting("vehicles.*.buffer_mbit=50,100.5"),
                      parse_setting("vehicles.1.v_max_mps=24")])
    assert [p for p, _ in out] == [
        {"communication.t_delay_s": 0, "vehicles.*.buffer_mbit": 50, "vehicles.1.v_max_mps": 24},
        {"communication.t_delay_s": 0, "vehicles.*.buffer_mbit": 100.5, "vehicles.1.v_max_mps": 24},
        {"communication.t_delay_s": 25, "vehicles.*.buffer_mbit": 50, "vehicles.1.v_max_mps": 24},
        {"communication.t_delay_s": 25, "vehicles.*.buffer_mbit": 100.5, "vehicles.1.v_max_mps": 24}]
    last = out[-1][1]
    assert last.communication.t_delay_s == 25 and [v.buffer_mbit for v in last.vehicles] == [100.5, 100.5]
    assert [v.v_max_mps for v in last.vehicles] == [28.0, 24.0] and last.name == "paper-s1-m3"
    assert last.tasks == s.tasks  # everything else as it was
    (_, wide), (_, tight) = members(s, [parse_setting("safety_distance_m=[40,40,40],[60,60,60.5]")])
    assert wide.safety_distance_m == (40, 40, 40) and tight.safety_distance_m == (60, 60, 60.5)


@pytest.mark.parametrize("text, message", [
    ("communication.t_delay_s", "dotted.path=value1,value2"),
    ("vehicles.7.v_max_mps=20", "not an index of a list of 2"),
    ("communication.l_max_db=abc", "sweep member 0"),
    ("radio.climate=9", "less than or equal to 7"),
])
def test_bad_settings_are_refused_before_anything_runs(text, message):
    with pytest.raises(ScenarioError, match=message):
        members(load_scenario("paper-s1"), [parse_setting(text)])


def test_dtnplan_sweep_runs_its_members_on_a_local_dask_cluster(tmp_path, monkeypatch):
    # no capsys: Prefect's console handlers must not be bound to a capture stream that closes
    from flows.cli import main

    monkeypatch.setenv("DTNPLAN_ARTIFACTS", str(tmp_path / "artifacts"))
    scenario, dem = write_inputs(tmp_path)
    assert main(["sweep", str(scenario), "--terrain", str(dem), "--origin", *map(str, ORIGIN), "--local-metric",
                 "--set", "communication.l_max_db=94,100", "--max-iterations", "2", "--time-limit", "10",
                 "--workers", "2", "--sweep-id", "test-sweep"]) == 0
    folder = tmp_path / "artifacts" / "sweeps" / "test-sweep"
    table = pd.read_parquet(folder / "sweep.parquet")
    assert table["communication.l_max_db"].tolist() == [94.0, 100.0]
    assert set(table.status) <= {"converged", "iteration_limit"} and table.mission_s.notna().all()
    assert (table.checker_violations == 0).all() and table.violated_links.notna().all() and (table.iterations >= 1).all()
    # a looser L_max never needs more tightening than a tighter one
    assert table.iterations.iloc[1] <= table.iterations.iloc[0]
    assert mpimg.imread(folder / "figures" / "mission_vs_communication.l_max_db.png").shape[0] > 0
    assert json.loads((folder / "sweep.json").read_text())["members"] == 2
    manifests = [json.loads((Path(tmp_path / "artifacts" / "runs" / r) / "manifest.json").read_text())
                 for r in table.run_id]
    ingest_hits = sorted(m["stages"]["ingest-dem"]["cache_hit"] for m in manifests)
    assert ingest_hits == [False, True]  # the shared stage ran once, the other member hit its cache


def test_a_sweep_runs_on_an_existing_dask_scheduler_by_its_address(tmp_path, monkeypatch):
    from distributed import LocalCluster

    from flows.sweep_flow import run_sweep, shared_api

    monkeypatch.setenv("DTNPLAN_ARTIFACTS", str(tmp_path / "artifacts"))
    scenario, dem = write_inputs(tmp_path)
    with shared_api():  # an existing cluster's workers reach the Prefect API through their environment
        with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
            result = run_sweep(str(scenario), ["communication.l_max_db=94,100"], dask_address=cluster.scheduler_address,
                               terrain=str(dem), origin=ORIGIN, local_metric=True, max_iterations=1, time_limit_s=10,
                               sweep_id="by-address")
            workers = {w["name"] for w in cluster.scheduler_info["workers"].values()}
    table = pd.read_parquet(result["table"])
    assert len(workers) == 2 and table.mission_s.notna().all() and (table.checker_violations == 0).all() and table.violated_links.notna().all()
