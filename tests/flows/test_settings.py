"""dtnplan's settings object and the Prefect settings it applies before Prefect is imported."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

from tasks.settings import DtnplanSettings, artifacts_root

ROOT = Path(__file__).resolve().parents[2]
SHOW = ("import flows.plan_flow, prefect.settings as s; "
        "print(s.PREFECT_HOME.value(), s.PREFECT_SERVER_EPHEMERAL_STARTUP_TIMEOUT_SECONDS.value())")


def prefect_sees(**env):
    clean = {k: v for k, v in os.environ.items() if not k.startswith(("PREFECT_", "DTNPLAN_"))}
    out = subprocess.run([sys.executable, "-c", SHOW], cwd=ROOT, env={**clean, **env}, capture_output=True, text=True,
                         timeout=120, check=True)
    return out.stdout.split()


def test_settings_come_from_dtnplan_variables(tmp_path, monkeypatch):
    monkeypatch.setenv("DTNPLAN_ARTIFACTS", str(tmp_path / "out"))
    monkeypatch.setenv("DTNPLAN_PREFECT_STARTUP_TIMEOUT_S", "45")
    assert artifacts_root() == (tmp_path / "out").resolve()
    assert DtnplanSettings().prefect_environment()["PREFECT_SERVER_EPHEMERAL_STARTUP_TIMEOUT_SECONDS"] == "45"


def test_prefect_gets_them_on_import_and_a_prefect_variable_already_set_wins(tmp_path):
    assert prefect_sees(DTNPLAN_PREFECT_HOME=str(tmp_path / "home"), DTNPLAN_PREFECT_STARTUP_TIMEOUT_S="45") == [
        str(tmp_path / "home"), "45"]
    assert prefect_sees(DTNPLAN_PREFECT_HOME=str(tmp_path / "home"), PREFECT_HOME=str(tmp_path / "mine"))[0] == \
        str(tmp_path / "mine")
    assert prefect_sees()[0] == str(ROOT / ".prefect")


def test_a_bad_value_is_named_by_the_library_and_by_the_command_in_one_line(tmp_path, monkeypatch):
    import pytest

    from tasks.settings import SettingsError, settings

    monkeypatch.setenv("DTNPLAN_PREFECT_STARTUP_TIMEOUT_S", "soon")
    with pytest.raises(SettingsError, match="DTNPLAN_PREFECT_STARTUP_TIMEOUT_S='soon': Input should be a valid integer"):
        settings()
    clean = {k: v for k, v in os.environ.items() if not k.startswith(("PREFECT_", "DTNPLAN_"))}
    exe = Path(sys.executable).parent / "dtnplan"
    out = subprocess.run([str(exe), "run", "paper-s2"], cwd=tmp_path, capture_output=True, text=True, timeout=120,
                         env={**clean, "DTNPLAN_ARTIFACTS": str(tmp_path / "out"), "DTNPLAN_PREFECT_STARTUP_TIMEOUT_S": "-3"})
    assert out.returncode == 2
    assert out.stderr.strip() == ("dtnplan run: error: environment: DTNPLAN_PREFECT_STARTUP_TIMEOUT_S='-3': "
                                  "Input should be greater than 0")
    assert not (tmp_path / "out").exists()  # refused before anything was written
