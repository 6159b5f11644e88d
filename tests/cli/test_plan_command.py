import json

import pyarrow.parquet as pq
import pytest

from flows.cli import main


def test_plan_paper_s0_prints_a_checked_plan_and_makes_a_run_in_the_folder_given(tmp_path, monkeypatch, capsys):
    # paper-s0 has no radios: a plan without links, a run all the same; export "all" leaves out the contact plans
    monkeypatch.setenv("DTNPLAN_ARTIFACTS", str(tmp_path / "artifacts"))
    out = tmp_path / "plan"
    assert main(["plan", "paper-s0", "--time-limit", "8", "--json", "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    summary = json.loads(printed)  # one JSON line and nothing else
    assert summary["checker_ok"] is True and summary["status"] in ("feasible", "optimal")
    assert summary["first_plan_s"] < 8.0 and summary["mission_s"] <= 160.0
    assert summary["run_dir"] == str(out) and summary["n_violated_links"] is None
    trajectory = pq.read_table(out / "trajectory.parquet").to_pandas()
    assert set(trajectory.vehicle) == {"uav1", "uav2"} and trajectory.step.max() == 32
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["status"] == "planned" and manifest["parameters"]["radio_loop"] is False
    assert manifest["iterations"][0]["mission_s"] == summary["mission_s"]
    assert main(["export", str(out), "--format", "all"]) == 0
    written = {p.name for p in (out / "exports").iterdir()}
    assert {"uav1.plan", "uav2.waypoints", "plan.kml", "plan.geojson", "export.json"} <= written
    assert not any(name.startswith("contacts") for name in written)
    assert main(["export", str(out), "--format", "ion"]) == 2  # asked for by name: refused, and why
    assert "no communication" in capsys.readouterr().err
    assert main(["audit", str(out), "--resolve"]) == 0
    assert "reproduces the recorded plan byte for byte" in capsys.readouterr().out
    before = (out / "manifest.json").read_bytes()  # a finished run is never planned over
    assert main(["plan", "paper-s0", "--time-limit", "8", "--json", "--out", str(out)]) == 2
    assert "already holds a run" in capsys.readouterr().err and (out / "manifest.json").read_bytes() == before


def test_plan_makes_a_run_that_inspect_export_and_audit_find_as_latest(tmp_path, monkeypatch, capsys):
    # paper-s2 has a base station: the plan's links are analysed by ITM (no R_con tightening: one solve)
    monkeypatch.setenv("DTNPLAN_ARTIFACTS", str(tmp_path / "artifacts"))
    assert main(["export", "latest", "--format", "kml"]) == 2
    assert "no run under" in capsys.readouterr().err
    assert main(["plan", "paper-s2", "--time-limit", "10", "--run-id", "first-plan"]) == 0
    printed = capsys.readouterr().out
    assert "checker: every constraint of the model holds" in printed and "run first-plan:" in printed
    assert "data-carrying link(s) over L_max by ITM" in printed
    run_dir = tmp_path / "artifacts" / "runs" / "first-plan"
    links = pq.read_table(run_dir / "links.parquet").to_pandas()
    assert "base" in set(links.rx) and links.loss_db.notna().all() and links.carries_data.any()
    assert main(["inspect", "latest"]) == 0
    assert "run first-plan (paper-s2)" in capsys.readouterr().out
    assert main(["export", "latest", "--format", "ion", "--format", "qgc"]) == 0
    exported = {p.name for p in (run_dir / "exports").iterdir()}
    assert {"contacts.ionrc", "contacts-used.ionrc", "uav1.plan", "uav2.plan"} <= exported
    assert main(["audit", "latest"]) == 0  # the links re-analysed from the recorded inputs: the same hash
    assert "analyse-links" in capsys.readouterr().out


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
    (proof, cause, *rest) = summary["likely_causes"]
    assert proof.startswith("infeasible, proved by")
    assert cause.startswith("relax first: communication (43)-(57) (a plan exists without it)")
    assert "communication.t_delay_s = 0" in cause and "base_stations[0].position_m" in cause


@pytest.mark.parametrize("value", ["0", "-2", "two"])
def test_a_bad_worker_count_is_refused_naming_the_option(value, capsys):
    with pytest.raises(SystemExit) as exit_:
        main(["plan", "paper-s0", "--workers", value])
    assert exit_.value.code == 2
    assert f"--workers '{value}': give a whole number of worker processes, at least 1" in capsys.readouterr().err
