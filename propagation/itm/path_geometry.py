"""Path geometry from the terrain profile: ITM's horizons, terrain irregularity and effective heights.

Vectorised over a :class:`~propagation.itm.batch.ProfileBatch`; each function follows the ITM 1.2.2
routine of the same purpose (FindHorizons, ComputeDeltaH, LinearLeastSquaresFit, QuickPfl), with
references to Hufford's algorithm [Algorithm] and NBS TN101 as NTIA cites them.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .batch import ProfileBatch


@dataclass(frozen=True, eq=False)
class PathGeometry:
    """Per link: distance d [m], horizon angles [rad] and distances [m], effective heights [m],
    terrain irregularity delta_h [m] (index 0: transmitter, 1: receiver)."""

    d_m: np.ndarray
    theta_hzn: np.ndarray   # (2, n)
    d_hzn_m: np.ndarray     # (2, n)
    h_e_m: np.ndarray       # (2, n)
    delta_h_m: np.ndarray


def find_horizons(batch: ProfileBatch, a_e_m: np.ndarray, h_m: np.ndarray):
    """Horizon angles and distances of both terminals [TN101, Eq 6.15] (FindHorizons)."""
    d = batch.n_int * batch.xi_m
    z_tx = batch.first() + h_m[0]
    z_rx = batch.last() + h_m[1]
    theta = np.stack([(z_rx - z_tx) / d - d / (2 * a_e_m), -(z_rx - z_tx) / d - d / (2 * a_e_m)])
    d_hzn = np.stack([d, d]).astype(float)
    seg, k = batch.segment, batch.local
    interior = (k >= 1) & (k < batch.n_int[seg])
    d_tx, d_rx = _running_distances(batch, d)
    with np.errstate(divide="ignore", invalid="ignore"):
        th_tx = np.where(interior, (batch.elev_m - z_tx[seg]) / d_tx - d_tx / (2 * a_e_m[seg]), -np.inf)
        th_rx = np.where(interior, -(z_rx[seg] - batch.elev_m) / d_rx - d_rx / (2 * a_e_m[seg]), -np.inf)
    for end, values, dist in ((0, th_tx, d_tx), (1, th_rx, d_rx)):
        best = np.maximum.reduceat(values, batch.starts)
        position = np.where(values == best[seg], np.arange(len(values)), len(values))
        first = np.minimum.reduceat(position, batch.starts)
        better = best > theta[end]  # NTIA replaces only on a strictly larger angle
        theta[end] = np.where(better, best, theta[end])
        d_hzn[end] = np.where(better, dist[np.minimum(first, len(values) - 1)], d_hzn[end])
    return theta, d_hzn


def _running_distances(batch: ProfileBatch, d: np.ndarray):
    """Distance of every profile point from each end [m], accumulated step by step as ITM does
    (d_tx += xi, d_rx -= xi), so that horizon distances round exactly as in the reference code."""
    width = int(batch.n_int.max()) + 1
    steps = np.broadcast_to(batch.xi_m[:, None], (batch.n, width)).copy()
    steps[:, 0] = 0.0
    from_tx = np.cumsum(steps, axis=1)
    steps[:, 0] = d
    from_rx = np.subtract.accumulate(steps, axis=1)
    seg, k = batch.segment, batch.local
    return from_tx[seg, k], from_rx[seg, k]


def least_squares_ends(batch: ProfileBatch, d_start_m: np.ndarray, d_end_m: np.ndarray):
    """Fitted terrain heights at the two profile ends, from a line fitted over [d_start, d_end]
    (LinearLeastSquaresFit: trapezoid-weighted least squares over the profile points)."""
    npts = batch.n_int.astype(float)
    i_s = np.floor(np.maximum(d_start_m / batch.xi_m, 0.0))
    i_e = npts - np.floor(np.maximum(npts - d_end_m / batch.xi_m, 0.0))
    short = i_e <= i_s
    i_s = np.where(short, np.floor(np.maximum(i_s - 1.0, 0.0)), i_s)
    i_e = np.where(short, npts - np.floor(np.maximum(npts - (i_e + 1.0), 0.0)), i_e)
    length = i_e - i_s
    seg, k = batch.segment, batch.local
    y = batch.elev_m
    inside = (k >= i_s[seg]) & (k <= i_e[seg])
    weight = np.where(inside, np.where((k == i_s[seg]) | (k == i_e[seg]), 0.5, 1.0), 0.0)
    centre = i_s + 0.5 * length
    sum_y = batch.segment_sum(weight * y) / length
    scaled = batch.segment_sum(weight * y * (k - centre[seg])) * 12.0 / ((length * length + 2.0) * length)
    mid_end = i_e - 0.5 * length
    return sum_y - scaled * mid_end, sum_y + scaled * (npts - mid_end)


def terrain_irregularity(batch: ProfileBatch, d_start_m: np.ndarray, d_end_m: np.ndarray) -> np.ndarray:
    """delta_h [m]: interdecile range of the terrain about a fitted line, resampled, over
    [d_start, d_end], inverted with [ERL 79-ITS 67, Eqn 3] (ComputeDeltaH)."""
    n_links = batch.n
    x_start = d_start_m / batch.xi_m
    x_end = d_end_m / batch.xi_m
    flat = (x_end - x_start) < 2.0  # fewer than 2 points: delta_h = 0
    p10 = np.clip(np.floor(0.1 * (x_end - x_start + 8.0)), 4, 25).astype(np.int64)
    n = 10 * p10 - 5
    p90 = n - p10
    np_s = (n - 1).astype(float)
    step = (x_end - x_start) / np_s
    width = int(np.where(flat, 1, n).max())
    j = np.arange(width)[None, :]
    valid = j < n[:, None]
    pos = x_start[:, None] + j * step[:, None]
    i0 = np.floor(x_start)[:, None]
    last = (batch.n_int - 1)[:, None].astype(float)
    idx = np.clip(np.maximum(i0, np.ceil(pos) - 1.0), 0.0, last)
    base = batch.starts[:, None]
    e_hi = batch.elev_m[(base + idx + 1).astype(np.int64)]
    e_lo = batch.elev_m[(base + idx).astype(np.int64)]
    s = np.where(valid, e_hi + (e_hi - e_lo) * (pos - (idx + 1.0)), 0.0)
    weight = np.where(valid, np.where((j == 0) | (j == (n - 1)[:, None]), 0.5, 1.0), 0.0)
    length = np_s
    sum_y = (weight * s).sum(axis=1) / length
    scaled = (weight * s * (j - 0.5 * length[:, None])).sum(axis=1) * 12.0 / ((length * length + 2.0) * length)
    fit_1 = sum_y - scaled * 0.5 * length
    fit_2 = sum_y + scaled * 0.5 * length
    slope = (fit_2 - fit_1) / np_s
    diffs = np.where(valid, s - (fit_1[:, None] + j * slope[:, None]), -np.inf)
    descending = -np.sort(-diffs, axis=1)
    rows = np.arange(n_links)
    q10 = descending[rows, np.where(flat, 0, p10 - 1)]
    q90 = descending[rows, np.where(flat, 0, p90)]
    delta_h = (q10 - q90) / (1.0 - 0.8 * np.exp(-(d_end_m - d_start_m) / 50e3))
    return np.where(flat, 0.0, delta_h)


def quick_profile(batch: ProfileBatch, gamma_e: np.ndarray, h_m: np.ndarray) -> PathGeometry:
    """Horizons, delta_h and effective heights of every link (QuickPfl)."""
    d = batch.n_int * batch.xi_m
    a_e = 1.0 / gamma_e
    theta, d_hzn = find_horizons(batch, a_e, h_m)
    # consider terrain from 15 antenna heights or 10 % of the horizon distance [Hufford 1982, p 25]
    d_start = np.minimum(15.0 * h_m[0], 0.1 * d_hzn[0])
    d_end = d - np.minimum(15.0 * h_m[1], 0.1 * d_hzn[1])
    delta_h = terrain_irregularity(batch, d_start, d_end)
    e_first, e_last = batch.first(), batch.last()

    # line of sight: combined horizons at least 1.5 x the path
    los = d_hzn[0] + d_hzn[1] > 1.5 * d
    fit_tx, fit_rx = least_squares_ends(batch, d_start, d_end)
    he_los = np.stack([h_m[0] + np.maximum(e_first - fit_tx, 0.0), h_m[1] + np.maximum(e_last - fit_rx, 0.0)])

    def horizon_distance(h_e):
        return np.sqrt(2.0 * h_e * a_e) * np.exp(-0.07 * np.sqrt(delta_h / np.maximum(h_e, 5.0)))

    dh_los = np.stack([horizon_distance(he_los[0]), horizon_distance(he_los[1])])
    combined = dh_los[0] + dh_los[1]
    stretch = combined <= d
    q = np.where(stretch, (d / combined) ** 2, 1.0)
    he_los = np.where(stretch, he_los * q, he_los)
    dh_los = np.where(stretch, np.stack([horizon_distance(he_los[0]), horizon_distance(he_los[1])]), dh_los)
    qq = np.sqrt(2.0 * he_los * a_e)
    theta_los = (0.65 * delta_h * (qq / dh_los - 1.0) - 2.0 * he_los) / qq

    # trans-horizon: fits over the first and last 90 % of each horizon distance
    fit_tx_th, _ = least_squares_ends(batch, d_start, 0.9 * d_hzn[0])
    _, fit_rx_th = least_squares_ends(batch, d - 0.9 * d_hzn[1], d_end)
    he_th = np.stack([h_m[0] + np.maximum(e_first - fit_tx_th, 0.0), h_m[1] + np.maximum(e_last - fit_rx_th, 0.0)])

    return PathGeometry(d_m=d, theta_hzn=np.where(los, theta_los, theta), d_hzn_m=np.where(los, dh_los, d_hzn),
                        h_e_m=np.where(los, he_los, he_th), delta_h_m=delta_h)
