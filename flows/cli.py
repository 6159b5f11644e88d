"""The ``dtnplan`` command line: one sub-command per module in :mod:`flows.commands`."""

from __future__ import annotations

import argparse
import sys

from terrain.errors import TerrainError

from .commands import audit, export, inspect, plan, run, scenario, schedule, tin

COMMANDS = {"run": run, "plan": plan, "scenario": scenario, "tin": tin, "inspect": inspect, "audit": audit,
            "schedule": schedule, "export": export}


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="dtnplan", description="Motion- and communication-planning of cooperating UAVs in a "
                                    "delay-tolerant network (Grøtli & Johansen).")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for name, module in COMMANDS.items():
        module.add_parser(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.handler(args) or 0)
    except (TerrainError, ValueError, OSError, KeyError) as exc:
        print(f"dtnplan {args.command}: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
