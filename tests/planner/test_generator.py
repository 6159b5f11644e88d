"""The scenario generator (planner.scenario.generator): the same seed gives the same file, every file
passes `dtnplan scenario check`, draws stay within their family, and a family no draw can meet fails
naming the family and seed."""

from __future__ import annotations

import math
import tomllib
from dataclasses import replace

import pytest

from flows.cli import main
from planner import PlannerData, load_scenario
from planner.bounds.mission import mission_lower_bound
from planner.scenario.generator import FAMILIES, TASK_AGL_M, GenerationError, generate
from planner.scenario.terrain_setup import scenario_dem, scenario_terrain


@pytest.fixture(scope="module")
def dems(tmp_path_factory):
    return tmp_path_factory.mktemp("dem")


@pytest.mark.parametrize("terrain", ["builtin", "sample:jacksboro"])
def test_the_same_seed_gives_the_same_file_and_another_seed_another(tmp_path, dems, terrain):
    a = generate("small", 3, tmp_path / "a", dem_directory=dems, terrain=terrain)
    b = generate("small", 3, tmp_path / "b", dem_directory=dems, terrain=terrain)
    c = generate("small", 4, tmp_path / "c", dem_directory=dems, terrain=terrain)
    assert a.path.read_bytes() == b.path.read_bytes()
    assert a.path.read_bytes() != c.path.read_bytes().replace(b"small-004", b"small-003")
    assert not list((tmp_path / "a").glob(".*draft*"))  # the draft is renamed into place, nothing left over


@pytest.mark.parametrize("family,seed,terrain", [("small", 0, "builtin"), ("four", 1, "sample:jacksboro"),
                                                 ("tight", 2, None)])
def test_every_generated_file_passes_the_scenario_check_and_stays_in_its_family(tmp_path, dems, capsys, family,
                                                                               seed, terrain):
    made = generate(family, seed, tmp_path, dem_directory=dems, terrain=terrain)
    fam = FAMILIES[family]
    assert main(["scenario", "check", str(made.path)]) == 0
    assert "every check passed" in capsys.readouterr().out
    raw = tomllib.loads(made.path.read_text())
    scenario = load_scenario(made.path, dem_directory=dems)
    assert fam.vehicles[0] <= len(scenario.vehicles) <= fam.vehicles[1]
    assert fam.tasks[0] <= len(scenario.tasks) <= fam.tasks[1]
    assert all(fam.waypoints[0] <= len(t.waypoints_m) <= fam.waypoints[1] for t in scenario.tasks)
    assert fam.bases[0] <= len(scenario.base_stations) <= fam.bases[1]
    assert fam.steps[0] <= scenario.n_steps <= fam.steps[1]
    assert fam.t_delay_s[0] <= scenario.communication.t_delay_s <= fam.t_delay_s[1]
    # the horizon from the mission's lower bound: above it, within the family's slack
    _, tin = scenario_terrain(scenario, *scenario_dem(scenario, dems))
    eta = mission_lower_bound(PlannerData(scenario, tin)).eta_steps
    assert eta < scenario.n_steps <= max(fam.steps[0], math.ceil(eta * fam.horizon_slack[1]), eta + 1)
    if "waypoints" in raw["tasks"][0]:  # geographic form: heights above the ground as written
        heights = [w["alt_agl_m"] for t in raw["tasks"] for w in t["waypoints"]]
        assert all(TASK_AGL_M[0] <= h <= TASK_AGL_M[1] for h in heights)
        assert scenario.geographic["dem"]  # converted over its own DEM
    speeds = {v.v_max_mps for v in scenario.vehicles}
    assert len(speeds) == len(scenario.vehicles)  # heterogeneous: drawn per vehicle


def test_the_tight_family_has_its_horizon_right_above_the_mission_bound(tmp_path, dems):
    made = generate("tight", 5, tmp_path, dem_directory=dems, terrain="builtin")
    scenario = load_scenario(made.path, dem_directory=dems)
    _, tin = scenario_terrain(scenario, *scenario_dem(scenario, dems))
    eta = mission_lower_bound(PlannerData(scenario, tin)).eta_steps
    assert 1 <= scenario.n_steps - eta <= 3 or scenario.n_steps == FAMILIES["tight"].steps[0]


def test_a_family_no_draw_can_meet_fails_naming_family_and_seed(tmp_path, dems):
    impossible = replace(FAMILIES["small"], name="impossible", steps=(2, 3))
    with pytest.raises(GenerationError, match=r"family 'impossible', seed 7: no draw of 2 passed.*N <= 3"):
        generate(impossible, 7, tmp_path, dem_directory=dems, terrain="builtin", max_attempts=2)
    assert not list(tmp_path.iterdir())
    with pytest.raises(GenerationError, match="unknown family 'nope'"):
        generate("nope", 0, tmp_path, dem_directory=dems)


def test_the_generate_command_writes_each_seed_and_refuses_bad_seeds(tmp_path, capsys):
    assert main(["scenario", "generate", "tight", "--seeds", "0,2", "-o", str(tmp_path), "--terrain", "builtin"]) == 0
    assert sorted(p.name for p in tmp_path.glob("*.toml")) == ["tight-000.toml", "tight-002.toml"]
    assert "2 of 2 scenario(s) written" in capsys.readouterr().out
    assert main(["scenario", "generate", "tight", "--seeds", "3-x"]) == 2
    assert "--seeds '3-x'" in capsys.readouterr().err
