"""One error hierarchy: every error dtnplan reports is a DtnplanError (and a builtin), the command line
prints those, and anything else (a bug) keeps its traceback."""

import argparse

import pytest

import flows.cli as cli
from flows.errors import CommandError, RunNotFoundError
from planner import DtnplanError, ExportError, ScenarioError, SolverError, load_scenario
from planner.reporting.exports.missions import MissionOptions
from propagation.itm import ItmInputError
from propagation.links import LinkInputError
from terrain import (
    Box,
    DemCoverageError,
    DemCrsError,
    DemNodataError,
    DemReadError,
    EnuFrame,
    TerrainError,
    TerrainInputError,
    TerrainQueryError,
)
from terrain.geoid import GeoidModelError


@pytest.mark.parametrize("error, builtin", [
    (ScenarioError, ValueError), (SolverError, RuntimeError), (ExportError, ValueError),
    (TerrainInputError, ValueError), (TerrainQueryError, ValueError), (DemReadError, OSError), (DemCrsError, ValueError),
    (DemCoverageError, ValueError), (DemNodataError, ValueError), (GeoidModelError, RuntimeError),
    (ItmInputError, ValueError), (LinkInputError, ValueError), (CommandError, ValueError),
    (RunNotFoundError, FileNotFoundError)])
def test_every_error_is_a_dtnplan_error_and_a_builtin(error, builtin):
    assert issubclass(error, DtnplanError) and issubclass(error, builtin)


def test_every_terrain_error_but_the_base_is_also_a_builtin_beyond_exception():
    import terrain.errors as errors

    concrete = [c for c in vars(errors).values()
                if isinstance(c, type) and issubclass(c, TerrainError) and c is not TerrainError]
    assert len(concrete) >= 6
    builtins = (ValueError, OSError, RuntimeError, LookupError, TimeoutError)
    assert all(issubclass(c, builtins) for c in concrete), [c for c in concrete if not issubclass(c, builtins)]
    assert issubclass(TerrainError, DtnplanError) and not issubclass(TerrainError, builtins)


def test_bad_values_raise_the_hierarchy_not_bare_builtins():
    with pytest.raises(TerrainInputError, match="lat_deg"):
        EnuFrame(95.0, 10.0)
    with pytest.raises(TerrainInputError, match="empty"):
        Box(10.0, 0.0, 0.0, 10.0)
    with pytest.raises(ExportError, match="firmware"):
        MissionOptions(firmware="betaflight")
    with pytest.raises(ScenarioError, match="no scenario named"):
        load_scenario("no-such-scenario")


def _parser_with(handler):
    parser = argparse.ArgumentParser(prog="dtnplan")
    sub = parser.add_subparsers(dest="command", required=True)
    sub.add_parser("boom").set_defaults(handler=handler)
    return parser


def test_the_cli_prints_a_dtnplan_error_and_exits_2(monkeypatch, capsys):
    def handler(args):
        raise ScenarioError("bad value", path="s.toml", field="horizon_s", value=1)
    monkeypatch.setattr(cli, "build_parser", lambda: _parser_with(handler))
    assert cli.main(["boom"]) == 2
    err = capsys.readouterr().err
    assert err.strip() == "dtnplan boom: error: s.toml: horizon_s: bad value"


def test_a_bug_is_not_swallowed_as_a_one_line_error(monkeypatch):
    def handler(args):
        return {}["missing"]
    monkeypatch.setattr(cli, "build_parser", lambda: _parser_with(handler))
    with pytest.raises(KeyError):
        cli.main(["boom"])
