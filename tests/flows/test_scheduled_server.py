"""Scheduled re-planning for real: a ``prefect server start`` on 127.0.0.1 with its own PREFECT_HOME, the
deployment served by ``dtnplan schedule``, runs triggered by ``prefect deployment run`` (as a schedule
would trigger them): each completes with its run folder, manifest and Prefect artefacts; a second run
with unchanged inputs is served from the cache, and an edited scenario reruns only what it touches."""

import json
import os
import socket
import subprocess
import sys
import time
import urllib.request
from pathlib import Path

import pytest
import yaml

from .pipeline_inputs import ORIGIN, write_inputs

BIN = Path(sys.executable).parent
DEPLOYMENT = "dtnplan-plan/replan-scheduled-test"


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _wait(predicate, timeout_s: float, what: str, log: Path | None = None):
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if predicate():
            return
        time.sleep(1.0)
    tail = "" if log is None or not log.exists() else log.read_text()[-3000:]
    raise AssertionError(f"{what} not ready after {timeout_s:g} s\n{tail}")


def _stop(proc) -> None:
    proc.terminate()
    try:
        proc.wait(30)
    except subprocess.TimeoutExpired:
        proc.kill()


def _healthy(url: str) -> bool:
    try:
        with urllib.request.urlopen(f"{url}/health", timeout=2) as r:
            return r.status == 200
    except OSError:
        return False


@pytest.fixture(scope="module")
def server(tmp_path_factory):
    home = tmp_path_factory.mktemp("prefect-home")
    port = _free_port()
    env = {k: v for k, v in os.environ.items() if not k.startswith("PREFECT_")}
    env.update(PREFECT_HOME=str(home), PREFECT_SERVER_ANALYTICS_ENABLED="false", DO_NOT_TRACK="1",
               PREFECT_UI_ENABLED="false")
    log = home / "server.log"
    with open(log, "w") as out:
        proc = subprocess.Popen([str(BIN / "prefect"), "server", "start", "--host", "127.0.0.1", "--port", str(port)],
                                env=env, stdout=out, stderr=subprocess.STDOUT)
    url = f"http://127.0.0.1:{port}/api"
    try:
        _wait(lambda: _healthy(url), 240, "prefect server", log)
        yield url, {**env, "PREFECT_API_URL": url}
    finally:
        _stop(proc)


def _prefect(env, *args, timeout=120):
    return subprocess.run([str(BIN / "prefect"), *args], env=env, capture_output=True, text=True, timeout=timeout)


def _manifests(root: Path) -> list[dict]:
    found = [json.loads(p.read_text()) for p in (root / "runs").glob("*/manifest.json")]
    return sorted(found, key=lambda m: m["created"])


def _hits(m: dict) -> dict:
    out = {name: s["cache_hit"] for name, s in m["stages"].items()}
    for it in m["iterations"]:
        out.update({f"{k} [{it['iteration']}]": v for k, v in it["cache_hit"].items()})
    return out


def test_a_served_schedule_runs_on_a_real_server_and_reruns_from_the_cache(server, tmp_path):
    url, env = server
    scenario, dem = write_inputs(tmp_path)
    artifacts = tmp_path / "artifacts"
    env = {**env, "DTNPLAN_ARTIFACTS": str(artifacts)}
    log = tmp_path / "serve.log"
    with open(log, "w") as out:
        serve = subprocess.Popen([str(BIN / "dtnplan"), "schedule", str(scenario), "--cron", "0 0 1 1 *",
                                  "--name", "replan-scheduled-test", "--terrain", str(dem),
                                  "--origin", *map(str, ORIGIN), "--local-metric", "--max-iterations", "2",
                                  "--time-limit", "10"], env=env, stdout=out, stderr=subprocess.STDOUT)
    try:
        _wait(lambda: _prefect(env, "deployment", "inspect", DEPLOYMENT).returncode == 0, 120, "deployment", log)
        inspected = _prefect(env, "deployment", "inspect", DEPLOYMENT).stdout
        for recorded in (str(scenario), str(dem), "'time_limit_s': 10.0", "'local_metric': True",
                         "'max_iterations': 2", "0 0 1 1 *"):
            assert recorded in inspected, (recorded, inspected)

        def trigger():
            done = _prefect(env, "deployment", "run", DEPLOYMENT, "--watch", "--watch-timeout", "400", timeout=500)
            assert done.returncode == 0 and "Completed" in done.stdout, done.stdout + done.stderr + log.read_text()[-3000:]
            return _manifests(artifacts)[-1]

        first = trigger()
        run_dir = artifacts / "runs" / first["run_id"]
        assert first["status"] in ("converged", "iteration_limit") and (run_dir / "report.html").exists()
        assert (run_dir / "trajectory.parquet").exists() and first["scenario"] == "tiny"
        second = trigger()
        assert second["run_id"] != first["run_id"] and all(_hits(second).values()), _hits(second)
        artefacts = _prefect(env, "artifact", "ls").stdout
        assert "run-summary" in artefacts and "iteration-1" in artefacts

        data = yaml.safe_load(scenario.read_text())  # an edited scenario: the radio limit only
        data["communication"]["l_max_db"] += 1.0
        scenario.write_text(yaml.safe_dump(data))
        third = trigger()
        hits = _hits(third)
        assert hits["ingest-dem"] and hits["build-tin"], hits  # the terrain stages do not read it
        assert not hits["build-milp [1]"] and not hits["solve-milp [1]"], hits
    finally:
        _stop(serve)
