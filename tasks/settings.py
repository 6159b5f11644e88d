"""dtnplan's settings (a pydantic settings object) and the Prefect settings they give.

:class:`DtnplanSettings` reads ``DTNPLAN_*`` environment variables: where the run outputs and the
content-addressed store live (``DTNPLAN_ARTIFACTS``, default ``./artifacts``), and Prefect's home
(``DTNPLAN_PREFECT_HOME``, default the project's git-ignored ``.prefect``), its temporary server's
start-up timeout and its log batching. Prefect reads its own settings from the environment once,
when it is imported, so :func:`apply_prefect_settings` puts them there as defaults (a ``PREFECT_*``
value already set, e.g. ``PREFECT_API_URL`` for a real server, wins); the ``tasks`` and ``flows``
packages call it when they are imported, before any of their modules imports Prefect.
"""

from __future__ import annotations

import os
from pathlib import Path

from pydantic import Field, ValidationError
from pydantic_settings import BaseSettings, SettingsConfigDict

from terrain.errors import DtnplanError

PROJECT_ROOT = Path(__file__).resolve().parents[1]
#: a flow or task run's line on the console (Prefect's default adds "Flow run 'name' - ", "Task run 'name' - ")
CONSOLE_FORMAT = "%(asctime)s | %(levelname)-7s | %(message)s"


class DtnplanSettings(BaseSettings):
    model_config = SettingsConfigDict(env_prefix="DTNPLAN_", extra="ignore")

    artifacts: Path = Field(Path("artifacts"), description="run outputs and the artefact store")
    prefect_home: Path = Field(PROJECT_ROOT / ".prefect", description="PREFECT_HOME unless already set")
    prefect_startup_timeout_s: int = Field(120, gt=0, description="the temporary Prefect server's start-up timeout")
    prefect_log_batch_interval_s: float = Field(0.5, gt=0, description="how often logs go to the Prefect API")
    lock_wait_timeout_s: float = Field(3600.0, gt=0, description="how long a run waits for a stage that a live "
                                                                  "run of the same inputs is computing")
    lock_progress_every_s: float = Field(30.0, gt=0, description="how often a waiting run says whom it waits for")

    def prefect_environment(self) -> dict[str, str]:
        """The Prefect settings, as environment variables: home, analytics off, start-up timeout, log batching,
        the console's line format."""
        return {"PREFECT_HOME": str(self.prefect_home), "PREFECT_SERVER_ANALYTICS_ENABLED": "false",
                "DO_NOT_TRACK": "1",
                "PREFECT_SERVER_EPHEMERAL_STARTUP_TIMEOUT_SECONDS": str(self.prefect_startup_timeout_s),
                "PREFECT_LOGGING_TO_API_BATCH_INTERVAL": str(self.prefect_log_batch_interval_s),
                # the console's run lines without the run's name (the Prefect UI keeps it): time, level, message
                "PREFECT_LOGGING_FORMATTERS_STANDARD_FLOW_RUN_FMT": CONSOLE_FORMAT,
                "PREFECT_LOGGING_FORMATTERS_STANDARD_TASK_RUN_FMT": CONSOLE_FORMAT}


class SettingsError(DtnplanError, ValueError):
    """A ``DTNPLAN_*`` environment variable with a value the settings cannot take."""


def settings() -> DtnplanSettings:
    """The settings as the environment gives them now (read afresh: a test may change DTNPLAN_ARTIFACTS).
    A bad value raises :class:`SettingsError` naming the variable and its value."""
    try:
        return DtnplanSettings()
    except ValidationError as exc:
        problems = []
        for error in exc.errors():
            name = f"DTNPLAN_{'_'.join(str(p) for p in error['loc']).upper()}"
            problems.append(f"{name}={os.environ.get(name)!r}: {error['msg']}")
        raise SettingsError("environment: " + "; ".join(problems)) from None


def apply_prefect_settings() -> None:
    """Put :meth:`DtnplanSettings.prefect_environment` into the environment where not already set."""
    for key, value in settings().prefect_environment().items():
        os.environ.setdefault(key, value)


def artifacts_root() -> Path:
    """Run outputs and the content-addressed store: ``$DTNPLAN_ARTIFACTS`` or ``./artifacts``."""
    return settings().artifacts.resolve()
