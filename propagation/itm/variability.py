"""ITM 1.2.2 variability: time, location and situation quantiles of the loss [Algorithm, Sec 5]."""

from __future__ import annotations

import numpy as np

from . import constants as c
from .attenuation import terrain_roughness_m

# Curve-fit constants per radio climate 1..7 (TN101 Fig 10.13 as fitted in TN101v2 Eqns III.69-70)
_ALL_YEAR = np.array([
    [-9.67, -0.62, 1.26, -9.21, -0.62, -0.39, 3.15],
    [12.7, 9.19, 15.5, 9.05, 9.19, 2.86, 857.9],
    [144.9e3, 228.9e3, 262.6e3, 84.1e3, 228.9e3, 141.7e3, 2222.e3],
    [190.3e3, 205.2e3, 185.2e3, 101.1e3, 205.2e3, 315.9e3, 164.8e3],
    [133.8e3, 143.6e3, 99.8e3, 98.6e3, 143.6e3, 167.4e3, 116.3e3],
])
_SIGMA_MINUS = np.array([
    [2.13, 2.66, 6.11, 1.98, 2.68, 6.86, 8.51],
    [159.5, 7.67, 6.65, 13.11, 7.16, 10.38, 169.8],
    [762.2e3, 100.4e3, 138.2e3, 139.1e3, 93.7e3, 187.8e3, 609.8e3],
    [123.6e3, 172.5e3, 242.2e3, 132.7e3, 186.8e3, 169.6e3, 119.9e3],
    [94.5e3, 136.4e3, 178.6e3, 193.5e3, 133.5e3, 108.9e3, 106.6e3],
])
_SIGMA_PLUS = np.array([
    [2.11, 6.87, 10.08, 3.68, 4.75, 8.58, 8.43],
    [102.3, 15.53, 9.60, 159.3, 8.12, 13.97, 8.19],
    [636.9e3, 138.7e3, 165.3e3, 464.4e3, 93.2e3, 216.0e3, 136.2e3],
    [134.8e3, 143.7e3, 225.7e3, 93.1e3, 135.9e3, 152.0e3, 188.5e3],
    [95.6e3, 98.6e3, 129.7e3, 94.2e3, 113.4e3, 122.7e3, 122.9e3],
])
_C_D = np.array([1.224, 0.801, 1.380, 1.000, 1.224, 1.518, 1.518])
_Z_D = np.array([1.282, 2.161, 1.282, 20.0, 1.282, 1.282, 1.282])
_BF_MINUS = np.array([[1.0, 1.0, 1.0, 1.0, 0.92, 1.0, 1.0], [0.0, 0.0, 0.0, 0.0, 0.25, 0.0, 0.0],
                      [0.0, 0.0, 0.0, 0.0, 1.77, 0.0, 0.0]])
_BF_PLUS = np.array([[1.0, 0.93, 1.0, 0.93, 0.93, 1.0, 1.0], [0.0, 0.31, 0.0, 0.19, 0.31, 0.0, 0.0],
                     [0.0, 2.00, 0.0, 1.79, 2.00, 0.0, 0.0]])


def inverse_ccdf(q):
    """Inverse complementary normal CDF, Abramowitz & Stegun 26.2.23 (|error| < 4.5e-4)."""
    q = np.asarray(q, dtype=float)
    x = np.where(q > 0.5, 1.0 - q, q)
    t = np.sqrt(-2.0 * np.log(x))
    zeta = ((0.010328 * t + 0.802853) * t + 2.515516) / (((0.001308 * t + 0.189269) * t + 1.432788) * t + 1.0)
    out = t - zeta
    return np.where(q > 0.5, -out, out)


def _curve(k, i, d_e):
    c1, c2, x1, x2, x3 = (k[j][i] for j in range(5))
    return (c1 + c2 / (1.0 + ((d_e - x2) / x3) ** 2)) * (d_e / x1) ** 2 / (1.0 + (d_e / x1) ** 2)


def variability_db(time_pct, location_pct, situation_pct, h_e_m, delta_h_m, f_mhz, d_m, a_ref_db,
                   climate, mdvar):
    """Attenuation relative to free space [dB] at the requested quantiles, and warning flags."""
    z_t = inverse_ccdf(time_pct / 100.0)
    z_l = inverse_ccdf(location_pct / 100.0)
    z_s = inverse_ccdf(situation_pct / 100.0)
    i = climate - 1
    wn = f_mhz / 47.7
    d_ex = np.sqrt(2 * c.A_9000_M * h_e_m[0]) + np.sqrt(2 * c.A_9000_M * h_e_m[1]) + (575.7e12 / wn) ** c.THIRD
    d_e = np.where(d_m < d_ex, 130e3 * d_m / d_ex, 130e3 + d_m - d_ex)

    plus20 = mdvar >= 20
    mode = np.where(plus20, mdvar - 20, mdvar)
    sigma_s = np.where(plus20, 0.0, 5.0 + 3.0 * np.exp(-d_e / 100e3))
    plus10 = mode >= 10
    mode = np.where(plus10, mode - 10, mode)
    v_med = _curve(_ALL_YEAR, i, d_e)

    single = mode == c.MDVAR_SINGLE_MESSAGE
    accidental = mode == c.MDVAR_ACCIDENTAL
    mobile = mode == c.MDVAR_MOBILE
    z_t = np.where(single, z_s, z_t)
    z_l = np.where(single | accidental, z_s, np.where(mobile, z_t, z_l))
    warn = np.where((np.abs(z_t) > 3.10) | (np.abs(z_l) > 3.10) | (np.abs(z_s) > 3.10),
                    c.WARN_EXTREME_VARIABILITIES, 0)

    dh_d = terrain_roughness_m(d_m, delta_h_m)
    sigma_l = np.where(plus10, 0.0, 10.0 * wn * dh_d / (wn * dh_d + 13.0))
    y_l = sigma_l * z_l

    q = np.log(0.133 * wn)
    g_minus = _BF_MINUS[0][i] + _BF_MINUS[1][i] / ((_BF_MINUS[2][i] * q) ** 2 + 1.0)
    g_plus = _BF_PLUS[0][i] + _BF_PLUS[1][i] / ((_BF_PLUS[2][i] * q) ** 2 + 1.0)
    sigma_t_minus = _curve(_SIGMA_MINUS, i, d_e) * g_minus
    sigma_t_plus = _curve(_SIGMA_PLUS, i, d_e) * g_plus
    sigma_td = _C_D[i] * sigma_t_plus
    tgtd = (sigma_t_plus - sigma_td) * _Z_D[i]
    with np.errstate(divide="ignore", invalid="ignore"):
        sigma_t = np.where(z_t < 0.0, sigma_t_minus,
                           np.where(z_t <= _Z_D[i], sigma_t_plus, sigma_td + tgtd / z_t))
    y_t = sigma_t * z_t

    y_s_temp = sigma_s ** 2 + y_t ** 2 / (7.8 + z_s ** 2) + y_l ** 2 / (24.0 + z_s ** 2)
    y_r = np.where(single, 0.0, np.where(accidental, y_t,
                                         np.where(mobile, np.sqrt(sigma_t ** 2 + sigma_l ** 2) * z_t, y_t + y_l)))
    y_s = np.where(single, np.sqrt(sigma_t ** 2 + sigma_l ** 2 + y_s_temp) * z_s,
                   np.where(accidental, np.sqrt(sigma_l ** 2 + y_s_temp) * z_s, np.sqrt(y_s_temp) * z_s))
    result = a_ref_db - v_med - y_r - y_s
    result = np.where(result < 0.0, result * (29.0 - result) / (29.0 - 10.0 * result), result)
    return result, warn
