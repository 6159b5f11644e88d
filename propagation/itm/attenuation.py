"""The reference attenuation of ITM 1.2.2 (LongleyRice and its parts), vectorised over links.

Line-of-sight, diffraction (knife edge + Vogler's smooth-earth, weighted with terrain clutter) and
troposcatter regions, following [ERL 79-ITS 67] (Longley & Rice 1968), Hufford's [Algorithm] and
NBS TN101, as NTIA's routines of the same names do. All arrays are (n,) unless noted.
"""

from __future__ import annotations

import numpy as np

from . import constants as c


def free_space_loss_db(d_m, f_mhz):
    """Free-space basic transmission loss [dB]: 32.45 + 20 log10(f MHz) + 20 log10(d km)."""
    return 32.45 + 20.0 * np.log10(f_mhz) + 20.0 * np.log10(np.asarray(d_m) / 1000.0)


def terrain_roughness_m(d_m, delta_h_m):
    """delta_h(d) [ERL 79-ITS 67, Eqn 3]."""
    return delta_h_m * (1.0 - 0.8 * np.exp(-d_m / 50e3))


def sigma_h_m(delta_h_m):
    """RMS terrain deviation within the first Fresnel zone [ERL 79-ITS 67, Eqn 3.6a]."""
    return 0.78 * delta_h_m * np.exp(-0.5 * delta_h_m ** 0.25)


def _fresnel_db(v2):
    """Knife-edge loss A(v, 0) from v^2 [TN101v2, Eqn III.24b-c]."""
    return np.where(v2 < 5.76, 6.02 + 9.11 * np.sqrt(np.maximum(v2, 0.0)) - 1.27 * v2,
                    12.953 + 10.0 * np.log10(np.maximum(v2, 1e-300)))


def knife_edge_db(d_m, f_mhz, a_e_m, theta_los, d_hzn_m):
    d_ml = d_hzn_m[0] + d_hzn_m[1]
    theta_nlos = d_m / a_e_m - theta_los
    d_nlos = d_m - d_ml
    k = 0.0795775 * (f_mhz / 47.7) * theta_nlos ** 2
    v1 = k * d_hzn_m[0] * d_nlos / (d_nlos + d_hzn_m[0])
    v2 = k * d_hzn_m[1] * d_nlos / (d_nlos + d_hzn_m[1])
    return _fresnel_db(v1) + _fresnel_db(v2)


def _height_gain_db(x_km, k):
    """Vogler's height-gain function F(x, K) [dB]."""
    w = -np.log(k)
    small = (k < 1e-5) | (x_km * w ** 3 > 5495.0)
    low = np.where(small, np.where(x_km > 1.0, 17.372 * np.log(x_km), 0.0) - 117.0,
                   2.5e-5 * x_km ** 2 / k - 8.686 * w - 15.0)
    high = 0.05751 * x_km - 4.343 * np.log(x_km)
    blend = 0.0134 * x_km * np.exp(-0.005 * x_km)
    high = np.where(x_km < 2000.0, (1.0 - blend) * high + blend * (17.372 * np.log(x_km) - 117.0), high)
    return np.where(x_km < 200.0, low, high)


def smooth_earth_db(d_m, f_mhz, a_e_m, theta_los, d_hzn_m, h_e_m, z_g):
    """Vogler's three-radii smooth-earth diffraction loss [dB] [Algorithm, Eqn 4.20]."""
    theta_nlos = d_m / a_e_m - theta_los
    d_ml = d_hzn_m[0] + d_hzn_m[1]
    radii = np.stack([(d_m - d_ml) / (d_m / a_e_m - theta_los), 0.5 * d_hzn_m[0] ** 2 / h_e_m[0],
                      0.5 * d_hzn_m[1] ** 2 / h_e_m[1]])
    d_km = np.stack([radii[0] * theta_nlos / 1000.0, d_hzn_m[0] / 1000.0, d_hzn_m[1] / 1000.0])
    c0 = ((4.0 / 3.0) * c.A_0_M / radii) ** c.THIRD
    k = 0.017778 * c0 * f_mhz ** (-c.THIRD) / np.abs(z_g)
    b0 = 1.607 - k
    x1 = b0[1] * c0[1] ** 2 * f_mhz ** c.THIRD * d_km[1]
    x2 = b0[2] * c0[2] ** 2 * f_mhz ** c.THIRD * d_km[2]
    x0 = b0[0] * c0[0] ** 2 * f_mhz ** c.THIRD * d_km[0] + x1 + x2
    g = 0.05751 * x0 - 10.0 * np.log10(x0)
    return g - _height_gain_db(x1, k[1]) - _height_gain_db(x2, k[2]) - 20.0


def diffraction_db(d_m, d_hzn_m, h_e_m, z_g, a_e_m, delta_h_m, h_m, theta_los, d_sml_m, f_mhz):
    """Diffraction loss [dB]: knife edge and smooth earth weighted by roughness, plus clutter
    [ERL 79-ITS 67, Eqns 3.23, 3.38c]; point-to-point mode (C = 10)."""
    a_k = knife_edge_db(d_m, f_mhz, a_e_m, theta_los, d_hzn_m)
    a_se = smooth_earth_db(d_m, f_mhz, a_e_m, theta_los, d_hzn_m, h_e_m, z_g)
    sigma = sigma_h_m(terrain_roughness_m(d_sml_m, delta_h_m))
    a_fo = np.minimum(15.0, 5.0 * np.log10(1.0 + 1e-5 * h_m[0] * h_m[1] * f_mhz * sigma))
    dh_d = terrain_roughness_m(d_m, delta_h_m)
    q = h_m[0] * h_m[1]
    qk = h_e_m[0] * h_e_m[1] - q
    q = q + 10.0
    term = np.sqrt(1.0 + qk / q)
    d_ml = d_hzn_m[0] + d_hzn_m[1]
    q = (term + (-theta_los * a_e_m + d_ml) / d_m) * np.minimum(dh_d * f_mhz / 47.7, 6283.2)
    w = 25.1 / (25.1 + np.sqrt(q))
    return w * a_se + (1.0 - w) * a_k + a_fo


def line_of_sight_db(d_m, h_e_m, z_g, delta_h_m, m_d, a_d0, d_sml_m, f_mhz):
    """Two-ray loss blended with the extended diffraction line [Algorithm, Eqns 4.46-4.50]."""
    sigma = sigma_h_m(terrain_roughness_m(d_m, delta_h_m))
    wn = f_mhz / 47.7
    hsum = h_e_m[0] + h_e_m[1]
    sin_psi = hsum / np.sqrt(d_m ** 2 + hsum ** 2)
    r_e = (sin_psi - z_g) / (sin_psi + z_g) * np.exp(-np.minimum(10.0, wn * sigma * sin_psi))
    q = r_e.real ** 2 + r_e.imag ** 2
    r_e = np.where((q < 0.25) | (q < sin_psi), r_e * np.sqrt(sin_psi / q), r_e)
    delta_phi = wn * 2.0 * h_e_m[0] * h_e_m[1] / d_m
    delta_phi = np.where(delta_phi > np.pi / 2.0, np.pi - (np.pi / 2.0) ** 2 / delta_phi, delta_phi)
    rr = np.cos(delta_phi) - 1j * np.sin(delta_phi) + r_e
    a_t = -10.0 * np.log10(rr.real ** 2 + rr.imag ** 2)
    a_d = m_d * d_m + a_d0
    w = 1.0 / (1.0 + f_mhz * delta_h_m / np.maximum(10e3, d_sml_m))
    return w * a_t + (1.0 - w) * a_d


def _f_function_db(td):
    """F(theta d) of the troposcatter loss [Algorithm, 6.9]."""
    i = np.where(td <= 10e3, 0, np.where(td <= 70e3, 1, 2))
    a = np.array([133.4, 104.6, 71.8])[i]
    b = np.array([0.332e-3, 0.212e-3, 0.157e-3])[i]
    cc = np.array([-10.0, -2.5, 5.0])[i]
    return a + b * td + cc * np.log10(td)


def _h0_curve_db(j, r):
    a = np.array([25.0, 80.0, 177.0, 395.0, 705.0])[j]
    b = np.array([24.0, 45.0, 68.0, 80.0, 105.0])[j]
    return 10.0 * np.log10(1.0 + a * (1.0 / r) ** 4 + b * (1.0 / r) ** 2)


def _h0_function_db(r, eta_s):
    """Troposcatter frequency gain H_0 [TN101v1, Ch 9.2], interpolated between eta_s curves."""
    eta = np.clip(eta_s, 1.0, 5.0)
    i = np.floor(eta).astype(np.int64)
    q = eta - i
    result = _h0_curve_db(i - 1, r)
    nxt = _h0_curve_db(np.minimum(i, 4), r)
    return np.where(q != 0.0, (1.0 - q) * result + q * nxt, result)


def _troposcatter_h0(d_m, theta_hzn, d_hzn_m, h_e_m, a_e_m, n_s, f_mhz):
    """H_0 [dB] at distance d, and whether the scatter loss is undefined there (r_1, r_2 < 0.2)."""
    wn = f_mhz / 47.7
    ad = d_hzn_m[0] - d_hzn_m[1]
    rr = h_e_m[1] / h_e_m[0]
    flip = ad < 0.0
    ad = np.where(flip, -ad, ad)
    rr = np.where(flip, 1.0 / rr, rr)
    theta = theta_hzn[0] + theta_hzn[1] + d_m / a_e_m
    r1 = 2.0 * wn * theta * h_e_m[0]
    r2 = 2.0 * wn * theta * h_e_m[1]
    undefined = (r1 < 0.2) & (r2 < 0.2)
    s = (d_m - ad) / (d_m + ad)
    q = np.minimum(np.maximum(0.1, rr / s), 10.0)
    s = np.maximum(0.1, s)
    h0_m = (d_m - ad) * (d_m + ad) * theta * 0.25 / d_m
    eta_s = (h0_m / 1.7556e3) * (1.0 + (0.031 - n_s * 2.32e-3 + n_s ** 2 * 5.67e-6)
                                 * np.exp(-np.minimum(1.7, h0_m / 8.0e3) ** 6))
    h00 = (_h0_function_db(r1, eta_s) + _h0_function_db(r2, eta_s)) / 2.0
    delta = np.minimum(h00, 6.0 * (0.6 - np.log10(np.maximum(eta_s, 1.0))) * np.log10(s) * np.log10(q))
    h0 = np.maximum(h00 + delta, 0.0)
    small = (1.0 - eta_s) * 10.0 * np.log10(((1.0 + c.SQRT2 / r1) * (1.0 + c.SQRT2 / r2)) ** 2
                                            * (r1 + r2) / (r1 + r2 + 2.0 * c.SQRT2))
    h0 = np.where(eta_s < 1.0, eta_s * h0 + small, h0)
    return h0, undefined


def _troposcatter_db(d_m, a_e_m, theta_los, n_s, f_mhz, h0):
    th = d_m / a_e_m - theta_los
    wn = f_mhz / 47.7
    return (_f_function_db(th * d_m) + 10.0 * np.log10(wn * 47.7 * th ** 4)
            - 0.1 * (n_s - 301.0) * np.exp(-th * d_m / 40e3) + h0)


def troposcatter_pair_db(d5_m, d6_m, theta_hzn, d_hzn_m, h_e_m, a_e_m, n_s, f_mhz, theta_los):
    """Troposcatter losses at d_6 then d_5, carrying H_0 from d_6 to d_5 as ITM does [Algorithm, p 12]."""
    h0_6, undef_6 = _troposcatter_h0(d6_m, theta_hzn, d_hzn_m, h_e_m, a_e_m, n_s, f_mhz)
    a6 = np.where(undef_6, 1001.0, _troposcatter_db(d6_m, a_e_m, theta_los, n_s, f_mhz, h0_6))
    carried = np.where(undef_6, -1.0, h0_6)
    h0_5, undef_5 = _troposcatter_h0(d5_m, theta_hzn, d_hzn_m, h_e_m, a_e_m, n_s, f_mhz)
    h0_5 = np.where((h0_5 > 15.0) & (carried >= 0.0), carried, h0_5)
    short_circuit = carried > 15.0
    h0_5 = np.where(short_circuit, carried, h0_5)
    a5 = np.where(undef_5 & ~short_circuit, 1001.0, _troposcatter_db(d5_m, a_e_m, theta_los, n_s, f_mhz, h0_5))
    return a5, a6


def reference_attenuation(geo, f_mhz, z_g, gamma_e, n_s, h_m):
    """A_ref [dB], propagation mode and warning flags of every link (LongleyRice, P2P mode).

    Returns (a_ref_db, mode, warnings, error_code), error_code 0 where the link is valid.
    """
    d = geo.d_m
    theta_hzn, d_hzn, h_e, delta_h = geo.theta_hzn, geo.d_hzn_m, geo.h_e_m, geo.delta_h_m
    a_e = 1.0 / gamma_e
    d_hzn_s = np.sqrt(2.0 * h_e * a_e)
    d_sml = d_hzn_s[0] + d_hzn_s[1]
    d_ml = d_hzn[0] + d_hzn[1]
    theta_los = -np.maximum(theta_hzn[0] + theta_hzn[1], -d_ml / a_e)

    warn = np.zeros(len(d), dtype=np.int64)
    warn |= np.where(np.abs(theta_hzn[0]) > 200e-3, c.WARN_TX_HORIZON_ANGLE, 0)
    warn |= np.where(np.abs(theta_hzn[1]) > 200e-3, c.WARN_RX_HORIZON_ANGLE, 0)
    warn |= np.where(d_hzn[0] < 0.1 * d_hzn_s[0], c.WARN_TX_HORIZON_DISTANCE_1, 0)
    warn |= np.where(d_hzn[1] < 0.1 * d_hzn_s[1], c.WARN_RX_HORIZON_DISTANCE_1, 0)
    warn |= np.where(d_hzn[0] > 3.0 * d_hzn_s[0], c.WARN_TX_HORIZON_DISTANCE_2, 0)
    warn |= np.where(d_hzn[1] > 3.0 * d_hzn_s[1], c.WARN_RX_HORIZON_DISTANCE_2, 0)
    warn |= np.where(n_s < 250, c.WARN_SURFACE_REFRACTIVITY, 0)
    error = np.zeros(len(d), dtype=np.int64)
    error = np.where(n_s < 150, 1021, np.where(n_s > 400, 1022, error))
    error = np.where((error == 0) & ((a_e < 4000000) | (a_e > 13333333)), 1016, error)
    error = np.where((error == 0) & (z_g.real <= np.abs(z_g.imag)), 1013, error)

    scale = (a_e ** 2 / f_mhz) ** c.THIRD
    d3 = np.maximum(d_sml, d_ml + 5.0 * scale)
    d4 = d3 + 10.0 * scale
    a3 = diffraction_db(d3, d_hzn, h_e, z_g, a_e, delta_h, h_m, theta_los, d_sml, f_mhz)
    a4 = diffraction_db(d4, d_hzn, h_e, z_g, a_e, delta_h, h_m, theta_los, d_sml, f_mhz)
    m_d = (a4 - a3) / (d4 - d3)
    a_d0 = a3 - m_d * d3

    d_min = np.abs(h_e[0] - h_e[1]) / 200e-3
    warn |= np.where(d < d_min, c.WARN_PATH_DISTANCE_TOO_SMALL_1, 0)
    warn |= np.where(d < 1e3, c.WARN_PATH_DISTANCE_TOO_SMALL_2, 0)
    warn |= np.where(d > 1000e3, c.WARN_PATH_DISTANCE_TOO_BIG_1, 0)
    warn |= np.where(d > 2000e3, c.WARN_PATH_DISTANCE_TOO_BIG_2, 0)

    # line-of-sight region [ERL 79-ITS 67, Eqns 3.16-3.21]
    a_sml = d_sml * m_d + a_d0
    d0 = 0.04 * f_mhz * h_e[0] * h_e[1]
    positive = a_d0 >= 0.0
    d0 = np.where(positive, np.minimum(d0, 0.5 * d_ml), d0)
    with np.errstate(divide="ignore", invalid="ignore"):
        d1 = np.where(positive, d0 + 0.25 * (d_ml - d0), np.maximum(-a_d0 / m_d, 0.25 * d_ml))
    a1 = line_of_sight_db(d1, h_e, z_g, delta_h, m_d, a_d0, d_sml, f_mhz)
    use_d0 = d0 < d1
    a0 = line_of_sight_db(np.where(use_d0, d0, d1), h_e, z_g, delta_h, m_d, a_d0, d_sml, f_mhz)
    with np.errstate(divide="ignore", invalid="ignore"):
        q = np.log(d_sml / d0)
        k2 = np.maximum(0.0, ((d_sml - d0) * (a1 - a0) - (d1 - d0) * (a_sml - a0))
                        / ((d_sml - d0) * np.log(d1 / d0) - (d1 - d0) * q))
        flag = use_d0 & ((a_d0 > 0.0) | (k2 > 0.0))
        k1 = (a_sml - a0 - k2 * q) / (d_sml - d0)
        negative_k1 = flag & (k1 < 0.0)
        k1 = np.where(negative_k1, 0.0, k1)
        k2 = np.where(negative_k1, np.maximum(a_sml - a0, 0.0) / q, k2)
        k1 = np.where(negative_k1 & (k2 == 0.0), m_d, k1)
        k1_plain = np.maximum(a_sml - a1, 0.0) / (d_sml - d1)
        k1_plain = np.where(k1_plain == 0.0, m_d, k1_plain)
        k1 = np.where(flag, k1, k1_plain)
        k2 = np.where(flag, k2, 0.0)
        a_o = a_sml - k1 * d_sml - k2 * np.log(d_sml)
        a_los = a_o + k1 * d + k2 * np.log(d)

        # trans-horizon: diffraction or troposcatter
        d5 = d_ml + 200e3
        d6 = d_ml + 400e3
        a5, a6 = troposcatter_pair_db(d5, d6, theta_hzn, d_hzn, h_e, a_e, n_s, f_mhz, theta_los)
        real = a5 < 1000.0
        m_s = np.where(real, (a6 - a5) / 200e3, m_d)
        d_x = np.where(real, np.maximum(np.maximum(d_sml, d_ml + 1.088 * scale * np.log(f_mhz)),
                                        (a5 - a_d0 - m_s * d5) / (m_d - m_s)), 10e6)
        a_s0 = np.where(real, (m_d - m_s) * d_x + a_d0, a_d0)
    scatter = d > d_x
    a_th = np.where(scatter, m_s * d + a_s0, m_d * d + a_d0)
    in_los = d < d_sml
    a_ref = np.maximum(np.where(in_los, a_los, a_th), 0.0)
    mode = np.where(in_los, c.MODE_LINE_OF_SIGHT, np.where(scatter, c.MODE_TROPOSCATTER, c.MODE_DIFFRACTION))
    return a_ref, mode, warn, error
