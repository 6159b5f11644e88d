"""The ``dtnplan`` command line: one sub-command per module in :mod:`flows.commands`."""

from __future__ import annotations

import argparse
import sys
from contextlib import nullcontext

from terrain.errors import DtnplanError

from . import SETTINGS_ERROR
from .commands import audit, export, inspect, plan, run, scenario, schedule, sweep, tin

COMMANDS = {"run": run, "plan": plan, "scenario": scenario, "tin": tin, "inspect": inspect, "audit": audit,
            "schedule": schedule, "sweep": sweep, "export": export}


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="dtnplan", description="Motion- and communication-planning of cooperating UAVs in a "
                                    "delay-tolerant network (Grøtli & Johansen).")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for name, module in COMMANDS.items():
        module.add_parser(sub)
    return parser


def _naming_the_scenario_file(args):
    """Scenario errors of a command that takes a scenario name the scenario's file (planner.scenario.schema.in_file)."""
    from planner.scenario.files import find_scenario
    from planner.scenario.schema import in_file

    name = getattr(args, "scenario", None)
    return in_file(find_scenario(name)) if isinstance(name, str) else nullcontext()


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        if SETTINGS_ERROR is not None:
            raise SETTINGS_ERROR
        with _naming_the_scenario_file(args):
            return int(args.handler(args) or 0)
    except DtnplanError as exc:  # bad input, named; any other exception is a bug and keeps its traceback
        print(f"dtnplan {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:  # the file system refused (a folder not writable, a disk full): it names the file
        print(f"dtnplan {args.command}: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
