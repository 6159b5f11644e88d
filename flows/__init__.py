"""Flows: the pipeline composed of tasks, and the ``dtnplan`` command line.

Importing this package applies dtnplan's Prefect settings (tasks.settings) before any flow module
imports Prefect. A bad ``DTNPLAN_*`` value (tasks.settings.SettingsError) is kept in
:data:`SETTINGS_ERROR` for the command line to report as one line (flows.cli); importing a flow
module raises it again (tasks/__init__).
"""

from terrain.errors import DtnplanError

SETTINGS_ERROR: DtnplanError | None = None
try:
    from tasks.settings import apply_prefect_settings  # the tasks package applies them on import

    apply_prefect_settings()
except DtnplanError as exc:
    SETTINGS_ERROR = exc
