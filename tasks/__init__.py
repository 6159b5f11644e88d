"""The pipeline's stages as cached Prefect tasks (thin wrappers over terrain/, propagation/, planner/).

Importing this package puts dtnplan's Prefect settings (:mod:`tasks.settings`) into the environment
first: Prefect reads its settings when it is imported.
"""

from .settings import apply_prefect_settings

apply_prefect_settings()
