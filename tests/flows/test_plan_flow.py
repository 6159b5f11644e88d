"""The plan flow end to end under Prefect's test harness, on a tiny relay scenario whose L_max forces
the R_con loop to iterate: reports, caching across runs, recomputation, overlapping runs, schedules."""

import json
import os
import shutil
import signal
import subprocess
import sys
import threading
from pathlib import Path

import pytest
from prefect.testing.utilities import prefect_test_harness

from planner.reporting.tables import SCHEMAS, read_table
from tasks.store import sha256_file

from .pipeline_inputs import ORIGIN, write_inputs

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def harness():
    with prefect_test_harness(server_startup_timeout=120):
        yield


@pytest.fixture(scope="module")
def artifacts(tmp_path_factory, harness):
    root = tmp_path_factory.mktemp("artifacts")
    mp = pytest.MonkeyPatch()
    mp.setenv("DTNPLAN_ARTIFACTS", str(root))
    yield root
    mp.undo()


def run(inputs, run_id, **kw):
    from flows.plan_flow import plan_flow

    scenario, dem = inputs
    kw.setdefault("deterministic", False)  # a wall-clock run unless the test asks for the default (None)
    kw.setdefault("max_iterations", 8)
    return plan_flow(scenario=str(scenario), terrain=str(dem), origin=ORIGIN, local_metric=True, run_id=run_id, **kw)


def manifest(result):
    return json.loads((Path(result["run_dir"]) / "manifest.json").read_text())


def hits(m):
    out = {name: s["cache_hit"] for name, s in m["stages"].items()}
    for it in m["iterations"]:
        out.update({f"{k} [{it['iteration']}]": v for k, v in it["cache_hit"].items()})
    return out


@pytest.fixture(scope="module")
def first(artifacts, tmp_path_factory):
    inputs = write_inputs(tmp_path_factory.mktemp("inputs"))
    return inputs, run(inputs, "first")


def test_loop_iterates_and_reports_read_back(first):
    inputs, result = first
    assert result["status"] == "converged" and result["iterations"] >= 2
    d = Path(result["run_dir"])
    for name, columns in SCHEMAS.items():
        df = read_table(d, name)
        assert list(df.columns[: len(columns)]) == columns, name
    its = read_table(d, "iterations")
    assert its.iteration.tolist() == list(range(1, result["iterations"] + 1))
    assert (its.n_checker_violations == 0).all(), "every iteration's plan passes the checker"
    assert its.n_rcon_changes.iloc[0] > 0 and its.n_rcon_changes.iloc[-1] == 0
    links = read_table(d, "links")
    last = links[links.iteration == its.iteration.max()]
    assert not last.violated.any() and last.carries_data.any()
    assert (links[links.iteration == 1].violated).any()
    # the two counts apart: the checker's constraint violations (0) and the violated links (ITM over L_max)
    counted = links.groupby("iteration").violated.sum()
    assert its.set_index("iteration").n_violated_links.to_dict() == counted.to_dict()
    assert its.n_violated_links.iloc[0] > 0 and its.n_violated_links.iloc[-1] == 0
    assert [it["n_violated_links"] for it in manifest(result)["iterations"]] == its.n_violated_links.tolist()
    assert set(read_table(d, "trajectory").iteration) == set(its.iteration)
    assert (d / "scenario.json").exists() and (d / "terrain.tif").exists()
    assert len(list((d / "figures").glob("*.png"))) >= 6
    import matplotlib.image as mpimg

    sheet = mpimg.imread(d / "figures" / "top_views_all_iterations.png")
    assert sheet.shape[1] == round(4.6 * result["iterations"] * 110)  # one top view per iteration
    assert mpimg.imread(d / "figures" / "r_con_per_iteration.png").shape[0] > 0
    m = manifest(result)
    # the base station's coverage: a figure and a GIS layer (GeoJSON, read back by OGR), both in the reports
    import pyogrio

    assert mpimg.imread(d / "figures" / "coverage_base.png").shape[0] > 0
    assert m["reports"]["coverage/base.geojson"] == sha256_file(d / "coverage" / "base.geojson")
    assert pyogrio.read_info(d / "coverage" / "base.geojson")["features"] >= 1
    assert "kept_failing" not in m  # converged: nothing kept failing
    assert m["node_numbers"] == {"base": 1, "uav1": 2, "uav2": 3}  # stable ipn numbers for the contact plans
    for key in ("run_id", "created", "scenario_sha256", "code_version", "versions", "solver", "inputs"):
        assert key in m
    assert m["inputs"]["dem"]["sha256"] == sha256_file(inputs[1])
    import importlib.metadata

    import highspy
    assert m["versions"]["highspy"] == importlib.metadata.version("highspy")  # the installed one, not "unknown"
    assert m["versions"]["highs"].startswith(f"{highspy.Highs().versionMajor()}.")
    assert all("r_con_changes" in it and "outputs" in it for it in m["iterations"])
    # the frame as the ingest completed it: N of the geoid model at the origin, named
    from terrain.geoid import geoid_undulation_m
    # a fixed budget that clears: built once
    assert [b["max_triangles"] for b in m["tin"]["budgets_tried"]] == [m["tin"]["max_triangles"]]
    assert m["tin"]["triangles"] <= m["tin"]["max_triangles"]
    # the largest lift and the largest height above the DEM, both: above <= error + lift
    assert 0 <= m["tin"]["max_above_dem_m"] <= m["tin"]["max_error_m"] + m["tin"]["max_lift_m"] + 1e-6
    f = m["frame"]
    assert f["geoid_model"].startswith("EGM2008")
    assert m["heights"]["geoid_model"] == f["geoid_model"] and m["heights"]["vertical_datum"]
    assert f["geoid_undulation_m"] == pytest.approx(geoid_undulation_m(f["lat_deg"], f["lon_deg"]), abs=1e-6)


def test_the_geopackage_of_a_run_holds_each_bases_coverage_as_the_geojson_does(first):
    import pyogrio
    import pyogrio.raw

    from flows.commands.export import export_run

    _, result = first
    (path,) = [p for p in export_run(result["run_dir"], ["gpkg"]) if p.suffix == ".gpkg"]
    meta, _, _, values = pyogrio.raw.read(path, layer="coverage", read_geometry=False)
    got = dict(zip(meta["fields"], values))
    doc = json.loads((Path(result["run_dir"]) / "coverage" / "base.geojson").read_text())
    assert set(got["base"]) == {"base"}
    assert sorted(set(got["level"])) == sorted({f["properties"]["level"] for f in doc["features"]})
    by_level = {}
    for f in doc["features"]:
        by_level[f["properties"]["level"]] = by_level.get(f["properties"]["level"], 0.0) + f["properties"]["area_m2"]
    for level, area in zip(got["level"], got["area_m2"]):
        assert area == pytest.approx(by_level[level], rel=1e-6)
    assert pyogrio.read_info(path, layer="links")["features"] == len(read_table(result["run_dir"], "links").query(
        f"iteration == {result['iterations']}"))


def test_each_solve_stage_shows_its_progress_as_a_prefect_progress_artefact(first):
    """The solve's progress lines also go to the running task's progress artefact (tasks.stages.task_progress):
    the share of the time limit spent and the latest line."""
    from prefect.client.orchestration import get_client
    from prefect.client.schemas.filters import ArtifactFilter, ArtifactFilterType

    with get_client(sync_client=True) as client:
        found = client.read_artifacts(artifact_filter=ArtifactFilter(type=ArtifactFilterType(any_=["progress"])))
    assert found, "no progress artefact"
    for artifact in found:
        assert 0.0 <= float(artifact.data) <= 100.0
        assert " s: " in (artifact.description or ""), artifact.description


def test_the_heartbeat_reaches_the_task_progress_from_its_thread(harness):
    """A step that runs silent inside a solve stage still moves its progress artefact: the heartbeat's
    thread (planner.strategy.heartbeat) hands its lines to the task's listener."""
    import io
    import time

    from prefect import flow, task
    from prefect.client.orchestration import get_client
    from prefect.client.schemas.filters import ArtifactFilter, ArtifactFilterType

    from planner.model import progress
    from planner.strategy.budget import Budget
    from planner.strategy.heartbeat import Heartbeat
    from tasks.stages import task_progress

    @task
    def silent_step() -> int:
        budget = Budget(60.0, progress=True, every_s=0.2, out=io.StringIO())
        with budget.phase("starts"):
            budget.say("heartbeat-test: a corridor's model")  # said before anyone listens
            with progress.listening(task_progress()), Heartbeat(budget) as beat:
                time.sleep(1.0)
        return beat.beats

    @flow
    def silent() -> int:
        return silent_step()

    assert silent() >= 2
    with get_client(sync_client=True) as client:
        found = client.read_artifacts(artifact_filter=ArtifactFilter(type=ArtifactFilterType(any_=["progress"])))
    texts = [a.description or "" for a in found]
    assert any("starts; still on: heartbeat-test: a corridor's model" in t and " of 60 s: " in t for t in texts), texts


def test_report_html_opens_in_headless_chromium_with_every_figure(first):
    # the page a reviewer opens: Debian's chromium renders it and its script counts the loaded figures
    import re
    import shutil
    import subprocess

    _, result = first
    d = Path(result["run_dir"])
    page = d / "report.html"
    browser = shutil.which("chromium") or shutil.which("chromium-browser")
    assert browser, "the report's test needs Debian's chromium (apt-get install chromium; .ci/run installs it)"
    dom = subprocess.run([browser, "--headless", "--no-sandbox", "--disable-gpu", "--virtual-time-budget=10000",
                          "--dump-dom", page.as_uri()], capture_output=True, text=True, timeout=120).stdout
    figures = len(list((d / "figures").glob("*.png")))
    assert re.search(rf'data-figures-loaded="{figures}"', dom), dom[:300]
    assert 'data-figures-failed="0"' in dom
    m = manifest(result)
    assert m["reports"]["report.html"] == sha256_file(page)
    text = page.read_text()
    for it in m["iterations"]:
        assert f"<h3>Iteration {it['iteration']}</h3>" in text
    assert "uav1 -&gt; uav2" in text or "uav2 -&gt; uav1" in text  # the link that forced the first tightening
    assert "href='trajectory.parquet'" in text and "href='manifest.json'" in text
    assert "Coverage of the base stations" in text and "href='coverage/base.geojson'" in text


def test_a_loop_stopped_by_its_iteration_limit_says_which_link_kept_failing_and_where(first):
    inputs, result = first
    stopped = run(inputs, "one-iteration", max_iterations=1)
    assert stopped["status"] == "iteration_limit"
    m = manifest(stopped)
    first_changes = manifest(result)["iterations"][0]["r_con_changes"]
    pairs = {(c["node_a"], c["node_b"]) for c in first_changes}
    assert {(r["node_a"], r["node_b"]) for r in m["kept_failing"]} == pairs
    for r in m["kept_failing"]:
        mine = [c for c in first_changes if (c["node_a"], c["node_b"]) == (r["node_a"], r["node_b"])]
        assert r["iterations"] == [1] and r["steps"] == sorted({c["step"] for c in mine})
        xs = [c[f"position_{e}_m"][0] for c in mine for e in "ab" if c[f"node_{e}"] != "base"]
        assert r["region_m"]["x_m"] == [pytest.approx(min(xs), abs=0.1), pytest.approx(max(xs), abs=0.1)]
    assert "What the loop kept failing on" in (Path(stopped["run_dir"]) / "report.html").read_text()


def test_a_strategy_lever_switched_off_is_recorded_and_an_unknown_one_refused(first):
    from flows.errors import CommandError

    inputs, _ = first
    with pytest.raises(CommandError, match="bogus is not a field of planner.strategy.options.StrategyOptions"):
        run(inputs, "bogus-lever", strategy={"bogus": 1})
    result = run(inputs, "no-bound-guided", strategy={"bound_guided_start": False}, max_iterations=1)
    m = manifest(result)
    assert m["solver"]["strategy"] == {"bound_guided_start": False}
    assert m["iterations"][0]["cache_hit"]["solve-milp"] is False  # another strategy: another cache key


def test_prefects_run_state_lines_are_left_out_unless_verbose(artifacts):
    """A flow run's console holds its own lines; Prefect's 'Finished in state Completed()' and
    'Beginning flow run' only with --verbose (flows.log_filters), its warnings and errors always."""
    import logging

    from prefect import flow, get_run_logger, task

    from flows import log_filters
    from flows.pipeline import run_stage  # noqa: F401  (installs the filters, as every flow does)

    @task
    def a_stage():
        get_run_logger().warning("a stage's warning")
        return 1

    @flow
    def a_flow():
        return a_stage()

    class Lines(logging.Handler):  # Prefect's run loggers do not propagate to the root (no caplog)
        def __init__(self):
            super().__init__(logging.INFO)
            self.lines = []

        def emit(self, record):
            self.lines.append(record.getMessage())

    lines = Lines()
    loggers = [logging.getLogger(name) for name in log_filters.RUN_LOGGERS]
    for logger in loggers:
        logger.addHandler(lines)
    try:
        a_flow()
        quiet = list(lines.lines)
        lines.lines.clear()
        log_filters.show_state_lines(True)
        a_flow()
    finally:
        log_filters.show_state_lines(False)
        for logger in loggers:
            logger.removeHandler(lines)
    assert "a stage's warning" in quiet
    assert not any(line.startswith(("Finished in state", "Beginning flow run")) for line in quiet), quiet
    assert any(line.startswith("Finished in state Completed()") for line in lines.lines), lines.lines


def test_the_console_of_a_run_as_a_user_reads_it(tmp_path):
    """`dtnplan run` in a process of its own, as a user starts it: one line per stage (cached or the
    seconds it took), the solver's progress with the time left, no Prefect state lines and no run-name
    prefixes, and the outcome in words at the end (status, checker, links)."""
    (tmp_path / "inputs").mkdir()
    scenario, dem = write_inputs(tmp_path / "inputs")
    env = {**os.environ, "DTNPLAN_ARTIFACTS": str(tmp_path / "artifacts"), "DTNPLAN_PREFECT_HOME": str(tmp_path / "prefect")}
    for key in ("PREFECT_API_URL", "PREFECT_HOME", "DTNPLAN_VERBOSE"):
        env.pop(key, None)
    out = subprocess.run([sys.executable, "-c", "import sys; from flows.cli import main; sys.exit(main(sys.argv[1:]))",
                          "run", str(scenario), "--terrain", str(dem), "--origin", *map(str, ORIGIN), "--local-metric",
                          "--time-limit", "20", "--max-iterations", "4", "--run-id", "console"],
                         cwd=ROOT, capture_output=True, text=True, env=env, timeout=600)
    text = out.stdout + out.stderr
    assert out.returncode == 0, text
    lines = text.splitlines()
    for stage in ("ingest-dem", "build-tin", "coverage-maps", "build-milp [iteration 1]", "solve-milp [iteration 1]",
                  "analyse-links [iteration 1]", "tighten-rcon [iteration 1]"):
        assert any(f"stage {stage}: " in line and (line.endswith(" s") or line.endswith("cached")) for line in lines), stage
    assert any("incumbent" in line and line.endswith("s left") for line in lines), "no progress line with the time left"
    assert not any(state in text for state in ("Finished in state", "Beginning flow run", "Created task run"))
    assert "Flow run '" not in text and "Task run '" not in text
    assert not any(line.startswith(("INFO:", "WARNING:")) for line in lines), "Python's default log format"
    assert any(line.endswith("stage ingest-dem: " + line.rsplit(": ", 1)[-1]) and " | INFO    | " in line for line in lines)
    assert "outcome: converged: every data-carrying link of the final plan is within L_max" in text
    assert "checker: every constraint of the model holds" in text
    assert "links: every data-carrying link within L_max by ITM over the terrain" in text


def test_when_the_new_link_shadows_leave_no_plan_the_loop_tightens_r_con_instead(artifacts, tmp_path):
    """One UAV, a task in the lee of a ridge (the base's radio shadow, tests/planner/test_shadows.py) and
    no delay: the first plan sends from the shadow, and with the shadow in the model no plan is left.
    The loop then tightens that iteration's links by the R_con rule instead, without the new shadow,
    and solves again (here it ends with a proof that no plan exists: nothing can carry the data home)."""
    import numpy as np
    import yaml

    from terrain.geotiff import write_geotiff
    from tests.conftest import north_up

    from ..planner.test_shadows import ridge_relay_scenario
    from ..planner.tiny import ridge_height_m

    data = ridge_relay_scenario().model_dump(mode="json")
    data["vehicles"] = data["vehicles"][:1]
    data["solver"] = {"time_limit_s": 20.0, "mip_gap": 0.05, "threads": 1, "seed": 0}
    scenario = tmp_path / "lee.yaml"
    scenario.write_text(yaml.safe_dump(data))
    xs = np.arange(-100.0 + 12.5, 2100.0, 25.0)  # cell centres; 25 m cells over x -100..2100, y -100..1100
    dem = tmp_path / "ridge.tif"
    write_geotiff(dem, np.tile(ridge_height_m(xs), (48, 1)).astype(np.float32), north_up(-100.0, 1100.0, 25.0, 25.0),
                  None)
    from flows.plan_flow import plan_flow

    result = plan_flow(scenario=str(scenario), terrain=str(dem), origin=ORIGIN, local_metric=True, run_id="lee",
                       max_iterations=4, deterministic=False, diagnose_s=2.0)
    its = manifest(result)["iterations"]
    assert its[0]["n_shadow_links"] > 0 and its[0]["inputs"]["shadows"] is None  # the first plan: in the shadow
    assert its[1]["inputs"]["shadows"] is not None and "plan" not in its[1]["outputs"]  # with it: no plan
    assert "R_con rule instead" in its[1]["fallback"] and its[1]["n_rcon_changes"] > 0
    assert all(c["fallback"] for c in its[1]["r_con_changes"])
    assert its[2]["inputs"]["shadows"] is None  # solved again without the new shadow, R_con tightened
    assert its[2]["inputs"]["r_con"]["sha256"] != its[1]["inputs"]["r_con"]["sha256"]
    assert result["status"] == "infeasible" and result["iterations"] >= 3  # nothing carries the data home


def test_second_run_executes_no_task(first):
    inputs, result = first
    again = run(inputs, "second")
    assert all(hits(manifest(again)).values()), hits(manifest(again))
    for name in SCHEMAS:
        assert sha256_file(Path(again["run_dir"]) / f"{name}.parquet") == sha256_file(Path(result["run_dir"]) / f"{name}.parquet")


def test_changing_one_parameter_reruns_only_downstream(first, tmp_path):
    _, dem = first[0]
    scenario, _ = write_inputs(tmp_path, max_triangles=6)
    changed = hits(manifest(run((scenario, dem), "changed-tin")))
    assert changed["ingest-dem"] is True
    assert changed["build-tin"] is False and changed["solve-milp [1]"] is False


def test_a_deleted_artifact_is_recomputed(first):
    inputs, result = first
    tin = Path(manifest(result)["stages"]["build-tin"]["output"]["path"])
    tin.unlink()
    again = run(inputs, "after-delete")
    h = hits(manifest(again))
    assert h["build-tin"] is False and tin.exists()
    assert h["ingest-dem"] is True


def test_overlapping_runs_compute_each_artifact_once(first, tmp_path):
    _, dem = first[0]
    scenario, _ = write_inputs(tmp_path, l_max_db=95.0)
    results = {}
    threads = [threading.Thread(target=lambda k=k: results.__setitem__(k, run((scenario, dem), f"overlap-{k}")))
               for k in (1, 2)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    a, b = (manifest(results[k]) for k in (1, 2))
    ha, hb = hits(a), hits(b)
    for key in set(ha) & set(hb):
        if key.startswith(("ingest", "build-tin")):
            continue  # shared with the first run: both hit
        assert ha[key] != hb[key], f"{key}: computed once, read from the cache once"
    for name in SCHEMAS:
        if name != "iterations":
            assert sha256_file(Path(results[1]["run_dir"]) / f"{name}.parquet") == \
                sha256_file(Path(results[2]["run_dir"]) / f"{name}.parquet")


def test_an_infeasible_run_records_its_diagnosis(artifacts, tmp_path):
    # one UAV and a task beyond R_con of the base with no delay allowed: no relay, no ferry
    result = run(write_inputs(tmp_path, vehicles=1), "infeasible")
    m = manifest(result)
    assert result["status"] == m["status"] == "infeasible"
    assert m["diagnosis"]["iteration"] == 1 and m["diagnosis"]["within_time_limit"]  # found by the solve itself
    causes = m["diagnosis"]["causes"]
    assert causes[0].startswith("infeasible, proved by HiGHS")
    assert any(c.startswith("relax first: communication (43)-(57)") and "communication.t_delay_s = 0" in c
               for c in causes)
    assert "Why iteration 1 has no plan" in (Path(result["run_dir"]) / "report.html").read_text()
    finding = m["diagnosis"]["finding"]
    assert finding["relax_first"] == "communication" and finding["tried"][0]["outcome"] == "plan"
    assert m["iterations"][0]["finding"] == finding


def audit(artifacts, *args):
    """``dtnplan audit`` as a user runs it: its exit status and output."""
    exe = shutil.which("dtnplan", path=f"{sys.prefix}/bin") or shutil.which("dtnplan")
    out = subprocess.run([exe, "audit", *args], cwd=ROOT, capture_output=True, text=True,
                         env={**os.environ, "DTNPLAN_ARTIFACTS": str(artifacts)}, timeout=600)
    return out.returncode, out.stdout + out.stderr


@pytest.fixture(scope="module")
def deterministic(artifacts, tmp_path_factory):
    inputs = write_inputs(tmp_path_factory.mktemp("inputs-deterministic"), l_max_db=94.5)
    return run(inputs, "deterministic", deterministic=None)  # the default: neither --deterministic nor --wall-clock


def test_audit_resolve_reproduces_a_default_run_byte_for_byte(artifacts, deterministic):
    m = manifest(deterministic)
    assert m["solver"]["deterministic"] is True and len(m["iterations"]) >= 2
    assert all(it["deterministic"] for it in m["iterations"])
    assert m["iterations"][-1]["started_from"] != "afresh"  # the resume of the previous plan is reproduced too
    for k in range(1, len(m["iterations"]) + 1):  # every iteration of the default run
        code, text = audit(artifacts, "deterministic", "--resolve", "--iteration", str(k))
        assert code == 0, text
        assert "reproduces the recorded plan byte for byte" in text and "every recorded output reproduces" in text


def test_audit_resolve_finds_a_plan_that_is_not_the_recorded_one(artifacts, deterministic):
    folder = Path(deterministic["run_dir"]).parent / "deterministic-edited"
    shutil.copytree(deterministic["run_dir"], folder)
    m = json.loads((folder / "manifest.json").read_text())
    m["iterations"][-1]["outputs"]["plan"]["sha256"] = "0" * 64  # as if another plan had been recorded
    (folder / "manifest.json").write_text(json.dumps(m))
    code, text = audit(artifacts, str(folder), "--resolve")
    assert code == 1 and "does NOT reproduce the recorded plan" in text and "MISMATCH" in text


def test_audit_resolve_of_a_wall_clock_run_says_why_it_may_differ(artifacts, first):
    code, text = audit(artifacts, "first", "--resolve", "--iteration", "1")
    assert code == 0, text
    assert "solved under a wall-clock time limit" in text


def test_schedule_builds_a_cron_deployment():
    from flows.commands.schedule import build_deployment

    deployment = build_deployment("paper-s2", "0 5 * * *", time_limit_s=30, max_iterations=3)
    assert deployment.name == "replan-paper-s2"
    assert deployment.parameters == {"scenario": "paper-s2", "terrain": None, "origin": None, "local_metric": False,
                                     "max_iterations": 3, "time_limit_s": 30.0, "deterministic": None}
    assert deployment.schedules[0].schedule.cron == "0 5 * * *"


def test_a_run_killed_holding_a_stage_lock_blocks_no_later_run(artifacts, monkeypatch):
    """The stale-lock hang: a run SIGKILLed while its stage held the lock; the next run must not wait for it."""
    from prefect import flow, task

    from flows.pipeline import run_stage
    from tasks.caching import content_key
    from tasks.locks import StageLockTimeout

    from .test_locks import hold_in_child

    @task(name="lock-probe", persist_result=True)
    def probe(x: int) -> int:
        return 2 * x

    @flow(name="lock-probe-flow")
    def probe_flow():
        return run_stage(probe, "lock-probe", x=21)

    child = hold_in_child(artifacts / "locks", content_key("lock-probe", {"x": 21}))
    try:  # while the holder lives, the stage waits for it, then says whom it waited for
        monkeypatch.setenv("DTNPLAN_LOCK_WAIT_TIMEOUT_S", "2")
        with pytest.raises(StageLockTimeout, match=f"pid {child.pid}"):
            probe_flow()
    finally:
        os.kill(child.pid, signal.SIGKILL)
        child.wait()
    monkeypatch.delenv("DTNPLAN_LOCK_WAIT_TIMEOUT_S")
    done = {}
    worker = threading.Thread(target=lambda: done.setdefault("result", probe_flow()), daemon=True)
    worker.start()
    worker.join(120)
    assert done.get("result") == (42, False), "the run after the killed one hung on its lock"
    assert probe_flow() == (42, True)  # committed this time: the next run reads it from the cache
    assert not list((artifacts / "locks").glob("*.lock"))


def test_a_stored_artefact_whose_bytes_changed_is_recomputed_not_used(artifacts):
    """A cached stage whose stored file was altered (a disk error, a hand edit): its sha256 no longer
    matches, so the stage runs again and stores the right bytes; the altered ones are never returned."""
    from prefect import flow, task

    from flows.pipeline import run_stage
    from tasks.store import store_bytes

    calls = []

    @task(name="store-probe", persist_result=True)
    def probe(text: str):
        calls.append(text)
        return store_bytes(text.encode() * 100, ".txt", "probe")

    @flow(name="store-probe-flow")
    def probe_flow():
        return run_stage(probe, "store-probe", text="the right bytes")

    first, hit = probe_flow()
    assert not hit and len(calls) == 1
    again, hit = probe_flow()
    assert hit and len(calls) == 1 and again.path == first.path  # read from the cache
    path = Path(first.path)
    path.chmod(0o644)
    path.write_bytes(b"the wrong bytes" * 100)
    assert not first.verify()
    fixed, hit = probe_flow()
    assert not hit and len(calls) == 2, "the altered artefact was used"
    assert fixed.verify() and Path(fixed.path).read_bytes() == b"the right bytes" * 100


def test_a_full_disk_is_a_named_error_that_leaves_nothing_partial_and_the_next_run_resumes(first, tmp_path, monkeypatch):
    """A run whose writes the file system refuses (the kernel's file-size limit, EFBIG, as a full disk's
    ENOSPC): one named error, no scratch file, no unreadable cache record, no run folder without a
    manifest; with room again, the next run completes from the stages that had finished."""
    from terrain.errors import DiskFullError

    from ..terrain.test_atomic import file_size_limit

    inputs, done = first
    store = Path(manifest(done)["iterations"][0]["outputs"]["mps"]["path"]).parent.parent
    sizes = {p.suffix: max(p.stat().st_size, 0) for p in sorted(store.rglob("*.*"), key=lambda p: p.stat().st_size)}
    before = max(size for suffix, size in sizes.items() if suffix in (".tif", ".npz"))  # grid, TIN, coverage maps
    assert before < sizes[".mps"], sizes
    limit = (before + sizes[".mps"]) // 2  # the model's file is refused; what the stages before it write is not
    artifacts = tmp_path / "artifacts"
    monkeypatch.setenv("DTNPLAN_ARTIFACTS", str(artifacts))
    with file_size_limit(limit), pytest.raises(DiskFullError, match=r"\.mps: could not be written"):
        run(inputs, "full-disk")
    assert not list(artifacts.rglob(".incoming-*")), "a partial artefact was left in the store"
    assert not (artifacts / "runs" / "full-disk").exists(), "a run folder without a manifest was left"
    from tasks.caching import sweep_partial_records
    assert sweep_partial_records(min_age_s=0.0) == 0, "an unreadable cache record was left"
    again = run(inputs, "after-full-disk")
    assert again["status"] == done["status"]
    h = hits(manifest(again))
    assert h["ingest-dem"] and h["build-tin"] and h["coverage-maps"], h


def test_a_model_too_large_to_build_is_solved_in_corridors_with_no_mps_and_audits(artifacts, tmp_path):
    """planner.strategy.corridor as the flow runs it (the share 0 makes any model too large): the
    build stage writes no MPS file, every iteration's plan passes the checker, and audit --resolve
    reproduces the deterministic plan."""
    inputs = write_inputs(tmp_path)
    result = run(inputs, "in-corridors", strategy={"corridor_build_share": 0.0}, max_iterations=2, deterministic=None)
    m = manifest(result)
    assert m["iterations"], m
    for it in m["iterations"]:
        assert it["outputs"]["mps"] is None
        assert it["started_from"] == "afresh, in corridors"
        assert it["n_checker_violations"] == 0
    code, text = audit(artifacts, "in-corridors", "--resolve", "--iteration", "1")
    assert code == 0, text
    assert "reproduces the recorded plan byte for byte" in text
