"""Per-step link analysis: ITM path loss over the real terrain for every ordered node pair and step.

As the paper does with SPLAT! (Section 4.1, Table 4), each link's loss is max(ITM, free space), with
each antenna's height taken above the ground below it. ITM is not reciprocal, so both directions of
every pair are computed.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from terrain.errors import DtnplanError
from terrain.grid import TerrainGrid
from terrain.profiles import terrain_profiles

from .itm import free_space_loss_db, p2p_loss
from .radio import RadioParameters

#: ITM's range of antenna heights above ground [m]
MIN_AGL_M, MAX_AGL_M = 0.5, 3000.0
#: below this horizontal distance [m] ITM is not evaluated and the free-space loss stands alone
MIN_ITM_DISTANCE_M = 1.0


class LinkInputError(DtnplanError, ValueError):
    """Node positions that the link analysis cannot use (the message names node and step)."""


@dataclass(frozen=True)
class RadioConfig:
    """What the link analysis needs: the radio's parameters (:class:`propagation.radio.RadioParameters`,
    the paper's Table 4 by default) and the path-loss limits.

    ``l_max_db`` is the default limit L_max [dB]; ``l_max_pair_db`` overrides it per ordered pair
    ``(tx, rx)``.
    """

    radio: RadioParameters = RadioParameters()
    l_max_db: float = 98.0
    l_max_pair_db: dict = field(default_factory=dict)

    @property
    def f_mhz(self) -> float:
        return self.radio.f_mhz

    @property
    def profile_spacing_m(self) -> float:
        return self.radio.profile_spacing_m

    def itm_parameters(self) -> dict:
        return self.radio.itm_parameters()

    def limit_db(self, tx: str, rx: str) -> float:
        return float(self.l_max_pair_db.get((tx, rx), self.l_max_db))

    def as_dict(self) -> dict:
        return {**self.radio.model_dump(), "l_max_db": self.l_max_db,
                "l_max_pair_db": {f"{tx}->{rx}": v for (tx, rx), v in self.l_max_pair_db.items()}}


def _positions_array(positions_m: dict, n_steps: int | None) -> tuple[list[str], np.ndarray]:
    names = list(positions_m)
    if len(names) < 2:
        raise LinkInputError(f"link analysis needs at least two nodes, got {names}")
    arrays = {name: np.asarray(positions_m[name], dtype=float) for name in names}
    steps = n_steps or max((a.shape[0] for a in arrays.values() if a.ndim == 2), default=1)
    out = np.empty((len(names), steps, 3))
    for i, name in enumerate(names):
        a = arrays[name]
        if a.shape == (3,):
            out[i] = a
        elif a.shape == (steps, 3):
            out[i] = a
        else:
            raise LinkInputError(f"node {name!r}: positions must be (3,) or ({steps}, 3) ENU metres, got {a.shape}")
        bad = ~np.isfinite(out[i]).all(axis=1)
        if bad.any():
            raise LinkInputError(f"node {name!r}: non-finite position at step {int(np.argmax(bad))}")
    return names, out


@dataclass(frozen=True)
class LinkLosses:
    """The losses of many links at once: 3-D and ground distance [m], ITM's basic transmission loss
    [dB] (NaN where the ground distance is below MIN_ITM_DISTANCE_M), free-space loss [dB], their max
    ``loss_db`` [dB] (as the paper takes with SPLAT!), ITM's warning flags and propagation mode."""

    distance_m: np.ndarray
    ground_distance_m: np.ndarray
    itm_db: np.ndarray
    fspl_db: np.ndarray
    loss_db: np.ndarray
    warnings: np.ndarray
    mode: np.ndarray


def link_losses(grid: TerrainGrid, start_m: np.ndarray, end_m: np.ndarray, tx_agl_m: np.ndarray,
                rx_agl_m: np.ndarray, config: RadioConfig, profiles=None) -> LinkLosses:
    """max(ITM, free space) over the terrain for links from ``start_m`` to ``end_m`` (ENU, (n, 3) [m])
    with the antennas ``tx_agl_m`` and ``rx_agl_m`` [m] above the ground: one batched ITM call.

    ``profiles``: the links' terrain profiles (``terrain.Profiles``, one per link, in the DEM's datum
    at ``config.profile_spacing_m``) where the caller has them already (links over the same ground at
    several heights share them: propagation.coverage); sampled here otherwise."""
    start, end = np.asarray(start_m, dtype=float), np.asarray(end_m, dtype=float)
    ground_distance = np.hypot(end[:, 0] - start[:, 0], end[:, 1] - start[:, 1])
    distance = np.linalg.norm(end - start, axis=1)
    fspl = free_space_loss_db(np.maximum(distance, MIN_ITM_DISTANCE_M), config.f_mhz)
    itm = np.full(len(distance), np.nan)
    warnings = np.zeros(len(distance), dtype=np.int64)
    mode = np.zeros(len(distance), dtype=np.int64)
    use = ground_distance >= MIN_ITM_DISTANCE_M
    if use.any():
        prof = (terrain_profiles(grid, start[use], end[use], config.profile_spacing_m, quantity="elevation")
                if profiles is None else profiles.take(np.flatnonzero(use)))
        res = p2p_loss(prof, np.asarray(tx_agl_m)[use], np.asarray(rx_agl_m)[use], **config.itm_parameters())
        itm[use], warnings[use], mode[use] = res.loss_db, res.warnings, res.mode
    loss = np.where(np.isnan(itm), fspl, np.maximum(itm, fspl))
    return LinkLosses(distance, ground_distance, itm, fspl, loss, warnings, mode)


def analyse_links(positions_m: dict, grid: TerrainGrid, config: RadioConfig = RadioConfig(), *,
                  t_s=None, steps=None) -> pd.DataFrame:
    """Path loss of every ordered node pair at every step.

    Parameters
    ----------
    positions_m : node name -> ENU positions [m], (n_steps, 3), or (3,) for a fixed node
    grid : the terrain (profiles are sampled from its heights in the DEM's datum)
    config : radio parameters, L_max and profile spacing
    t_s : time of each step [s] (default: the step index); steps : step labels (default 0..)

    Returns one row per (step, tx, rx): ``step, t_s, tx, rx, distance_m`` (3-D), ``ground_distance_m``,
    ``h_tx_agl_m, h_rx_agl_m, itm_db, fspl_db, loss_db`` (= max(itm, fspl)), ``l_max_db,
    exceeds_l_max, itm_warnings, itm_mode``.
    """
    names, pos = _positions_array(positions_m, None)
    n_nodes, n_steps, _ = pos.shape
    step_labels = np.arange(n_steps) if steps is None else np.asarray(steps)
    times = step_labels.astype(float) if t_s is None else np.asarray(t_s, dtype=float)
    if len(step_labels) != n_steps or len(times) != n_steps:
        raise LinkInputError(f"steps and t_s must have {n_steps} entries")
    tx_i, rx_i = np.array([(a, b) for a in range(n_nodes) for b in range(n_nodes) if a != b]).T
    s_i = np.repeat(np.arange(n_steps), len(tx_i))
    tx_all = np.tile(tx_i, n_steps)
    rx_all = np.tile(rx_i, n_steps)
    start = pos[tx_all, s_i]
    end = pos[rx_all, s_i]

    ground = grid.height_at(pos[..., 0], pos[..., 1], "z")
    agl = pos[..., 2] - ground
    low = agl < MIN_AGL_M
    if low.any():
        node, step = np.argwhere(low)[0]
        raise LinkInputError(f"node {names[node]!r} at step {int(step_labels[step])} is {agl[node, step]:.2f} m above "
                             f"the ground, below ITM's {MIN_AGL_M} m")
    high = agl > MAX_AGL_M
    if high.any():
        node, step = np.argwhere(high)[0]
        raise LinkInputError(f"node {names[node]!r} at step {int(step_labels[step])} is {agl[node, step]:.0f} m above "
                             f"the ground, above ITM's {MAX_AGL_M:.0f} m")

    losses = link_losses(grid, start, end, agl[tx_all, s_i], agl[rx_all, s_i], config)
    distance, ground_distance, fspl, itm = losses.distance_m, losses.ground_distance_m, losses.fspl_db, losses.itm_db
    loss, warnings, mode = losses.loss_db, losses.warnings, losses.mode
    tx_names = np.array(names, dtype=object)[tx_all]
    rx_names = np.array(names, dtype=object)[rx_all]
    l_max = np.array([config.limit_db(a, b) for a, b in zip(tx_names, rx_names)], dtype=float)
    return pd.DataFrame({
        "step": step_labels[s_i], "t_s": times[s_i], "tx": tx_names, "rx": rx_names, "distance_m": distance,
        "ground_distance_m": ground_distance, "h_tx_agl_m": agl[tx_all, s_i], "h_rx_agl_m": agl[rx_all, s_i],
        "itm_db": itm, "fspl_db": fspl, "loss_db": loss, "l_max_db": l_max, "exceeds_l_max": loss > l_max,
        "itm_warnings": warnings, "itm_mode": mode,
    })


#: distances sampled along a link's bearing when looking for where its loss meets L_max
MEET_SAMPLES = 48


def distance_meeting_limit_m(tx_m, rx_m, grid: TerrainGrid, config: RadioConfig, limit_db: float) -> float:
    """How far from ``tx_m`` along the straight line to ``rx_m`` (ENU [m]) the receiver may be while
    every point on the way keeps max(ITM, free space) <= ``limit_db``: the loss of MEET_SAMPLES points
    on the line, from one batched ITM call, then bisection (eight halvings) between the last point that
    meets the limit and the first that does not. 0 where even the nearest sample exceeds it; the whole
    distance where none does. The receiver's height follows the line (the same bearing and elevation
    angle); a point of the line inside the terrain counts as over the limit."""
    tx, rx = np.asarray(tx_m, dtype=float), np.asarray(rx_m, dtype=float)
    full_m = float(np.linalg.norm(rx - tx))

    def losses(fractions):
        points = tx[None] + np.asarray(fractions, dtype=float)[:, None] * (rx - tx)[None]
        out = np.full(len(points), np.inf)  # a point inside the terrain receives nothing
        above = points[:, 2] - grid.height_at(points[:, 0], points[:, 1], "z") >= MIN_AGL_M
        if above.any():
            df = analyse_links({"tx": np.repeat(tx[None], int(above.sum()), axis=0), "rx": points[above]}, grid, config)
            out[above] = df[df.tx == "tx"].sort_values("step").loss_db.to_numpy()
        return out

    fractions = np.linspace(1.0 / MEET_SAMPLES, 1.0, MEET_SAMPLES)
    over = losses(fractions) > limit_db
    if not over.any():
        return full_m
    first = int(np.argmax(over))
    if first == 0:
        return 0.0
    lo, hi = fractions[first - 1], fractions[first]
    for _ in range(8):
        mid = 0.5 * (lo + hi)
        if losses([mid])[0] > limit_db:
            hi = mid
        else:
            lo = mid
    return lo * full_m
