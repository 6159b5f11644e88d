"""TIN stage against pydelatin: triangles, true max error and seconds, side by side.

    python benchmarks/tin.py [--size 1025]

Our TIN *is* pydelatin's greedy insertion underneath (see terrain/tin.py); the stage adds exact
float64 vertex heights in the ENU frame, the true error over every grid node, the triangle budget
as a hard cap, D_l and the conservative lift. Both columns' true max errors are measured the same
way, on every grid node.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from matplotlib import cbook
from pydelatin import Delatin

from terrain import EnuFrame, TerrainGrid, build_tin
from terrain.tin import locate


def synthetic(size: int) -> TerrainGrid:
    rng = np.random.default_rng(5)
    xs = ys = np.arange(size) * 10.0
    gx, gy = np.meshgrid(xs, ys)
    z = 200 + 0 * gx
    for _ in range(40):
        cx, cy, s = rng.uniform(0, xs[-1]), rng.uniform(0, ys[-1]), rng.uniform(200, 1500)
        z = z + rng.uniform(-80, 120) * np.exp(-((gx - cx) ** 2 + (gy - cy) ** 2) / (2 * s * s))
    z = z + 3 * np.sin(gx / 37) * np.cos(gy / 53)
    return TerrainGrid(x_m=xs, y_m=ys, z_m=z, elevation_m=z, frame=EnuFrame(60, 10))


def real() -> TerrainGrid:
    e = cbook.get_sample_data("jacksboro_fault_dem.npz")["elevation"].astype(float)[::-1]
    xs, ys = np.arange(e.shape[1]) * 90.0, np.arange(e.shape[0]) * 90.0
    return TerrainGrid(x_m=xs, y_m=ys, z_m=e, elevation_m=e, frame=EnuFrame(36.6, -84.2))


def true_error(grid, xy, triangles, h) -> float:
    gx, gy = np.meshgrid(grid.x_m, grid.y_m)
    tri, bary = locate(xy, triangles, gx, gy)
    return float(np.max(np.abs(np.einsum("...k,...k->...", bary, h[triangles[tri]]) - grid.z_m)))


def best_of(n, func):
    """(result, least seconds) of ``n`` calls: the machines are noisy."""
    best, out = float("inf"), None
    for _ in range(n):
        t0 = time.perf_counter()
        out = func()
        best = min(best, time.perf_counter() - t0)
    return out, best


def plain_pydelatin(grid, max_error, repeat):
    mesh, seconds = best_of(repeat, lambda: Delatin(np.ascontiguousarray(grid.z_m[::-1]), max_error=max_error))
    v = np.asarray(mesh.vertices)
    ix, iy = np.rint(v[:, 0]).astype(int), np.rint(v[:, 1]).astype(int)
    xy = np.column_stack([grid.x_m[ix], grid.y_m[iy]])
    tri = np.asarray(mesh.triangles, dtype=np.int64)
    return len(tri), true_error(grid, xy, tri, v[:, 2].astype(float)), seconds


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--size", type=int, default=1025)
    parser.add_argument("--repeat", type=int, default=3, help="best of this many runs per timing")
    args = parser.parse_args()
    cases = [(f"synthetic {args.size}x{args.size}", synthetic(args.size)), ("jacksboro (real) 344x403", real())]
    header = (f"{'grid':26} {'max_err':>7} | {'ours tri':>8} {'err m':>7} {'s':>6} | {'pyd tri':>8} {'err m':>7} "
              f"{'s':>6} | {'tri ratio':>9} {'time ratio':>10} | {'+lift s':>7}")
    print(header)
    print("-" * len(header))
    for name, grid in cases:
        for max_error in (1.0, 5.0, 10.0, 20.0):
            tin, ours_s = best_of(args.repeat, lambda: build_tin(grid, max_error, conservative=False))
            _, lift_s = best_of(1, lambda: build_tin(grid, max_error, conservative=True))
            p_tri, p_err, p_s = plain_pydelatin(grid, max_error, args.repeat)
            print(f"{name:26} {max_error:7.1f} | {tin.n_triangles:8d} {tin.max_error_m:7.2f} {ours_s:6.2f} | "
                  f"{p_tri:8d} {p_err:7.2f} {p_s:6.2f} | {tin.n_triangles / p_tri:9.3f} {ours_s / p_s:10.2f} | "
                  f"{lift_s:7.2f}")
    print("ours: greedy insertion (pydelatin) + exact heights + true error on every node; "
          "'+lift s': the same with the conservative per-vertex lift LP")


if __name__ == "__main__":
    main()
