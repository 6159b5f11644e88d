"""The README and the documentation site: the README starts with the two set-up commands and stays
short, the scenario reference is the schema's own (every field of every table, with unit and default),
and the site builds with `mkdocs build --strict` (every page in the nav, every link resolved)."""

from __future__ import annotations

import subprocess
import sys
import typing
from pathlib import Path

from pydantic import BaseModel

from planner.scenario.reference import TABLES, field_rows, reference_markdown, unit_of
from planner.scenario.schema import Scenario

ROOT = Path(__file__).resolve().parents[1]


def test_the_readme_starts_with_the_two_set_up_commands_and_stays_short():
    lines = (ROOT / "README.md").read_text().splitlines()
    assert len(lines) <= 200
    assert lines[2] == "```bash"
    install, tests = lines[3], lines[4]
    assert install.startswith("python3 -m venv .venv && .venv/bin/pip install -e . && .venv/bin/dtnplan run")
    assert tests.endswith(".venv/bin/pip install -e '.[dev]' && .venv/bin/python -m pytest")
    ci = (ROOT / ".ci" / "run").read_text()
    assert "python3 -m venv .venv && .venv/bin/pip install --quiet -e ." in ci
    assert ".venv/bin/pip install --quiet -e '.[dev]' && .venv/bin/python -m pytest" in ci


def _models_under(model: type[BaseModel], seen: set) -> set:
    for info in model.model_fields.values():
        stack = [info.annotation]
        while stack:
            t = stack.pop()
            if isinstance(t, type) and issubclass(t, BaseModel) and t not in seen:
                seen.add(t)
                _models_under(t, seen)
            stack.extend(typing.get_args(t))
    return seen


def test_the_scenario_reference_lists_every_field_of_every_table_with_its_meaning():
    listed = {model for _, model, _ in TABLES}
    assert _models_under(Scenario, set()) <= listed, "a table of the schema is missing from the reference"
    text = reference_markdown()
    for _, model, _ in TABLES:
        for name, unit, default, meaning in field_rows(model):
            assert meaning, f"{model.__name__}.{name} has no docstring: the reference would say nothing of it"
            assert f"| `{name}` | {unit} | {default} |" in text
    assert unit_of("sigma_s_per_m") == "S/m" and unit_of("t_delay_s") == "s" and unit_of("buffer_mbit") == "Mbit"
    assert "| `v_max_mps` | m/s | `28.0` |" in text and "| `landing_m` | m | required |" in text


def test_the_documentation_site_builds_strictly(tmp_path):
    done = subprocess.run([sys.executable, "-m", "mkdocs", "build", "--strict", "--site-dir", str(tmp_path)],
                          cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    page = (tmp_path / "scenarios" / "index.html").read_text()
    assert "v_max_mps" in page and "alt_agl_m" in page and "standoff_agl_m" in page  # the generated tables
