"""Scenario files: finding them by name or path, and reading them (TOML or YAML) into a Scenario.

Positions a file gives in geographic form, and tasks it reads from GIS files, are converted into the
ENU frame first (planner.scenario.geographic); then the schema (planner.scenario.schema) validates the whole.
"""

from __future__ import annotations

import os
import tomllib
from pathlib import Path

import tomli_w
import yaml

from planner.scenario.geographic import resolve_geographic
from planner.scenario.schema import Scenario, ScenarioError, names_a_made_dem, parse_scenario
from terrain.atomic import atomic_path

SCENARIO_SUFFIXES = (".toml", ".yaml", ".yml")


def scenario_dirs() -> list[Path]:
    dirs = []
    if os.environ.get("DTNPLAN_SCENARIOS"):
        dirs.append(Path(os.environ["DTNPLAN_SCENARIOS"]))
    dirs.append(Path(__file__).resolve().parents[2] / "scenarios")
    return dirs


def known_scenarios() -> dict[str, Path]:
    """Scenario name -> file, over the scenario folders (``$DTNPLAN_SCENARIOS`` first: it shadows)."""
    out: dict[str, Path] = {}
    for d in scenario_dirs():
        for c in sorted(d.iterdir()) if d.exists() else ():
            if c.suffix in SCENARIO_SUFFIXES:
                out.setdefault(c.stem, c)
    return out


def find_scenario(name_or_path: str | Path) -> Path:
    """A scenario file by path, or by name (``paper-s2``) in the scenarios folder."""
    p = Path(name_or_path)
    if p.suffix in SCENARIO_SUFFIXES or p.exists():
        if not p.exists():
            raise ScenarioError("scenario file not found", path=p)
        return p
    for d in scenario_dirs():
        for suffix in SCENARIO_SUFFIXES:
            candidate = d / f"{name_or_path}{suffix}"
            if candidate.exists():
                return candidate
    known = sorted(known_scenarios())
    raise ScenarioError(f"no scenario named {str(name_or_path)!r}; known: {', '.join(known)}")


def load_scenario(name_or_path: str | Path, dem_directory: str | Path | None = None) -> Scenario:
    """Load and validate a scenario from a TOML or YAML file, by name or path. Geographic positions
    and GIS task files are converted over the scenario's own terrain (planner.scenario.geographic); the
    built-in DEM that needs is written into ``dem_directory`` (default: a dtnplan folder in the
    system's temporary folder)."""
    path = find_scenario(name_or_path)
    try:
        text = path.read_text(encoding="utf-8")
        data = tomllib.loads(text) if path.suffix == ".toml" else yaml.safe_load(text)
    except UnicodeDecodeError as exc:
        raise ScenarioError(f"is not a text file (byte {exc.start} is not UTF-8): a scenario is TOML or YAML text",
                            path=path) from None
    except (OSError, tomllib.TOMLDecodeError, yaml.YAMLError) as exc:
        raise ScenarioError(f"cannot be read ({exc})", path=path) from None
    if not isinstance(data, dict):
        raise ScenarioError("must hold a mapping of fields", path=path)
    dem = data.get("terrain", {}).get("dem") if isinstance(data.get("terrain"), dict) else None
    if isinstance(dem, str) and not names_a_made_dem(dem) and not Path(dem).is_absolute():
        data["terrain"]["dem"] = str((path.parent / dem).resolve())  # relative to the scenario file
    return parse_scenario(resolve_geographic(data, path, dem_directory), path)


def _without_none(value):
    if isinstance(value, dict):
        return {k: _without_none(v) for k, v in value.items() if v is not None}
    if isinstance(value, (list, tuple)):
        return [_without_none(v) for v in value]
    return value


def enu_form(scenario: Scenario) -> dict:
    """The scenario as a mapping in ENU form only: every field explicit, positions in metres of its
    frame (a geographic scenario's converted ones, full precision), no geographic record. Its
    ``terrain`` table keeps the DEM and origin, so the mapping plans exactly as the scenario does."""
    out = _without_none(scenario.model_dump(mode="json", exclude={"geographic"}))
    if scenario.geographic:  # the frame the positions were converted in, stated in full
        frame = scenario.geographic["frame"]
        out["terrain"].update(origin_lat_deg=frame["lat_deg"], origin_lon_deg=frame["lon_deg"], origin_h_m=frame["h_m"])
    return out


def write_scenario(scenario: Scenario, path: str | Path) -> Path:
    """Write :func:`enu_form` of ``scenario`` as TOML or YAML (by the suffix), atomically."""
    path = Path(path)
    if path.suffix not in SCENARIO_SUFFIXES:
        raise ScenarioError(f"a scenario file ends in one of {', '.join(SCENARIO_SUFFIXES)}", path=path)
    data = enu_form(scenario)
    text = tomli_w.dumps(data) if path.suffix == ".toml" else yaml.safe_dump(data, sort_keys=False)
    with atomic_path(path) as tmp:
        Path(tmp).write_text(text, encoding="utf-8")
    return path
