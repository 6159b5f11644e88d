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


def test_run_refuses_bad_input_before_starting_prefect(tmp_path, capsys):
    assert main(["run", "paper-s0"]) == 2
    assert "no communication section" in capsys.readouterr().err
    assert main(["run", str(tmp_path / "missing.toml")]) == 2
    assert "missing.toml: scenario file not found" in capsys.readouterr().err
