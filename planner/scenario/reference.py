"""The scenario file's reference, generated from the schema itself: every field of every table with
its unit (from its name's suffix), default and meaning (the field's docstring), so the documentation
cannot drift from what the loader accepts. The docs build (``docs/hooks.py``) puts it into the
scenario reference page."""

from __future__ import annotations

import json
import typing

from pydantic import BaseModel
from pydantic_core import PydanticUndefined

from planner.scenario.geographic import GeoLimits, GeoPoint, GeoVertex
from planner.scenario.gis_import import TasksFrom
from planner.scenario.schema import (
    BaseStation,
    Communication,
    Limits,
    NoFlyZone,
    Scenario,
    SolverOptions,
    Task,
    TerrainSource,
    TinOptions,
    Vehicle,
)
from propagation.radio import RadioParameters

#: name suffix -> unit, longest first
UNITS = (("_s_per_m", "S/m"), ("_mbps", "Mbit/s"), ("_mbit", "Mbit"), ("_mps", "m/s"), ("_mhz", "MHz"),
         ("_pct", "%"), ("_deg", "deg"), ("_db", "dB"), ("_m", "m"), ("_s", "s"))

#: (heading, the model, where it goes in a file); the top level's nested tables are listed under their own heading
TABLES = (
    ("Top level", Scenario, ""),
    ("`[[vehicles]]`", Vehicle, "vehicles"),
    ("`[[base_stations]]`", BaseStation, "base_stations"),
    ("`[[tasks]]`", Task, "tasks"),
    ("`[limits]`", Limits, "limits"),
    ("`[[no_fly_zones]]`", NoFlyZone, "no_fly_zones"),
    ("`[communication]`", Communication, "communication"),
    ("`[radio]`", RadioParameters, "radio"),
    ("`[terrain]`", TerrainSource, "terrain"),
    ("`[tin]`", TinOptions, "tin"),
    ("`[solver]`", SolverOptions, "solver"),
    ("A geographic position (`initial_position`, `position`, `waypoints`, `landing`)", GeoPoint, ""),
    ("A geographic no-fly vertex (`no_fly_zones[i].polygon`)", GeoVertex, ""),
    ("Geographic `[limits]`", GeoLimits, "limits"),
    ("`[[tasks_from]]`", TasksFrom, "tasks_from"),
)


def unit_of(name: str) -> str:
    for suffix, unit in UNITS:
        if name.endswith(suffix):
            return unit
    return ""


def default_of(info) -> str:
    if info.default is PydanticUndefined and info.default_factory is None:
        return "required"
    value = info.default_factory() if info.default_factory is not None else info.default
    if isinstance(value, BaseModel):
        return "its table's defaults"
    if value is None or value in ([], {}):
        return "none"
    return f"`{json.dumps(value)}`"


def _nested_model(annotation) -> bool:
    for arg in (annotation, *typing.get_args(annotation)):
        if isinstance(arg, type) and issubclass(arg, BaseModel):
            return True
        if any(isinstance(a, type) and issubclass(a, BaseModel) for a in typing.get_args(arg)):
            return True
    return False


def field_rows(model: type[BaseModel]) -> list[tuple[str, str, str, str]]:
    """(field, unit, default, meaning) of each field of ``model``, in the schema's order."""
    return [(name, unit_of(name), default_of(info), info.description or "")
            for name, info in model.model_fields.items()]


def reference_markdown() -> str:
    """Every table of a scenario file as Markdown: one table of fields per section."""
    out = []
    for heading, model, _ in TABLES:
        out += [f"### {heading}", "", (model.__doc__ or "").strip().split("\n\n")[0].replace("\n", " "), "",
                "| field | unit | default | meaning |", "|---|---|---|---|"]
        for name, unit, default, meaning in field_rows(model):
            if model is Scenario and _nested_model(model.model_fields[name].annotation):
                meaning += " (its fields below)"
            out.append(f"| `{name}` | {unit} | {default} | {meaning.replace('|', '/')} |")
        out.append("")
    return "\n".join(out)
