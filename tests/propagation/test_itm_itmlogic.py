"""ITM against itmlogic on 200 random profiles (flat, ridged, rolling; 0.2-60 km; 100-400 m antennas).

itmlogic takes the second-to-last elevation for the receiver's effective height on line-of-sight
paths (a documented bug, see tests/data/itm/README.md); the profiles here end on a flat last interval,
where that bug has no effect.
"""

import numpy as np

from propagation.itm import p2p_loss

from .itmlogic_harness import itmlogic_loss_db


def random_links(n, seed=11, d_range_m=(200.0, 60e3), h_range_m=(100.0, 400.0)):
    rng = np.random.default_rng(seed)
    links = []
    for k in range(n):
        d = rng.uniform(*d_range_m)
        points = int(rng.integers(20, 600))
        x = np.linspace(0, d, points + 1)
        kind = k % 3
        base = rng.uniform(0, 500)
        if kind == 0:
            elev = base + 0 * x
        elif kind == 1:
            centre, width, height = rng.uniform(0.2, 0.8) * d, rng.uniform(0.02, 0.2) * d, rng.uniform(20, 400)
            elev = base + height * np.exp(-((x - centre) / width) ** 2)
        else:
            elev = base + sum(rng.uniform(5, 80) * np.sin(2 * np.pi * x / rng.uniform(0.05, 1.0) / d + rng.uniform(0, 6))
                              for _ in range(3))
        elev[-1] = elev[-2]
        links.append(dict(pfl=[points, d / points, *elev], h_tx_m=rng.uniform(*h_range_m), h_rx_m=rng.uniform(*h_range_m),
                          f_mhz=float(rng.choice([150.0, 450.0, 900.0, 2400.0, 5800.0])),
                          polarization=int(rng.integers(0, 2)), climate=int(rng.integers(1, 8)),
                          mdvar=int(rng.choice([1, 2, 3, 11, 12, 13])), time_pct=rng.uniform(5, 95),
                          location_pct=rng.uniform(5, 95), situation_pct=rng.uniform(5, 95)))
    return links


def compare(links):
    keys = [k for k in links[0] if k != "pfl"]
    ours = p2p_loss([link["pfl"] for link in links], **{k: np.array([link[k] for link in links]) for k in keys})
    theirs = np.array([itmlogic_loss_db(**link) for link in links])
    diff = np.abs(ours.loss_db - theirs)
    worst = int(np.argmax(diff))
    assert diff[worst] < 0.1, f"link {worst}: ours {ours.loss_db[worst]:.3f} dB, itmlogic {theirs[worst]:.3f} dB"
    return ours


def test_agrees_with_itmlogic_on_200_random_links():
    compare(random_links(200))


def test_agrees_with_itmlogic_beyond_line_of_sight():
    # low antennas on long paths: diffraction and troposcatter
    ours = compare(random_links(60, seed=5, d_range_m=(30e3, 300e3), h_range_m=(5.0, 40.0)))
    assert {2, 3} <= set(np.unique(ours.mode).tolist())
