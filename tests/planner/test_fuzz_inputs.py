"""Fuzzing the inputs (hypothesis): valid scenario files (ENU and geographic) and GIS files mutated
every way a user or a tool can break them, loaded as `dtnplan scenario check` loads them. Each either
loads (and then passes or fails its checks) or raises a DtnplanError that names what is wrong: never
another exception, never a hang.

The CI runs a few hundred examples; ``DTNPLAN_FUZZ_EXAMPLES=5000`` runs more (the benchmark mode:
``python -m pytest tests/planner/test_fuzz_inputs.py`` with it set prints nothing more, it only tries
more).
"""

from __future__ import annotations

import copy
import json
import math
import os
import shutil
import tomllib
from pathlib import Path

import pytest
import tomli_w
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from planner import load_scenario
from planner.scenario.checks import check_scenario
from terrain.errors import DtnplanError

ROOT = Path(__file__).resolve().parents[2]
EXAMPLES = int(os.environ.get("DTNPLAN_FUZZ_EXAMPLES", "0"))
#: a generous cap on one example [ms]: a load must never run on (hypothesis fails an example past it)
DEADLINE_MS = 30_000

ODD_VALUES = st.one_of(
    st.none(), st.booleans(), st.integers(-10**12, 10**12), st.sampled_from([math.nan, math.inf, -math.inf, 1e300,
                                                                             -1e300, 1e-300, 0.0, -0.0, -1.0]),
    st.floats(allow_nan=True, allow_infinity=True), st.text(max_size=12), st.lists(st.floats(-1e4, 1e4), max_size=4),
    st.dictionaries(st.text(max_size=5), st.integers(), max_size=2))


def _paths(node, prefix=()):
    """Every path (tuple of keys and indices) into a nested dict/list."""
    yield prefix
    if isinstance(node, dict):
        for k, v in node.items():
            yield from _paths(v, prefix + (k,))
    elif isinstance(node, list):
        for i, v in enumerate(node):
            yield from _paths(v, prefix + (i,))


def _mutate(data: dict, draw) -> dict:
    """One to three edits of a scenario mapping: a value replaced by an odd one, a field removed, an
    unknown field added, a latitude and longitude swapped, a list emptied."""
    out = copy.deepcopy(data)
    for _ in range(draw(st.integers(1, 3))):
        paths = [p for p in _paths(out) if p]
        if not paths:  # every field removed already
            break
        path = draw(st.sampled_from(paths))
        parent = out
        for key in path[:-1]:
            parent = parent[key]
        last = path[-1]
        action = draw(st.sampled_from(["replace", "remove", "extra", "swap", "empty"]))
        target = parent[last]
        if action == "remove":
            del parent[last]
        elif action == "extra" and isinstance(target, dict):
            target[draw(st.text(min_size=1, max_size=8))] = draw(ODD_VALUES)
        elif action == "swap" and isinstance(target, dict) and {"lat_deg", "lon_deg"} <= set(target):
            target["lat_deg"], target["lon_deg"] = target["lon_deg"], target["lat_deg"]
        elif action == "empty" and isinstance(target, (list, dict)):
            parent[last] = type(target)()
        else:
            parent[last] = draw(ODD_VALUES)
    return out


def _drop_none(node):
    if isinstance(node, dict):
        return {k: _drop_none(v) for k, v in node.items() if v is not None}
    if isinstance(node, list):
        return [_drop_none(v) for v in node if v is not None]
    return node


def _write(data: dict, path: Path) -> bool:
    """The mapping as TOML (False where TOML cannot hold it: e.g. a list of mixed tables and values)."""
    try:
        path.write_text(tomli_w.dumps(_drop_none(data)))
    except (TypeError, ValueError):
        return False
    return True


def _loads_or_names_the_problem(path: Path, dems: Path, check: bool) -> None:
    try:
        scenario = load_scenario(path, dem_directory=dems)
        if check:
            check_scenario(scenario, dems)
    except DtnplanError as exc:
        assert str(exc), "an error with no message"


@pytest.fixture(scope="module")
def workspace(tmp_path_factory):
    d = tmp_path_factory.mktemp("fuzz")
    shutil.copytree(ROOT / "scenarios" / "gis", d / "gis")
    return d


#: CI's examples are the same on every run (a gate must not turn red by the draw); the benchmark mode
#: (DTNPLAN_FUZZ_EXAMPLES) draws afresh each time, to find what the fixed ones do not
SETTINGS = dict(deadline=DEADLINE_MS, suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture,
                                                             HealthCheck.data_too_large], derandomize=not EXAMPLES)


@settings(max_examples=EXAMPLES or 150, **SETTINGS)
@given(data=st.data())
def test_mutated_enu_scenarios_load_or_raise_a_named_error(workspace, data):
    base = tomllib.loads((ROOT / "scenarios" / "paper-s0.toml").read_text())
    mutated = _mutate(base, data.draw)
    path = workspace / "enu.toml"
    if _write(mutated, path):
        _loads_or_names_the_problem(path, workspace / "dems", check=False)


@settings(max_examples=EXAMPLES or 60, **SETTINGS)
@given(data=st.data())
def test_mutated_geographic_scenarios_load_or_raise_a_named_error(workspace, data):
    base = tomllib.loads((ROOT / "scenarios" / "geo-powerline.toml").read_text())
    mutated = _mutate(base, data.draw)
    path = workspace / "geo.toml"
    if _write(mutated, path):
        _loads_or_names_the_problem(path, workspace / "dems", check=False)


@settings(max_examples=EXAMPLES or 60, **SETTINGS)
@given(cut=st.integers(0, 4000), junk=st.text(max_size=20), name=st.sampled_from(["paper-s1.toml", "geo-powerline.toml"]))
def test_broken_scenario_text_is_a_named_error(workspace, cut, junk, name):
    text = (ROOT / "scenarios" / name).read_text()
    (workspace / "broken.toml").write_text(text[:cut] + junk + text[cut:][len(junk):])
    _loads_or_names_the_problem(workspace / "broken.toml", workspace / "dems", check=False)


@settings(max_examples=EXAMPLES or 100, **SETTINGS)
@given(data=st.data(), kind=st.sampled_from(["geojson", "kml", "csv"]))
def test_mutated_gis_files_load_or_raise_a_named_error(workspace, data, kind):
    scenario = tomllib.loads((ROOT / "scenarios" / "geo-powerline.toml").read_text())
    if kind == "geojson":
        doc = json.loads((ROOT / "scenarios" / "gis" / "jacksboro-ridge-towers.geojson").read_text())
        text = json.dumps(_mutate(doc, data.draw), allow_nan=True)
        file = "towers.geojson"
    elif kind == "kml":
        text = (ROOT / "scenarios" / "gis" / "jacksboro-lines.kml").read_text()
        cut = data.draw(st.integers(0, len(text)))
        junk = data.draw(st.sampled_from(["", "<", "</coordinates>", ",,", "nan,nan", "1e400", "-84.2", "<LineString>"]))
        text = text[:cut] + junk + text[cut + data.draw(st.integers(0, 40)):]
        file = "lines.kml"
    else:
        rows = [["name", "lat", "lon"]] + [[f"t{k}", f"{36.61 + 0.001 * k:.6f}", f"{-84.235 + 0.001 * k:.6f}"]
                                           for k in range(4)]
        r, c = data.draw(st.integers(0, 4)), data.draw(st.integers(0, 2))
        rows[r][c] = data.draw(st.sampled_from(["", "36.6N", "nan", "inf", "1e999", "-91", "abc", '"', "36,6", "x"]))
        if data.draw(st.booleans()):
            rows[r] = rows[r][:data.draw(st.integers(0, 2))]
        text = "\n".join(",".join(row) for row in rows) + "\n"
        file = "towers.csv"
    (workspace / "gis" / file).write_text(text)
    scenario["tasks_from"] = [{"file": f"gis/{file}", "standoff_agl_m": 200.0, "spacing_m": 400.0}]
    path = workspace / "gis-scenario.toml"
    assert _write(scenario, path)
    _loads_or_names_the_problem(path, workspace / "dems", check=False)


@settings(max_examples=EXAMPLES // 10 or 12, **SETTINGS)
@given(data=st.data())
def test_mutated_scenarios_that_load_pass_or_fail_their_checks_by_name(workspace, data):
    # the checks over the terrain (TIN budget, clearance, horizon, size) on what loads
    base = tomllib.loads((ROOT / "scenarios" / "paper-s0.toml").read_text())
    mutated = _mutate(base, data.draw)
    path = workspace / "checked.toml"
    if _write(mutated, path):
        _loads_or_names_the_problem(path, workspace / "dems", check=True)


def test_the_mutations_reach_every_kind_of_field():
    # the fuzzing is only as good as its reach: every top-level table of the examples is a target
    base = tomllib.loads((ROOT / "scenarios" / "paper-s0.toml").read_text())
    tops = {p[0] for p in _paths(base) if p}
    assert {"vehicles", "tasks", "limits", "tin", "solver"} <= tops
