"""``dtnplan scenario check|list``, and ``dtnplan run`` refusing a bad scenario before its flow starts."""

import json
import time

import pytest

from flows.cli import main
from planner.scenario.files import find_scenario


def four_uav_with(tmp_path, old, new):
    path = tmp_path / "four.toml"
    text = find_scenario("four-uav").read_text()
    assert old in text
    path.write_text(text.replace(old, new))
    return path


def test_check_passes_and_reports_what_it_found(tmp_path, monkeypatch, capsys):
    monkeypatch.setenv("DTNPLAN_ARTIFACTS", str(tmp_path))
    assert main(["scenario", "check", "paper-s1", "--json"]) == 0
    found = json.loads(capsys.readouterr().out)
    assert found["tin_triangles"] <= 32 and found["steps"] == 32 and 0 < found["estimated_binaries"] < found["max_binaries"]
    assert 780 < found["free_space_reach_m"] < 800  # 98 dB at 2.4 GHz
    path = four_uav_with(tmp_path, "max_triangles = 96", 'max_triangles = "auto"')
    assert main(["scenario", "check", str(path)]) == 0
    assert "every check passed" in capsys.readouterr().out


def test_check_and_run_refuse_a_tin_too_coarse_in_seconds_naming_the_field(tmp_path, monkeypatch, capsys):
    monkeypatch.setenv("DTNPLAN_ARTIFACTS", str(tmp_path))
    path = four_uav_with(tmp_path, "max_triangles = 96", "max_triangles = 32")
    # over version 2 of the built-in terrain, where the larger box needs 96 triangles (the ladder of TIN_BUDGETS)
    path.write_text(path.read_text() + '\n[terrain]\ndem = "builtin:v2"\n')
    for command in (["scenario", "check"], ["run"]):
        t0 = time.perf_counter()
        assert main([*command, str(path)]) == 2
        err = capsys.readouterr().err
        assert time.perf_counter() - t0 < 5.0
        assert "tasks[0].waypoints_m[0]" in err and "set tin.max_triangles = 96" in err and "Traceback" not in err
    assert not (tmp_path / "runs").exists()  # refused before a run folder was made


def test_list_names_every_shipped_scenario(capsys):
    assert main(["scenario", "list"]) == 0
    names = {line.split()[0] for line in capsys.readouterr().out.splitlines()}
    assert {"paper-s0", "paper-s1", "paper-s2", "three-uav", "four-uav", "ridge-valley"} <= names


def test_show_gives_every_position_in_geographic_form_that_maps_back(tmp_path, monkeypatch, capsys):
    import numpy as np

    from terrain import BUILTIN_FRAME, EnuFrame

    monkeypatch.setenv("DTNPLAN_ARTIFACTS", str(tmp_path))
    assert main(["scenario", "show", "paper-s1", "--json"]) == 0
    shown = json.loads(capsys.readouterr().out)
    rows = shown["positions"]
    assert len(rows) == 2 + 1 + (3 + 3 + 1 + 4) + 1  # vehicles, base, the waypoints of Table 1, landing
    assert rows[0]["field"].startswith("vehicles[0].initial_position_m")
    lat, lon, h = (np.array([r[k] for r in rows]) for k in ("lat_deg", "lon_deg", "height_m"))
    frame = EnuFrame(**shown["origin"])  # the frame show states (the built-in origin, N of the geoid model)
    assert (frame.lat_deg, frame.lon_deg, frame.h_m) == (BUILTIN_FRAME.lat_deg, BUILTIN_FRAME.lon_deg, BUILTIN_FRAME.h_m)
    back = np.column_stack(frame.geodetic_to_enu(lat, lon, h))
    assert np.max(np.abs(back - np.array([r["enu_m"] for r in rows]))) < 1e-3


def test_show_gives_the_ground_and_the_height_above_it_as_rasterio_reads_the_dem(tmp_path, monkeypatch, capsys):
    """geo-powerline's positions are written as heights above the ground: show gives them back, its
    ground agrees with rasterio's read of the DEM at each lat/lon (within the DEM's relief over one
    pixel: rasterio samples the pixel, show interpolates), and the datum and geoid are named."""
    import numpy as np
    import rasterio
    from pyproj import Transformer

    monkeypatch.setenv("DTNPLAN_ARTIFACTS", str(tmp_path))
    assert main(["scenario", "show", "geo-powerline", "--json"]) == 0
    shown = json.loads(capsys.readouterr().out)
    heights = shown["heights"]
    assert heights["vertical_datum"] == "mean sea level" and heights["geoid_model"].startswith("EGM2008")
    assert shown["origin"]["geoid_undulation_m"] == heights["geoid_undulation_m"] and -35 < heights["geoid_undulation_m"] < -25
    rows = {r["field"]: r for r in shown["positions"]}
    assert rows["tasks[0].waypoints_m[0] (west-line)"]["above_ground_m"] == pytest.approx(225.0, abs=0.05)
    assert rows["vehicles[1].initial_position_m (uav2)"]["above_ground_m"] == pytest.approx(285.0, abs=0.05)
    assert rows["landing_m"]["above_ground_m"] == pytest.approx(210.0, abs=0.05)
    with rasterio.open(shown["dem"]) as src:
        to_dem = Transformer.from_crs("EPSG:4326", src.crs, always_xy=True)
        band = src.read(1).astype(float)
        for r in rows.values():
            u, v = to_dem.transform(r["lon_deg"], r["lat_deg"])
            row, col = src.index(u, v)
            window = band[max(row - 1, 0):row + 2, max(col - 1, 0):col + 2]
            assert window.min() - 0.5 <= r["ground_m"] <= window.max() + 0.5, (r["field"], r["ground_m"], window)
            assert r["height_ellipsoid_m"] == pytest.approx(r["height_m"] + heights["geoid_undulation_m"])
    assert main(["scenario", "show", "geo-powerline"]) == 0
    text = capsys.readouterr().out
    assert "AGL_m" in text and "EGM2008" in text and "mean sea level" in text


def _edited_paper_s1(tmp_path, edit):
    import tomllib

    import tomli_w

    data = tomllib.loads(find_scenario("paper-s1").read_text())
    edit(data)
    path = tmp_path / "edited.toml"
    path.write_text(tomli_w.dumps(data))
    return path


def _set(*keys_and_value):
    *keys, value = keys_and_value

    def edit(data):
        node = data
        for key in keys[:-1]:
            node = node[key]
        node[keys[-1]] = value
    return edit


BAD_INPUTS = [  # the table of the inputs issue: (edit of paper-s1, the field the error must name, a phrase of it)
    (_set("vehicles", 0, "initial_position_m", [3000.0, 1350.0, 5.0]), "vehicles[0].initial_position_m", "below the ground"),
    (_set("tasks", 0, "waypoints_m", 0, [4100.0, 2150.0, 60.0]), "tasks[0].waypoints_m[0]", "terrain_clearance_m"),
    (_set("radio", "climate", 42), "radio.climate", "less than or equal to 7"),
    (_set("radio", "f_mhz", -2400.0), "radio.f_mhz", "greater than or equal to 20"),
    (_set("horizon_s", 1e6), "horizon_s", "binaries"),
    (_set("communication", "l_max_db", 40.0), "communication.l_max_db", "free-space loss"),
]


def test_show_draws_the_mission_and_the_tins_height_above_the_dem(tmp_path, monkeypatch, capsys):
    import matplotlib.image as mpimg
    import numpy as np

    from planner import load_scenario
    from planner.reporting.scenario_figure import tin_above_dem_m
    from planner.scenario.terrain_setup import scenario_dem, scenario_terrain

    monkeypatch.setenv("DTNPLAN_ARTIFACTS", str(tmp_path / "artifacts"))
    figure = tmp_path / "figures" / "mission.png"
    assert main(["scenario", "show", "paper-s1", "--json", "--figure", str(figure)]) == 0
    shown = json.loads(capsys.readouterr().out)
    assert shown["figure"] == str(figure)
    image = mpimg.imread(figure)
    assert image.shape[0] > 400 and image.shape[1] > 800 and image[..., :3].std() > 0.05  # drawn, not blank
    # what the right panel maps: the TIN over the DEM, never below it (the conservative lift, eqs. (17)-(24))
    sc = load_scenario("paper-s1")
    grid, tin = scenario_terrain(sc, *scenario_dem(sc, tmp_path / "artifacts" / "builtin"))
    above = tin_above_dem_m(grid, tin)
    assert np.nanmin(above) >= -1e-6 and np.nanmax(above) == pytest.approx(tin.max_above_m, abs=1e-6)


def test_every_bad_input_of_the_table_is_refused_by_check_and_run_naming_file_and_field(tmp_path, monkeypatch, capsys):
    monkeypatch.setenv("DTNPLAN_ARTIFACTS", str(tmp_path / "artifacts"))
    for edit, field, phrase in BAD_INPUTS:
        path = _edited_paper_s1(tmp_path, edit)
        for command in (["scenario", "check"], ["run"]):
            assert main([*command, str(path)]) == 2, field
            err = capsys.readouterr().err
            assert f"{path}: {field}" in err and phrase in err and "Traceback" not in err, err
            assert len(err.strip().splitlines()) == 1
    (tmp_path / "binary.toml").write_bytes(bytes(range(256)))
    assert main(["scenario", "check", str(tmp_path / "binary.toml")]) == 2
    assert f"{tmp_path / 'binary.toml'}: is not a text file" in capsys.readouterr().err
    assert not (tmp_path / "artifacts" / "runs").exists()  # refused before a run folder was made


def test_the_line_scale_example_is_accepted_with_a_small_terrain_model(tmp_path, monkeypatch, capsys):
    """jacksboro-line: a 12 km line in four spans (adjacent spans share their tower) over the real DEM,
    every waypoint 150 m above the ground: the check accepts it, the TIN lies within tin.max_above_m of
    the DEM along the mission, and the terrain's binaries stay at ceil(log2 T) per UAV and step."""
    import math

    monkeypatch.setenv("DTNPLAN_ARTIFACTS", str(tmp_path))
    assert main(["scenario", "check", "jacksboro-line", "--json"]) == 0
    found = json.loads(capsys.readouterr().out)
    assert found["vehicles"] == 3 and found["tasks"] == 4 and found["steps"] == 120
    assert found["tin_max_above_dem_in_focus_m"] <= 25.0 < found["tin_max_above_dem_m"]
    assert found["terrain_binaries"] <= 3 * 120 * math.ceil(math.log2(found["tin_triangles"])) <= 10_000


def test_a_flight_box_beyond_the_dem_names_the_scenario_and_limits(tmp_path, monkeypatch, capsys):
    monkeypatch.setenv("DTNPLAN_ARTIFACTS", str(tmp_path))
    path = tmp_path / "wide.toml"
    text = find_scenario("ridge-valley").read_text()
    assert "x_max_m = 2400.0" in text
    path.write_text(text.replace("x_max_m = 2400.0", "x_max_m = 40000.0", 1))  # 25 km past the DEM's east edge
    assert main(["scenario", "check", str(path)]) == 2
    err = capsys.readouterr().err
    assert str(path) in err and ": limits:" in err and "reaches beyond the DEM" in err and "Traceback" not in err
