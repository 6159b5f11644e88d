"""Flows: the pipeline composed of tasks, and the ``dtnplan`` command line.

Importing this package applies dtnplan's Prefect settings (tasks.settings) before any flow module
imports Prefect.
"""

from tasks.settings import apply_prefect_settings

apply_prefect_settings()
