import json

import pyarrow.parquet as pq

from flows.cli import main


def test_plan_paper_s0_prints_a_checked_plan_and_writes_tables(tmp_path, monkeypatch, capsys):
    monkeypatch.setenv("DTNPLAN_ARTIFACTS", str(tmp_path / "artifacts"))
    out = tmp_path / "plan"
    assert main(["plan", "paper-s0", "--time-limit", "8", "--json", "--out", str(out)]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["checker_ok"] is True and summary["status"] in ("feasible", "optimal")
    assert summary["first_plan_s"] < 8.0 and summary["mission_s"] <= 160.0
    trajectory = pq.read_table(out / "trajectory.parquet").to_pandas()
    assert set(trajectory.vehicle) == {"uav1", "uav2"} and trajectory.step.max() == 32


def test_plan_unknown_scenario_is_a_clear_error(capsys):
    assert main(["plan", "nosuch"]) == 2
    assert "no scenario named 'nosuch'" in capsys.readouterr().err


def test_run_refuses_bad_input_before_starting_prefect(tmp_path, monkeypatch, capsys):
    assert main(["run", "paper-s0"]) == 2
    assert "no communication section" in capsys.readouterr().err
    monkeypatch.setenv("PREFECT_API_URL", "http://127.0.0.1:9/api")  # never reached: refused first
    assert main(["schedule", "paper-s0", "--cron", "0 5 * * *"]) == 2
    assert "no communication section" in capsys.readouterr().err
    assert main(["run", str(tmp_path / "missing.toml")]) == 2
    assert "missing.toml: scenario file not found" in capsys.readouterr().err


INFEASIBLE_SCENARIO = """
name = "one-uav-out-of-range"
landing_m = [3000.0, 1450.0, 250.0]
horizon_s = 160.0
dt_s = 5.0

[limits]
x_min_m = 2700.0
x_max_m = 4200.0
y_min_m = 500.0
y_max_m = 2600.0
z_min_m = 0.0
z_max_m = 550.0

[[vehicles]]
name = "uav1"
initial_position_m = [3000.0, 1350.0, 250.0]

[[base_stations]]
name = "base"
position_m = [2800.0, 1000.0, 175.0]

[[tasks]]
name = "far"
waypoints_m = [[3900.0, 2350.0, 250.0]]

[communication]
t_delay_s = 0.0
"""


def test_an_infeasible_plan_names_the_group_and_the_inputs(tmp_path, monkeypatch, capsys):
    # one UAV, a task 1.9 km from the only base (R_con 750 m) and no delay allowed: no plan can get the
    # data home, and without the communication constraints the mission is easy
    monkeypatch.setenv("DTNPLAN_ARTIFACTS", str(tmp_path / "artifacts"))
    path = tmp_path / "out-of-range.toml"
    path.write_text(INFEASIBLE_SCENARIO)
    assert main(["plan", str(path), "--time-limit", "30", "--diagnose-time", "8", "--json"]) == 1
    summary = json.loads(capsys.readouterr().out)
    assert summary["status"] == "infeasible"
    (cause, *rest) = summary["likely_causes"]
    assert cause.startswith("communication (43)-(57): feasible without it")
    assert "communication.t_delay_s = 0" in cause and "base_stations[0].position_m" in cause
