"""Arguments several ``dtnplan`` sub-commands share."""

from __future__ import annotations

from terrain.builtin import RELIEFS


def add_scenario_and_terrain(p) -> None:
    """The scenario (name or file, default paper-s2), the DEM file and its ENU origin."""
    p.add_argument("scenario", nargs="?", default="paper-s2", help="scenario name or file (default paper-s2)")
    p.add_argument("--terrain", help=f"DEM file, or a built-in terrain: {', '.join(RELIEFS)} (default: the "
                   "scenario's terrain table, else builtin)")
    p.add_argument("--origin", nargs=3, type=float, metavar=("LAT", "LON", "H"),
                   help="ENU origin of the DEM (default: the scenario's, else the built-in origin)")


def add_run_options(p) -> None:
    """The plan flow's options that ``run``, ``schedule`` and ``sweep`` share."""
    p.add_argument("--local-metric", action="store_true", help="the DEM has no CRS: its coordinates are ENU metres")
    p.add_argument("--max-iterations", type=int, default=6)
    p.add_argument("--time-limit", type=float, help="seconds per MILP solve (default: the scenario's)")
    add_deterministic(p)


def add_deterministic(p) -> None:
    """--deterministic and --wall-clock: unset, the scenario's solver.deterministic, else deterministic."""
    g = p.add_mutually_exclusive_group()
    g.add_argument("--deterministic", dest="deterministic", action="store_const", const=True, default=None,
                   help="count the time limit in work, not wall seconds (planner.model.clock), on one thread: the same "
                        "inputs give the same plan, and `dtnplan audit --resolve` reproduces it (the default, unless "
                        "the scenario's solver.deterministic is false)")
    g.add_argument("--wall-clock", dest="deterministic", action="store_const", const=False,
                   help="count the time limit in wall seconds instead: the whole limit on any machine and load, "
                        "but a re-solve need not give the same plan")


def checked_scenario(args):
    """The scenario of ``args`` after every check short of a solve (planner.scenario.checks), before Prefect is
    imported: one with no radio loop to run, or that cannot run over its terrain, is refused in seconds."""
    from planner import load_scenario
    from planner.scenario.checks import check_scenario, require_communication
    from tasks.settings import artifacts_root

    scenario = load_scenario(args.scenario)
    require_communication(scenario, args.scenario)
    check_scenario(scenario, artifacts_root() / "builtin", args.terrain, args.origin, local_metric=args.local_metric)
    return scenario
