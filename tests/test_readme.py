"""The README's scenario reference names every field of the scenario schema (it must not drift)."""

from pathlib import Path

from planner.scenario.geographic import GeoLimits, GeoPoint
from planner.scenario.gis_import import TasksFrom
from planner.scenario.schema import (
    BaseStation,
    Communication,
    Limits,
    NoFlyZone,
    Radio,
    Scenario,
    SolverOptions,
    Task,
    TerrainSource,
    TinOptions,
    Vehicle,
)

README = Path(__file__).resolve().parents[1] / "README.md"


def test_the_scenario_reference_names_every_field():
    text = README.read_text()
    reference = text[text.index("### Scenario reference"):text.index("### Tasks from GIS files") + 3000]
    models = (Scenario, Vehicle, BaseStation, Task, Limits, NoFlyZone, Communication, Radio, TerrainSource, TinOptions,
              SolverOptions, GeoPoint, GeoLimits, TasksFrom)
    missing = [f"{m.__name__}.{name}" for m in models for name in m.model_fields
               if name != "geographic" and name not in reference]
    assert not missing, f"README's scenario reference lacks {missing}"
