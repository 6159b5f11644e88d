"""Run one link through itmlogic 1.2 (a second, independent ITM implementation), as its own
point-to-point script does, with NTIA's input preparation (path height, N_s, ground impedance)."""

from __future__ import annotations

import math

import numpy as np
from itmlogic.misc.qerfi import qerfi
from itmlogic.preparatory_subroutines.qlrpfl import qlrpfl
from itmlogic.statistics.avar import avar


def itmlogic_loss_db(pfl, h_tx_m, h_rx_m, f_mhz=2400.0, polarization=0, epsilon=15.0, sigma_s_per_m=0.005,
                     n0=301.0, climate=6, mdvar=12, time_pct=50.0, location_pct=50.0, situation_pct=50.0):
    n = int(pfl[0])
    p10 = int(0.1 * n)
    z_sys = sum(pfl[i + 2] for i in range(p10, n - p10 + 1)) / (n - 2 * p10 + 1)
    wn = f_mhz / 47.7
    ens = n0 if z_sys == 0 else n0 * math.exp(-z_sys / 9460.0)
    zq = complex(epsilon, 18000.0 * sigma_s_per_m / f_mhz)
    zgnd = np.sqrt(zq - 1)
    if polarization:
        zgnd = zgnd / zq
    prop = {"eps": epsilon, "sgm": sigma_s_per_m, "ipol": polarization, "fmhz": f_mhz, "hg": [h_tx_m, h_rx_m],
            "klim": climate, "ens0": n0, "lvar": 5, "gma": 157e-9, "kwx": 0, "wn": wn, "ens": ens,
            "gme": 157e-9 * (1 - 0.04665 * math.exp(ens / 179.3)), "zgnd": zgnd, "klimx": 0, "mdvarx": mdvar,
            "pfl": [n, float(pfl[1]), *map(float, pfl[2:])]}
    prop = qlrpfl(prop)
    free_space = 8.685890 * math.log(2 * wn * prop["dist"])
    zt, zl, zc = qerfi([time_pct / 100, location_pct / 100, situation_pct / 100])
    excess, _ = avar(zt, zl, zc, prop)
    return free_space + excess
