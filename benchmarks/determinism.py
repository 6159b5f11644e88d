"""Deterministic mode against the wall clock, side by side in one run: the same scenarios, the same
limit, the default strategy, once under a wall-clock limit and once counted in work
(planner.model.clock), then (``--repeat``) the deterministic solve again to check that it gives the
same plan.

    python benchmarks/determinism.py [--scenario NAME ...] [--time-limit 60] [--repeat] [--fit-only]

Per scenario: the wall-clock run's objective and wall seconds; the deterministic run's objective, its
work and wall seconds, and its ratios to the wall-clock run (objective, wall seconds over the limit);
the family's median, 90th percentile and worst of each ratio. Then the work clock's ledger summed over
the deterministic runs: per kind of work (MIP root node, MIP nodes, LPs, the build, the translation into
HiGHS, the clock's readings) the work charged, the wall seconds spent and their ratio: a rate of
planner.model.clock is calibrated where its ratio is 1 (a work second takes a wall second on this
machine). One JSON line per scenario follows. ``--fit-only`` leaves the wall-clock runs out: the
deterministic runs alone give the ledger and the fitted rates (a scenario may be a file: a generated
family's, so that the rates are fitted on scenarios nobody tuned for).
"""

from __future__ import annotations

import argparse
import json
import math
import statistics
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from milp import run  # noqa: E402

SCENARIOS = ("paper-s0", "paper-s1", "paper-s2", "three-uav", "four-uav", "two-bases", "no-fly", "mixed-fleet",
             "long-horizon")


def quantiles(values):
    v = sorted(x for x in values if x is not None)
    if not v:
        return "-"
    p90 = v[min(len(v) - 1, int(round(0.9 * (len(v) - 1))))]
    return f"median {statistics.median(v):.3f}, p90 {p90:.3f}, worst {v[-1]:.3f}"


#: per kind of work: the rates of planner.model.clock and the ledger's features they divide
RATES = {"build": [("BUILT_COMPONENTS_PER_S", "components")],
         "translate": [("TRANSLATED_NONZEROS_PER_S", "nonzeros_and_columns")],
         "model-io": [("MODEL_IO_COLUMNS_PER_S", "columns")],
         "mip-root": [("NONZERO_ROOT_CHECKS_PER_S", "scaled_nonzero_checks")],
         "mip-nodes": [("NONZERO_NODES_PER_S", "nonzero_nodes")],
         "lp": [("LP_NONZERO_ITERATIONS_PER_S", "nonzero_iterations"), ("LP_NONZEROS_SET_UP_PER_S", "nonzeros")],
         "mip-iterations": [("NONZERO_ITERATIONS_PER_S", "nonzero_iterations"),
                            ("NONZEROS_PRESOLVED_PER_S", "nonzeros")]}


def fitted_rates(rows) -> dict:
    """The rates under which each kind's work equals its wall seconds over the family: per kind, the
    scenarios' (features, wall) fitted by non-negative least squares (one rate: the ratio of the sums);
    ``QUERY_WORK_S`` the uncharged wall seconds per reading."""
    import numpy as np
    from scipy.optimize import nnls

    from planner.model import clock as clocks

    out = {}
    for kind, rates in RATES.items():
        samples = [r["ledger"][kind] for r in rows if kind in (r["ledger"] or {})]
        if not samples:
            continue
        a = np.array([[s.get(feature, 0.0) for _, feature in rates] for s in samples])
        b = np.array([s["wall_s"] for s in samples])
        if not a.any() or b.sum() <= 0:
            continue
        secs, _ = nnls(a, b)  # wall seconds per unit of each feature
        for (name, _), sec in zip(rates, secs):
            out[name] = (getattr(clocks, name), 1.0 / sec if sec > 0 else float("inf"))
    q = [r["ledger"]["queries"] for r in rows if "queries" in (r["ledger"] or {})]
    if q:
        out["QUERY_WORK_S"] = (clocks.QUERY_WORK_S, sum(s["wall_s"] for s in q) / max(sum(s["count"] for s in q), 1))
    return out


#: the HiGHS kinds' features, on the model's nonzeros and on its unfixed columns' (recorded since
#: 2026-12-24: a completion holds its positions as column bounds, which the model's nonzeros count)
SPREAD = {"mip-root": ("nonzero_checks", "free_nonzero_checks", "scaled_nonzero_checks"),
          "mip-nodes": ("nonzero_nodes", "free_nonzero_nodes"),
          "mip-iterations": ("nonzero_iterations", "free_nonzero_iterations")}


def rate_spread(rows) -> dict:
    """Per HiGHS kind and feature, the rate each solve ran at (feature per wall second, solves with at
    least 0.1 wall s of that kind) as (solves, 10th percentile, median, 90th percentile): one rate
    serves the family only where these lie close together."""
    import numpy as np

    out = {}
    for kind, features in SPREAD.items():
        for feature in features:
            rates = [e[feature] / e["wall_s"] for r in rows if (e := (r["ledger"] or {}).get(kind))
                     and e.get(feature) and e["wall_s"] >= 0.1]
            if rates:
                out[kind, feature] = (len(rates), *np.percentile(rates, [10, 50, 90]))
    return out


def print_fit(rows) -> None:
    """The ledger summed over ``rows`` (each with its ``ledger``) per kind, and the fitted rates."""
    ledger = {}
    for r in rows:
        for kind, v in (r["ledger"] or {}).items():
            acc = ledger.setdefault(kind, {})
            for key, value in v.items():
                acc[key] = acc.get(key, 0.0) + value
    print(f"\n{'work kind':16} {'work s':>9} {'wall s':>9} {'wall/work':>9} {'count':>8}")
    for kind, v in sorted(ledger.items()):
        w, t = v["work_s"], v["wall_s"]
        print(f"{kind:16} {w:9.1f} {t:9.1f} {t / w if w else float('nan'):9.3f} {int(v['count']):8d}")
    print("\nrates under which work = wall over this family (planner.model.clock: now -> fitted):")
    for name, (now, fitted) in fitted_rates(rows).items():
        print(f"  {name:28} {now:10.4g} -> {fitted:10.4g}")
    spread = rate_spread(rows)
    if spread:
        print("\nper solve, feature per wall second (10th percentile / median / 90th percentile):")
        for (kind, feature), (n, p10, p50, p90) in spread.items():
            print(f"  {kind:15} {feature:24} {n:4d} solves  {p10:10.3g} {p50:10.3g} {p90:10.3g}")


def fit_from_tables(paths) -> int:
    """The fit over the deterministic rows of family tables (their ``ledger`` column)."""
    import pandas as pd

    rows = []
    # a family.py --out folder stands for its tables
    files = [f for p in paths for f in (sorted(p.glob("*.parquet")) if p.is_dir() else [p])]
    for path in files:
        if not path.is_file():
            print(f"--ledgers {path}: no such file (a table, or the --out folder, of benchmarks/family.py)",
                  file=sys.stderr)
            return 2
        table = pd.read_parquet(path)
        if "ledger" not in table.columns:
            print(f"{path}: no ledger column (a table of benchmarks/family.py before 2026-12-24)", file=sys.stderr)
            return 2
        rows += [{"ledger": json.loads(v)} for v in table.ledger if isinstance(v, str)]
    if not rows:
        print("no deterministic rows with a ledger in " + ", ".join(map(str, files or paths)), file=sys.stderr)
        return 2
    print(f"{len(rows)} deterministic solves")
    print_fit(rows)
    return 0


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", action="append")
    parser.add_argument("--time-limit", type=float, default=60.0)
    parser.add_argument("--repeat", action="store_true", help="solve each deterministically twice")
    parser.add_argument("--fit-only", action="store_true", help="no wall-clock runs: the ledger and the fit only")
    parser.add_argument("--ledgers", type=Path, action="append",
                        help="no solves: fit the rates on the ledgers of a benchmarks/family.py table or --out folder "
                             "(repeatable)")
    args = parser.parse_args()
    if args.ledgers:
        return fit_from_tables(args.ledgers)
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for name in args.scenario or SCENARIOS:
            det, _ = run(name, "strategy", args.time_limit, 1, False, tmp, True)
            wall = dict.fromkeys(("incumbent", "gap"), None) | {"total_s": math.nan} if args.fit_only else \
                run(name, "strategy", args.time_limit, 1, False, tmp, False)[0]
            again = run(name, "strategy", args.time_limit, 1, False, tmp, True)[0] if args.repeat else None
            row = {"scenario": det["scenario"], "limit_s": args.time_limit, "wall_objective": wall["incumbent"],
                   "wall_s": wall["total_s"], "det_objective": det["incumbent"], "det_work_s": det["work_s"],
                   "det_wall_s": det["total_s"], "det_deterministic": det["deterministic"],
                   "objective_ratio": (det["incumbent"] / wall["incumbent"]
                                       if det["incumbent"] and wall["incumbent"] else None),
                   "det_limit_share": det["total_s"] / args.time_limit,
                   "wall_limit_share": None if args.fit_only else wall["total_s"] / args.time_limit,
                   "det_gap": det["gap"], "wall_gap": wall["gap"], "plan": det["plan_sha256"],
                   "repeat_same_plan": None if again is None else again["plan_sha256"] == det["plan_sha256"],
                   "ledger": det["calibration"]}
            rows.append(row)
            print(json.dumps(row), flush=True)
    f = lambda v, spec: "-" if v is None else format(v, spec)  # noqa: E731
    print(f"\n{'scenario':13} {'wall J':>9} {'wall s':>7} {'det J':>9} {'work s':>7} {'det s':>7} {'J ratio':>8} "
          f"{'det/limit':>9} {'same':>5}")
    for r in rows:
        print(f"{r['scenario']:13} {f(r['wall_objective'], '9.1f')} {r['wall_s']:7.1f} {f(r['det_objective'], '9.1f')} "
              f"{f(r['det_work_s'], '7.1f')} {r['det_wall_s']:7.1f} {f(r['objective_ratio'], '8.4f')} "
              f"{r['det_limit_share']:9.2f} {'-' if r['repeat_same_plan'] is None else str(r['repeat_same_plan']):>5}")
    print(f"\nobjective det / wall: {quantiles(r['objective_ratio'] for r in rows)}")
    print(f"deterministic wall / limit: {quantiles(r['det_limit_share'] for r in rows)}")
    print(f"wall-clock wall / limit: {quantiles(r['wall_limit_share'] for r in rows)}")
    print_fit(rows)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
