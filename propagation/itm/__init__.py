"""Longley-Rice Irregular Terrain Model (ITM) version 1.2.2, point-to-point mode, batched.

One call evaluates many links at once with numpy; profiles may differ in length. The algorithm is
NTIA/ITS's reference implementation of ITM 1.2.2 (the routines of ``path_geometry``,
``attenuation`` and ``variability`` follow it step by step), written anew as array code.

>>> from propagation.itm import p2p_loss
>>> result = p2p_loss([[4, 250.0, 100, 120, 150, 110, 100]], h_tx_m=30.0, h_rx_m=10.0)
>>> result.loss_db, result.warnings, result.mode  # doctest: +SKIP
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..radio import RadioParameters
from . import constants
from .attenuation import free_space_loss_db, reference_attenuation
from .batch import ItmInputError, ProfileBatch
from .constants import GAMMA_A
from .path_geometry import quick_profile
from .variability import variability_db

__all__ = ["ItmInputError", "ItmResult", "p2p_loss", "p2p_loss_cr", "free_space_loss_db", "constants"]

#: the paper's Table 4 (SPLAT!'s parameters), the defaults of propagation.radio.RadioParameters
TABLE4 = RadioParameters().itm_parameters()

#: links evaluated together; larger batches go in chunks of this size (cache-friendly temporaries)
_CHUNK = 2048

_ERRORS = {1013: "the ground impedance's imaginary part exceeds its real part (epsilon, sigma)",
           1016: "the effective earth radius is out of range (N_0 and the profile's heights)",
           1021: "the surface refractivity N_s is below 150 N-units",
           1022: "the surface refractivity N_s is above 400 N-units"}


@dataclass(frozen=True, eq=False)
class ItmResult:
    """Per link: basic transmission loss ``loss_db`` [dB], NTIA warning flags ``warnings`` (bits),
    propagation ``mode`` (1 line of sight, 2 diffraction, 3 troposcatter), and the intermediate values:
    reference attenuation ``a_ref_db`` and free-space loss ``a_fs_db`` [dB], distance ``d_m`` [m],
    horizon angles ``theta_hzn_rad`` (2, n) [rad] and distances ``d_hzn_m`` (2, n) [m], effective
    heights ``h_e_m`` (2, n) [m], terrain irregularity ``delta_h_m`` [m], surface refractivity
    ``n_s`` [N-units]. Index 0 of the (2, n) arrays is the transmitter."""

    loss_db: np.ndarray
    warnings: np.ndarray
    mode: np.ndarray
    a_ref_db: np.ndarray
    a_fs_db: np.ndarray
    d_m: np.ndarray
    theta_hzn_rad: np.ndarray
    d_hzn_m: np.ndarray
    h_e_m: np.ndarray
    delta_h_m: np.ndarray
    n_s: np.ndarray

    def __len__(self) -> int:
        return len(self.loss_db)


def _per_link(name, value, n, dtype=float):
    arr = np.asarray(value, dtype=dtype)
    if arr.ndim == 0:
        return np.full(n, arr, dtype=dtype)
    if arr.shape != (n,):
        raise ItmInputError(f"{name} must be a scalar or one value per link ({n}), got shape {arr.shape}")
    return arr


def _require(ok: np.ndarray, name: str, values: np.ndarray, why: str) -> None:
    bad = np.nonzero(~ok)[0]
    if len(bad):
        k = int(bad[0])
        raise ItmInputError(f"link {k}: {name} = {values[k].item()!r} {why}"
                            + (f" ({len(bad)} links in all)" if len(bad) > 1 else ""))


def p2p_loss(profiles, h_tx_m, h_rx_m, f_mhz=TABLE4["f_mhz"], polarization=TABLE4["polarization"],
             epsilon=TABLE4["epsilon"], sigma_s_per_m=TABLE4["sigma_s_per_m"], n0=TABLE4["n0"],
             climate=TABLE4["climate"], mdvar=TABLE4["mdvar"], time_pct=TABLE4["time_pct"],
             location_pct=TABLE4["location_pct"], situation_pct=TABLE4["situation_pct"]) -> ItmResult:
    """ITM point-to-point basic transmission loss of many links (time/location/situation form).

    Parameters (each a scalar or one value per link)
    ----------
    profiles : a ``terrain.Profiles``, or a sequence of ITM pfl lists
        [number of intervals, spacing m, elevations m from transmitter to receiver ...]
    h_tx_m, h_rx_m : antenna heights above the ground at the profile's ends [m]
    f_mhz : frequency [MHz], 20-20 000 (warning flag outside 40-10 000)
    polarization : 0 horizontal, 1 vertical
    epsilon : relative permittivity of the ground; sigma_s_per_m : its conductivity [S/m]
    n0 : surface refractivity at sea level [N-units], 250-400
    climate : radio climate 1-7 (see ``constants.CLIMATES``)
    mdvar : mode of variability (0-3, +10 no location variability, +20 no situation variability)
    time_pct, location_pct, situation_pct : quantiles [%], strictly between 0 and 100

    Defaults are the paper's Table 4 values. Inputs outside ITM's validity ranges set NTIA's warning
    flags; invalid inputs raise :class:`ItmInputError` naming the link and the value.
    """
    batch = ProfileBatch.from_profiles(profiles)
    n = batch.n
    h = np.stack([_per_link("h_tx_m", h_tx_m, n), _per_link("h_rx_m", h_rx_m, n)])
    f = _per_link("f_mhz", f_mhz, n)
    pol = _per_link("polarization", polarization, n, np.int64)
    eps = _per_link("epsilon", epsilon, n)
    sigma = _per_link("sigma_s_per_m", sigma_s_per_m, n)
    n_0 = _per_link("n0", n0, n)
    clim = _per_link("climate", climate, n, np.int64)
    mdv = _per_link("mdvar", mdvar, n, np.int64)
    pct = {name: _per_link(name, v, n) for name, v in
           (("time_pct", time_pct), ("location_pct", location_pct), ("situation_pct", situation_pct))}

    warn = np.zeros(n, dtype=np.int64)
    for end, name in ((0, "h_tx_m"), (1, "h_rx_m")):
        _require(np.isfinite(h[end]) & (h[end] >= 0.5) & (h[end] <= 3000.0), name, h[end],
                 "m is outside ITM's range 0.5-3000 m")
        warn |= np.where((h[end] < 1.0) | (h[end] > 1000.0),
                         constants.WARN_TX_TERMINAL_HEIGHT if end == 0 else constants.WARN_RX_TERMINAL_HEIGHT, 0)
    _require(np.isfinite(f) & (f >= 20.0) & (f <= 20000.0), "f_mhz", f, "MHz is outside 20 MHz-20 GHz")
    warn |= np.where((f < 40.0) | (f > 10000.0), constants.WARN_FREQUENCY, 0)
    _require((pol == 0) | (pol == 1), "polarization", pol, "is neither 0 (horizontal) nor 1 (vertical)")
    _require(np.isfinite(eps) & (eps >= 1.0), "epsilon", eps, "must be at least 1")
    _require(np.isfinite(sigma) & (sigma > 0.0), "sigma_s_per_m", sigma, "S/m must be positive")
    _require(np.isfinite(n_0) & (n_0 >= 250.0) & (n_0 <= 400.0), "n0", n_0, "N-units is outside 250-400")
    _require((clim >= 1) & (clim <= 7), "climate", clim, "is not a radio climate 1-7")
    base = mdv % 10
    _require((mdv >= 0) & (mdv <= 33) & (base <= 3), "mdvar", mdv, "is not a mode of variability")
    for name, v in pct.items():
        _require(np.isfinite(v) & (v > 0.0) & (v < 100.0), name, v, "% must lie strictly between 0 and 100")

    parts = [_evaluate(batch.slice(lo, min(lo + _CHUNK, n)), h[:, lo:lo + _CHUNK], f[lo:lo + _CHUNK],
                       pol[lo:lo + _CHUNK], eps[lo:lo + _CHUNK], sigma[lo:lo + _CHUNK], n_0[lo:lo + _CHUNK],
                       clim[lo:lo + _CHUNK], mdv[lo:lo + _CHUNK], {k: v[lo:lo + _CHUNK] for k, v in pct.items()},
                       warn[lo:lo + _CHUNK], lo)
             for lo in range(0, n, _CHUNK)]
    if len(parts) == 1:
        return parts[0]
    return ItmResult(**{name: np.concatenate([getattr(p, name) for p in parts], axis=-1)
                        for name in ItmResult.__dataclass_fields__})


def _evaluate(batch, h, f, pol, eps, sigma, n_0, clim, mdv, pct, warn, first_link) -> ItmResult:
    """ITM on one chunk of links (``first_link`` is the chunk's first link index, for errors)."""
    # average path height over the middle 80 % of the profile [itm_p2p]
    seg, k = batch.segment, batch.local
    p10 = np.floor(0.1 * batch.n_int).astype(np.int64)
    middle = (k >= p10[seg]) & (k <= (batch.n_int - p10)[seg])
    h_sys = batch.segment_sum(np.where(middle, batch.elev_m, 0.0)) / (batch.n_int - 2 * p10 + 1)

    # InitializePointToPoint [TN101, Eqs 4.3-4.4]
    n_s = np.where(h_sys == 0.0, n_0, n_0 * np.exp(-h_sys / 9460.0))
    gamma_e = GAMMA_A * (1.0 - 0.04665 * np.exp(n_s / 179.3))
    ep_r = eps + 1j * (18000.0 * sigma / f)
    z_g = np.sqrt(ep_r - 1.0)
    z_g = np.where(pol == 1, z_g / ep_r, z_g)

    geo = quick_profile(batch, gamma_e, h)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        a_ref, mode, warn_lr, error = reference_attenuation(geo, f, z_g, gamma_e, n_s, h)
    bad = np.nonzero(error)[0]
    if len(bad):
        kk = int(bad[0])
        raise ItmInputError(f"link {first_link + kk}: {_ERRORS[int(error[kk])]} (N_s = {n_s[kk]:.1f})")
    warn = warn | warn_lr
    a_fs = free_space_loss_db(geo.d_m, f)
    excess, warn_var = variability_db(pct["time_pct"], pct["location_pct"], pct["situation_pct"], geo.h_e_m,
                                      geo.delta_h_m, f, geo.d_m, a_ref, clim, mdv)
    warn |= warn_var
    return ItmResult(loss_db=excess + a_fs, warnings=warn, mode=mode, a_ref_db=a_ref, a_fs_db=a_fs, d_m=geo.d_m,
                     theta_hzn_rad=geo.theta_hzn, d_hzn_m=geo.d_hzn_m, h_e_m=geo.h_e_m,
                     delta_h_m=geo.delta_h_m, n_s=n_s)


def p2p_loss_cr(profiles, h_tx_m, h_rx_m, *, confidence_pct=50.0, reliability_pct=50.0, **kwargs) -> ItmResult:
    """Confidence/reliability form: reliability is the time quantile, confidence the situation's."""
    return p2p_loss(profiles, h_tx_m, h_rx_m, time_pct=reliability_pct, location_pct=50.0,
                    situation_pct=confidence_pct, **kwargs)
