"""The R_con loop's stop rules and the run manifest, called directly (no flow)."""

from __future__ import annotations

import json

from planner.loop.stopping import STATUSES, loop_status, no_plan_status
from planner.reporting.manifest import RunManifest, iteration_markdown, versions


def change(a, b, step, exhausted=False):
    return {"node_a": a, "node_b": b, "step": step, "old_m": 750.0, "new_m": 600.0, "exhausted": exhausted}


def test_no_violated_link_converges():
    assert loop_status([[change("uav1", "base", 3)], []]).status == "converged"


def test_a_radius_that_cannot_shrink_stops_the_loop():
    decision = loop_status([[change("uav1", "base", 3), change("uav2", "base", 4, exhausted=True)]])
    assert decision.stop and decision.status == "r_con_exhausted"


def test_a_violation_fixed_and_back_is_an_oscillation_with_its_link():
    history = [[change("uav1", "base", 3)], [change("uav2", "base", 7)], [change("uav1", "base", 3)]]
    decision = loop_status(history)
    assert decision.status == "oscillating"
    assert decision.oscillation == [{"node_a": "uav1", "node_b": "base", "step": 3, "tightened_in": 1, "fixed_in": 2,
                                     "back_in": 3}]


def test_new_violations_go_on():
    decision = loop_status([[change("uav1", "base", 3)], [change("uav1", "base", 3), change("uav2", "base", 5)]])
    assert not decision.stop and decision.status is None  # violated twice in a row: not fixed in between


def test_no_plan_statuses():
    assert no_plan_status("infeasible") == "infeasible"
    assert no_plan_status("no_plan") == no_plan_status("error") == "no_plan"
    assert {"converged", "oscillating", "infeasible", "no_plan"} <= set(STATUSES)


def test_manifest_writes_what_readers_read_and_leaves_out_what_is_unset(tmp_path):
    m = RunManifest(run_id="r1", created="2026-12-17T00:00:00+00:00", scenario="tiny", scenario_sha256="0" * 64,
                    inputs={"dem": {"path": "x.tif"}}, code_version="abc", versions=versions(),
                    solver={"time_limit_s": 5.0, "deterministic": True}, parameters={"max_iterations": 2},
                    node_numbers={"base": 1})
    m.record_stage("ingest-dem", False, {"path": "g.tif", "sha256": "1" * 64, "kind": "terrain-grid"})
    m.iterations.append({"iteration": 1, "status": "optimal", "objective": 10.0, "gap": 0.02, "cache_hit": {},
                         "r_con_changes": [change("uav1", "base", 3)], "solve_s": 1.0})
    m.status = "converged"
    data = json.loads(m.write(tmp_path).read_text())
    assert data["stages"]["ingest-dem"]["cache_hit"] is False and data["status"] == "converged"
    assert "diagnosis" not in data and "oscillation" not in data
    assert data["versions"]["highs"].split(" ")[0].count(".") == 2 and data["versions"]["highspy"] != "not installed"
    assert "| 1 | optimal | 10.0 | 2.0 % |" in m.summary_markdown()
    assert "- step 3 uav1-base: 750 -> 600 m" in iteration_markdown("tiny", m.iterations[0])
