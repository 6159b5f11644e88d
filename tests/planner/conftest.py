"""Fixtures of the planner tests: the tiny scenarios' flat terrain and its TIN."""

import pytest

from .tiny import flat_grid, flat_tin


@pytest.fixture(scope="session")
def grid():
    return flat_grid()


@pytest.fixture(scope="session")
def tin(grid):
    return flat_tin(grid)
