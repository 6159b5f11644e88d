"""ITM throughput: links per second of our batched ITM next to itmlogic, in the same run.

    python benchmarks/itm.py [--coverage]

With ``--coverage`` only the coverage stage: each base station's map over the paper's scenarios'
boxes (paper-s1, paper-s2; planner.loop.shadows.coverage_maps, the default 10 m lattice), seconds per station, best of 3.

Batches of 1, 100 and 10 000 links with 100- and 600-point profiles (random rolling terrain, 1-30 km,
10-300 m antennas), the rate for itmlogic (one link at a time; timed on at most 200 links), and the
time of a whole plan's link analysis (3 nodes x 32 steps, both directions, on the built-in terrain).
"""

from __future__ import annotations

import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from propagation import analyse_links, p2p_loss  # noqa: E402
from terrain import BUILTIN_BOX, BUILTIN_FRAME, builtin_dem_path, load_terrain  # noqa: E402
from tests.propagation.itmlogic_harness import itmlogic_loss_db  # noqa: E402


def make_links(n, points, seed=0):
    rng = np.random.default_rng(seed)
    d = rng.uniform(1e3, 30e3, n)
    x = np.linspace(0, 1, points + 1)
    pfls = [[points, d[k] / points, *(200 + 60 * np.sin(2 * np.pi * (x * rng.uniform(1, 8) + rng.uniform())))]
            for k in range(n)]
    return pfls, rng.uniform(10, 300, n), rng.uniform(10, 300, n)


def best_seconds(func, repeat):
    best = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        func()
        best = min(best, time.perf_counter() - t0)
    return best


def coverage_seconds() -> None:
    """The coverage stage over each paper scenario's box: seconds per base station (best of 3)."""
    from planner import load_scenario
    from planner.loop.shadows import coverage_cell_m, coverage_levels_m, coverage_maps
    from planner.scenario.terrain_setup import scenario_dem
    from terrain import Box

    for name in ("paper-s1", "paper-s2"):  # paper-s0 plans no communication
        sc = load_scenario(name)
        lim = sc.limits
        with tempfile.TemporaryDirectory() as tmp:
            dem, frame = scenario_dem(sc, tmp)
            grid = load_terrain(dem, frame, Box(lim.x_min_m, lim.x_max_m, lim.y_min_m, lim.y_max_m), sc.tin.cell_m)
        seconds = best_seconds(lambda: coverage_maps(sc, grid), 3) / len(sc.base_stations)
        cells = round((lim.x_max_m - lim.x_min_m) / coverage_cell_m(sc)) * round((lim.y_max_m - lim.y_min_m) / coverage_cell_m(sc))
        print(f"{name}: box {lim.x_max_m - lim.x_min_m:.0f} x {lim.y_max_m - lim.y_min_m:.0f} m, cell "
              f"{coverage_cell_m(sc):g} m, {cells} columns x {len(coverage_levels_m(sc))} levels: "
              f"{seconds:.2f} s per base station")


def main() -> None:
    if "--coverage" in sys.argv[1:]:
        coverage_seconds()
        return
    print(f"{'profile':>8} {'batch':>7} | {'ours links/s':>13} {'ours s':>8} | {'itmlogic links/s':>16} | {'speed-up':>8}")
    print("-" * 72)
    for points in (100, 600):
        for batch in (1, 100, 10_000):
            pfls, h1, h2 = make_links(batch, points)
            ours_s = best_seconds(lambda: p2p_loss(pfls, h1, h2), 3 if batch < 10_000 else 1)
            m = min(batch, 200)
            theirs_s = best_seconds(lambda: [itmlogic_loss_db(pfls[k], h1[k], h2[k]) for k in range(m)], 1) / m
            ours_rate = batch / ours_s
            print(f"{points:8d} {batch:7d} | {ours_rate:13,.0f} {ours_s:8.4f} | {1 / theirs_s:16,.0f} | "
                  f"{ours_rate * theirs_s:7.1f}x")
    per_minute = 10_000 / best_seconds(lambda: p2p_loss(*make_links(10_000, 100)), 1) * 60
    print(f"100-point profiles in a 10 000-link batch: {per_minute:,.0f} link evaluations per minute")

    with tempfile.TemporaryDirectory() as tmp:
        grid = load_terrain(builtin_dem_path(tmp), BUILTIN_FRAME, BUILTIN_BOX, 10.0)
    t = np.linspace(0, 1, 32)
    plan = {"uav1": np.column_stack([3000 + 1100 * t, 1350 + 800 * t, 420 + 0 * t]),
            "uav2": np.column_stack([3000 - 200 * t, 1350 + 500 * t, 320 + 0 * t]),
            "base": np.array([3750.0, 1450.0, 175.0])}
    analyse_links(plan, grid)
    seconds = best_seconds(lambda: analyse_links(plan, grid), 5)
    print(f"whole plan (3 nodes x 32 steps = 192 directed links, 10 m profile spacing): {seconds:.4f} s")


if __name__ == "__main__":
    main()
