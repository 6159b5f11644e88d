"""The solve strategy over a generated family of scenarios (planner.scenario.generator), not over the
examples: how good are its plans on scenarios nobody tuned for?

    python benchmarks/family.py [--family small] [--seeds 30] [--first-seed 0] [--time-limit 120]
                                [--load] [--deterministic] [--quiet] [--out artifacts/benchmarks/family]

Each seed is generated afresh (the same seed gives the same file; it passed every check of
``dtnplan scenario check``), then solved once by the default strategy on one thread (benchmarks/milp.py's
``run``: build, bound, starts, probes, final solve, the plan checked by the independent checker). With
``--load`` a second CPU-bound process runs beside every solve (the machine has 2 cores: one busy loop
on the other keeps the solve's core contended by the OS's own work only; ``--load 2`` starts two, so the
solve shares its core). ``--deterministic`` counts work, not wall seconds (planner.model.clock).

Per scenario: terrain, UAVs, tasks, N, estimated binaries, status, the seconds to the first checked plan,
mission, objective, bound, gap, which phase found the final plan (start, smoothing, probes, final), the
checker's verdict and the wall seconds (the time limit's promise). The summary: median, 90th percentile
and worst gap (a seed without a plan counts as an infinite gap), the share with a plan, proven
infeasible, undecided (no plan, not proven), and the largest overrun of the time limit; for a seed
without a plan, the model or relaxation that proved it infeasible and the constraint group to relax
first (planner.strategy.no_plan). Written to
OUT/<family>[-load|-deterministic].parquet (one row per seed) and a figure of gap against size.
"""

from __future__ import annotations

import argparse
import json
import math
import subprocess
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import matplotlib  # noqa: E402

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
from milp import run as solve_one  # noqa: E402

from planner.scenario.generator import FAMILIES, GenerationError, generate  # noqa: E402
from terrain.atomic import atomic_path  # noqa: E402

COLUMNS = ("seed", "scenario", "terrain", "vehicles", "tasks", "n_steps", "estimated_binaries", "attempts", "status",
           "first_feasible_s", "mission_s", "incumbent", "bound", "gap", "found_by", "checker_ok", "total_s",
           "overrun_s", "work_s", "load", "deterministic", "plan_sha256", "proved_by", "relax_first", "ledger")


def busy_loops(count: int) -> list[subprocess.Popen]:
    return [subprocess.Popen([sys.executable, "-c", "while True: pass"]) for _ in range(count)]


def summary(table: pd.DataFrame) -> dict:
    """The family's figures: gap percentiles (no plan = an infinite gap), shares, the largest overrun."""
    gaps = np.where(table.status.isin(["optimal", "feasible"]), table.gap.fillna(math.inf), math.inf)
    with_plan = table.status.isin(["optimal", "feasible"])
    q = lambda p: float(np.quantile(gaps, p, method="higher")) if len(gaps) else math.nan  # noqa: E731
    return {"seeds": int(len(table)), "median_gap": q(0.5), "p90_gap": q(0.9), "worst_gap": float(np.max(gaps)),
            "with_plan": float(with_plan.mean()), "infeasible": float((table.status == "infeasible").mean()),
            "undecided": float((~with_plan & (table.status != "infeasible")).mean()),
            "checker_failed": int((table.checker_ok == False).sum()),  # noqa: E712
            "max_overrun_s": float(table.overrun_s.max()),
            "found_by": {k: int(v) for k, v in table.found_by.fillna("none").value_counts().items()}}


def compare(table: pd.DataFrame, other: pd.DataFrame) -> None:
    """Per seed of both tables: the same plan (trajectory sha256; an older table without it: the same
    objective) or not, and each gap."""
    both = table.merge(other, on="seed", suffixes=("", "_other"))
    if "plan_sha256_other" in both:
        same = both.plan_sha256.notna() & (both.plan_sha256 == both.plan_sha256_other)
    else:  # an older table without the plans' hashes: the same objective to 1e-9
        same = both.incumbent.notna() & ((both.incumbent - both.incumbent_other).abs() <= 1e-9)
    for row, equal in zip(both.itertuples(), same):
        gap = lambda g: "-" if g is None or g != g else f"{100 * g:.1f} %"  # noqa: E731
        print(f"  seed {row.seed}: {'same plan' if equal else 'other plan'}; gap {gap(row.gap)} against "
              f"{gap(row.gap_other)}; {row.total_s:.0f} s against {row.total_s_other:.0f} s")
    print(f"  same plan on {int(same.sum())} of {len(both)} seeds")


def write_figure(table: pd.DataFrame, path: Path, title: str) -> None:
    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    for status, marker in (("optimal", "o"), ("feasible", "s")):
        t = table[table.status == status]
        ax.scatter(t.estimated_binaries, 100 * t.gap, marker=marker, label=status)
    none = table[~table.status.isin(["optimal", "feasible"])]
    if len(none):
        top = max(100 * table.gap.max(skipna=True) if table.gap.notna().any() else 10.0, 10.0)
        ax.scatter(none.estimated_binaries, [top * 1.1] * len(none), marker="x", color="k", label="no plan")
    ax.set_xscale("log")
    ax.set_xlabel("estimated binaries")
    ax.set_ylabel("gap at the time limit [%]")
    ax.set_title(title, fontsize=9)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    with atomic_path(path, suffix=".png") as tmp:
        fig.savefig(tmp, dpi=110, format="png")
    plt.close(fig)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--family", choices=tuple(FAMILIES), default="small")
    parser.add_argument("--seeds", type=int, default=30)
    parser.add_argument("--first-seed", type=int, default=0)
    parser.add_argument("--time-limit", type=float, default=120.0)
    parser.add_argument("--load", type=int, nargs="?", const=1, default=0,
                        help="CPU-bound processes beside every solve (default 1 with the flag)")
    parser.add_argument("--deterministic", action="store_true")
    parser.add_argument("--quiet", action="store_true")
    parser.add_argument("--out", type=Path, default=Path("artifacts/benchmarks/family"))
    parser.add_argument("--against", type=Path, help="an earlier run's table (e.g. without --load): per seed, whether "
                                                     "the plan is the same (sha256 of its trajectory) and both gaps")
    args = parser.parse_args()
    tag = args.family + (f"-load{args.load}" if args.load else "") + ("-deterministic" if args.deterministic else "")
    scenarios = args.out / args.family
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for seed in range(args.first_seed, args.first_seed + args.seeds):
            try:
                made = generate(args.family, seed, scenarios, dem_directory=args.out / "dem")
            except GenerationError as exc:
                print(f"seed {seed}: {exc}", flush=True)
                continue
            c = made.checks
            print(f"{made.name}: {c['vehicles']} UAVs, {c['tasks']} tasks, N = {c['steps']}, "
                  f"~{c['estimated_binaries']} binaries, {Path(c['dem']).name}; solving ...", flush=True)
            loops = busy_loops(args.load)
            try:
                row, _ = solve_one(str(made.path), "strategy", args.time_limit, 1, not args.quiet, tmp,
                                   args.deterministic)
            finally:
                for p in loops:
                    p.kill()
                    p.wait()
            row = {**row, "seed": seed, "terrain": "builtin" if "builtin" in Path(c["dem"]).name else "sample:jacksboro",
                   "attempts": made.attempts, "overrun_s": round(row["total_s"] - args.time_limit, 2),
                   "load": args.load,
                   # the work clock's ledger (deterministic mode): per kind of work, work and wall seconds
                   # and the features its rate divides (benchmarks/determinism.py fits the rates on it)
                   "ledger": json.dumps(row["calibration"]) if row.get("calibration") else None}
            rows.append({k: row.get(k) for k in COLUMNS})
            gap = "-" if row["gap"] is None else f"{100 * row['gap']:.1f} %"
            why = "" if row["gap"] is not None else f", proved by {row['proved_by']}, relax first {row['relax_first']}"
            print(f"  -> {row['status']}, gap {gap}, first plan {row['first_feasible_s']}, found by "
                  f"{row['found_by']}, {row['total_s']:.1f} s{why}", flush=True)
    table = pd.DataFrame(rows, columns=list(COLUMNS))
    args.out.mkdir(parents=True, exist_ok=True)
    with atomic_path(args.out / f"{tag}.parquet", suffix=".parquet") as tmp:
        table.to_parquet(tmp, index=False)
    s = summary(table)
    write_figure(table, args.out / f"{tag}.png",
                 f"family {args.family}, seeds {args.first_seed}-{args.first_seed + args.seeds - 1}, "
                 f"{args.time_limit:g} s" + (f", load {args.load}" if args.load else ""))
    pct = lambda v: "no plan" if not math.isfinite(v) else f"{100 * v:.2f} %"  # noqa: E731
    print(f"\nfamily {args.family} ({FAMILIES[args.family].description}), {s['seeds']} seeds from {args.first_seed}, "
          f"time limit {args.time_limit:g} s, load {args.load}{', deterministic' if args.deterministic else ''}")
    print(f"  gap: median {pct(s['median_gap'])}, 90th percentile {pct(s['p90_gap'])}, worst {pct(s['worst_gap'])}")
    print(f"  with a plan {100 * s['with_plan']:.0f} %, proven infeasible {100 * s['infeasible']:.0f} %, "
          f"undecided {100 * s['undecided']:.0f} %; checker failures {s['checker_failed']}; "
          f"largest overrun {s['max_overrun_s']:+.1f} s")
    print(f"  final plan found by: {s['found_by']}")
    if args.against is not None:
        compare(table, pd.read_parquet(args.against))
    print(json.dumps({"family": args.family, "load": args.load, "deterministic": args.deterministic, **s}))


if __name__ == "__main__":
    main()
