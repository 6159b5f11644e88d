"""Where the pipeline keeps its files, and Prefect's settings for running with no server.

Imported before Prefect: PREFECT_HOME inside the project (git-ignored ``.prefect``), analytics off,
and a start-up timeout for the temporary local server that survives a slow machine. Each is a
default: a value already in the environment (e.g. PREFECT_API_URL for a real server) wins.
"""

from __future__ import annotations

import os
from pathlib import Path

PROJECT_ROOT = Path(__file__).resolve().parents[1]

PREFECT_DEFAULTS = {
    "PREFECT_HOME": str(PROJECT_ROOT / ".prefect"),
    "PREFECT_SERVER_ANALYTICS_ENABLED": "false",
    "DO_NOT_TRACK": "1",
    "PREFECT_SERVER_EPHEMERAL_STARTUP_TIMEOUT_SECONDS": "120",
    "PREFECT_LOGGING_TO_API_BATCH_INTERVAL": "0.5",
}


def configure_prefect() -> None:
    for key, value in PREFECT_DEFAULTS.items():
        os.environ.setdefault(key, value)


def artifacts_root() -> Path:
    """Run outputs and the content-addressed store: ``$DTNPLAN_ARTIFACTS`` or ``./artifacts``."""
    return Path(os.environ.get("DTNPLAN_ARTIFACTS", "artifacts")).resolve()


configure_prefect()
