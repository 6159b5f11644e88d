"""Scenario files: the paper's three, and clear errors naming file, field and value."""

import pytest

from planner import ScenarioError, load_scenario
from planner.scenario.schema import parse_scenario

from .tiny import scenario


@pytest.mark.parametrize("name, delay_steps, comm", [("paper-s0", 0, False), ("paper-s1", 0, True),
                                                      ("paper-s2", 5, True)])
def test_paper_scenarios_load_with_tables_1_to_4(name, delay_steps, comm):
    s = load_scenario(name)
    assert s.n_steps == 32 and (s.communication is not None) == comm
    assert s.t_delay_steps == delay_steps
    assert [t.name for t in s.tasks] == ["W1", "W2", "W3", "W4"]
    assert [len(t.waypoints_m) for t in s.tasks] == [3, 3, 1, 4]
    assert s.landing_m == (3000.0, 1450.0, 250.0)
    assert [v.initial_position_m for v in s.vehicles] == [(3000.0, 1350.0, 225.0), (3000.0, 1350.0, 300.0)]
    assert s.limits.x_max_m == 4200.0 and s.limits.z_max_m == 550.0
    if comm:
        assert s.base_stations[0].position_m == (3750.0, 1450.0, 175.0)
        assert s.communication.r_con_initial_m == 750.0 and s.communication.l_max_db == 98.0


def test_a_path_works_too(tmp_path):
    src = load_scenario("paper-s1")
    path = tmp_path / "mine.yaml"
    import yaml

    path.write_text(yaml.safe_dump(src.model_dump(mode="json")))
    assert load_scenario(path) == src


def test_unknown_name_lists_the_known_ones():
    with pytest.raises(ScenarioError, match=r"no scenario named 'paper-s9'; known: .*paper-s0"):
        load_scenario("paper-s9")


@pytest.mark.parametrize("change, field, message", [
    (dict(tasks=[dict(name="A", waypoints_m=[])]), "tasks[0].waypoints_m", "at least 1 item"),
    (dict(tasks=[dict(name="A", waypoints_m=[[5000.0, 100.0, 150.0]])]), "tasks[0].waypoints_m[0]", "outside the box"),
    (dict(horizon_s=10.0, landing_m=[1900.0, 900.0, 150.0]), "horizon_s", "too short"),
    (dict(dt_s=7.0), None, "whole number of steps"),
    (dict(vehicles=[dict(name="uav1", initial_position_m=[100.0, 100.0, 150.0], v_max_mps=-3)]),
     "vehicles[0].v_max_mps", "greater than 0"),
])
def test_errors_name_field_and_value(change, field, message):
    with pytest.raises(ScenarioError, match=message) as info:
        scenario(**change)
    if field:
        assert info.value.field == field


def test_file_errors_name_the_file(tmp_path):
    import yaml

    bad = tmp_path / "bad.yaml"
    bad.write_text(yaml.safe_dump({**scenario().model_dump(mode="json"), "horizon_s": "long"}))
    with pytest.raises(ScenarioError, match=r"bad.yaml: horizon_s: .*value 'long'"):
        load_scenario(bad)
    partial = tmp_path / "partial.toml"
    partial.write_text('name = "x"\n')
    with pytest.raises(ScenarioError, match=r"partial.toml: vehicles: Field required"):
        load_scenario(partial)
    broken = tmp_path / "broken.toml"
    broken.write_text("name = [")
    with pytest.raises(ScenarioError, match=r"broken.toml: cannot be read"):
        load_scenario(broken)
    with pytest.raises(ScenarioError, match=r"missing.toml: scenario file not found"):
        load_scenario(tmp_path / "missing.toml")


def test_unknown_fields_are_refused():
    with pytest.raises(ScenarioError, match="horizon_seconds"):
        parse_scenario({**scenario().model_dump(mode="json"), "horizon_seconds": 3})


EXAMPLES = ["three-uav", "four-uav", "two-bases", "no-fly", "mixed-fleet", "long-horizon", "ridge-valley", "geo-powerline"]


@pytest.mark.parametrize("name", EXAMPLES)
def test_example_scenarios_load_over_their_own_terrain(name, tmp_path):
    # every example lies inside its DEM, every waypoint and landing clears the TIN, and every start
    # reaches that clearance within one step's climb (the terrain rows (24) hold from step 1)
    import numpy as np

    from planner.scenario.terrain_setup import scenario_dem, scenario_terrain

    s = load_scenario(name)
    grid, tin = scenario_terrain(s, *scenario_dem(s, tmp_path))
    points = [(w, 0.0) for t in s.tasks for w in t.waypoints_m] + [(s.landing_m, 0.0)]
    points += [(v.initial_position_m, v.v_max_mps * s.dt_s) for v in s.vehicles]
    for (x, y, z), climb_m in points:
        assert z + climb_m >= tin.height_at(np.array([x]), np.array([y]))[0] + s.terrain_clearance_m, (name, (x, y, z))


def test_ridge_valley_is_planned_over_the_real_sample_dem(tmp_path):
    import rasterio

    from planner.scenario.terrain_setup import scenario_dem, scenario_terrain

    s = load_scenario("ridge-valley")
    path, frame = scenario_dem(s, tmp_path)
    with rasterio.open(path) as src:  # matplotlib's Jacksboro-fault DEM as a geographic GeoTIFF
        assert src.crs.to_epsg() == 4326 and src.shape == (344, 403)
    assert (frame.lat_deg, frame.lon_deg) == (36.60, -84.25)
    grid, _ = scenario_terrain(s, path, frame)
    assert 320.0 < float(grid.z_m.min()) < 360.0 and 650.0 < float(grid.z_m.max()) < 720.0  # valleys and a ridge


def test_a_dem_file_without_an_origin_is_refused(tmp_path):
    with pytest.raises(ScenarioError, match=r"terrain: .*needs origin_lat_deg and origin_lon_deg"):
        scenario(terrain=dict(dem=str(tmp_path / "dem.tif")))
    with pytest.raises(ScenarioError, match=r"unknown sample DEM 'sample:alps'"):
        scenario(terrain=dict(dem="sample:alps"))
    with pytest.raises(ScenarioError, match=r"unknown built-in terrain 'builtin:alps'; known: builtin, builtin:v2, builtin:headland"):
        scenario(terrain=dict(dem="builtin:alps"))


def test_the_headland_terrain_by_name_in_the_scenario_or_on_the_command_line(tmp_path):
    from planner.scenario.terrain_setup import scenario_dem

    s = load_scenario("paper-s2")
    named = scenario(terrain=dict(dem="builtin:headland"))
    from_table, frame = scenario_dem(named, tmp_path)
    from_option, _ = scenario_dem(s, tmp_path, "builtin:headland")
    assert from_table == from_option and from_table.name.startswith("builtin-headland-dem-")
    assert frame.lat_deg == 63.43 and scenario_dem(s, tmp_path)[0] != from_table
    with pytest.raises(ScenarioError, match=r"--terrain: unknown built-in terrain 'builtin:alps'"):
        scenario_dem(s, tmp_path, "builtin:alps")


def test_a_dem_path_is_relative_to_the_scenario_file(tmp_path):
    import tomllib

    src = tmp_path / "s.toml"
    from planner.scenario.files import find_scenario

    text = find_scenario("paper-s0").read_text()
    src.write_text(text + '\n[terrain]\ndem = "dems/my.tif"\norigin_lat_deg = 63.4\norigin_lon_deg = 10.4\n')
    assert tomllib.loads(src.read_text())["terrain"]["dem"] == "dems/my.tif"
    assert load_scenario(src).terrain.dem == str(tmp_path / "dems" / "my.tif")


@pytest.mark.parametrize("field, value, match", [
    ("climate", 42, r"radio\.climate: .*less than or equal to 7"),
    ("f_mhz", -2400.0, r"radio\.f_mhz: .*greater than or equal to 20"),
    ("polarization", 2, r"radio\.polarization"),
    ("n0", 500.0, r"radio\.n0: .*less than or equal to 400"),
    ("time_pct", 100.0, r"radio\.time_pct: .*less than 100"),
    ("epsilon", 1.0, r"radio\.epsilon: .*greater than 1"),
    ("mdvar", 7, r"radio\.mdvar: .*0-3, plus 10 or 20"),
])
def test_radio_parameters_outside_the_itm_ranges_are_refused(field, value, match):
    with pytest.raises(ScenarioError, match=match) as err:
        scenario(radio={field: value})
    assert err.value.field == f"radio.{field}" and err.value.value == value


def test_a_binary_file_is_refused_naming_the_file(tmp_path):
    path = tmp_path / "photo.toml"
    path.write_bytes(b"\x89PNG\r\n\x1a\n\x00\x80\xff")
    with pytest.raises(ScenarioError, match=r"photo\.toml: is not a text file") as err:
        load_scenario(path)
    assert err.value.path == str(path)


def test_positions_that_cannot_clear_the_terrain_are_refused_before_a_solve():
    # flat ground at 20 m, d_TIN 100 m: a cube must reach 120 m, a start must climb there in one step
    from planner import PlannerData, build_model

    from .tiny import flat_grid, flat_tin

    tin = flat_tin(flat_grid())
    cases = [
        (dict(tasks=[dict(name="A", waypoints_m=[[1000.0, 100.0, 105.0]])]), "tasks[0].waypoints_m[0]",
         r"waypoint 0 of task 'A' \(1000.0, 100.0, 105.0\) is below the 120.0 m .*TIN height 20.0 m \+ terrain_clearance_m 100"),
        (dict(landing_m=[100.0, 100.0, 100.0]), "landing_m", r"the landing waypoint .* below the 120.0 m"),
        (dict(dt_s=1.0, horizon_s=100.0, vehicles=[dict(name="uav1", initial_position_m=[100.0, 100.0, 60.0])]),
         "vehicles[0].initial_position_m", r"the start of 'uav1', even after one step's climb of 28 m,"),
    ]
    for overrides, field, match in cases:
        with pytest.raises(ScenarioError, match=match) as err:
            build_model(PlannerData(scenario(**overrides), tin))
        assert err.value.field == field
    # at the limits themselves they are accepted: the cube's top at 120 m, the start one climb below
    build_model(PlannerData(scenario(tasks=[dict(name="A", waypoints_m=[[1000.0, 100.0, 110.0]])]), tin))
    build_model(PlannerData(scenario(dt_s=1.0, horizon_s=100.0,
                                     vehicles=[dict(name="uav1", initial_position_m=[100.0, 100.0, 92.0])]), tin))


def test_a_model_too_large_is_refused_at_once_and_a_raised_limit_lets_it_through():
    import time

    from planner import PlannerData, build_model
    from planner.model.build import estimated_binaries

    from .tiny import flat_grid, flat_tin

    tin = flat_tin(flat_grid())
    t0 = time.perf_counter()
    with pytest.raises(ScenarioError, match=r"about [\d,]+ binaries \(200,000 steps .*solver\.max_binaries 200,000") as err:
        build_model(PlannerData(scenario(horizon_s=1e6), tin))
    assert err.value.field == "horizon_s" and time.perf_counter() - t0 < 5.0
    small = PlannerData(scenario(), tin)
    built = build_model(small)
    assert estimated_binaries(small) >= built.size()["binaries"]  # an upper bound on what is built
    with pytest.raises(ScenarioError, match=r"more than solver\.max_binaries 100"):
        build_model(PlannerData(scenario(solver=dict(max_binaries=100)), tin))


BASE = [{"name": "base", "position_m": [100.0, 100.0, 20.0]}]


def test_a_path_loss_limit_below_free_space_at_any_separation_is_refused():
    from planner.scenario.schema import free_space_range_m
    from propagation.itm import free_space_loss_db

    assert float(free_space_loss_db(free_space_range_m(98.0, 2400.0), 2400.0)) == pytest.approx(98.0, abs=1e-9)
    with pytest.raises(ScenarioError, match=r"exceeded by the free-space loss alone beyond 0\.994 m at 2400 MHz") as err:
        scenario(communication={"l_max_db": 40.0}, base_stations=BASE)
    assert err.value.field == "communication.l_max_db" and err.value.value == 40.0
    assert "needs at least 97.6 dB" in str(err.value)
    scenario(communication={"l_max_db": 80.0}, base_stations=BASE)  # reaches 99 m: usable, with a short R_con


@pytest.mark.parametrize("l_max_db", [6266.0, -3.0, 0.0])
def test_an_absurd_l_max_is_refused_naming_it_not_an_overflow(l_max_db):
    # found by the fuzz test: 6266 dB overflowed the free-space reach (an OverflowError, not a named error)
    from .tiny import relay_scenario

    base = relay_scenario().model_dump()
    base["communication"]["l_max_db"] = l_max_db
    base.pop("geographic", None)
    with pytest.raises(ScenarioError, match="l_max_db"):
        parse_scenario(base)
