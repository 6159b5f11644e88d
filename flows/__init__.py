"""Flows: the pipeline composed of tasks, and the ``dtnplan`` command line."""
