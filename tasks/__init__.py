"""The pipeline's stages as cached Prefect tasks (thin wrappers over terrain/, propagation/, planner/).

Importing this package applies the project's Prefect settings (:mod:`tasks.settings`) first.
"""

from . import settings  # noqa: F401  (sets PREFECT_HOME etc. before Prefect is imported)
