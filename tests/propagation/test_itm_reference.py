"""ITM against NTIA's published cases (p2p.csv, o_p2ptls.txt, QKPFL), within 0.1 dB."""

import numpy as np
import pytest

from propagation.itm import p2p_loss, p2p_loss_cr

from .itm_cases import p2p_cases, qkpfl_cases, tls_case


@pytest.mark.parametrize("case", p2p_cases(), ids=lambda c: f"{c[0]['f_mhz']:g}MHz")
def test_p2p_csv_cases(case):
    params, pfl, expected = case
    result = p2p_loss([pfl], **params)
    assert abs(result.loss_db[0] - expected) < 0.1


def test_p2p_csv_cases_in_one_batch():
    cases = p2p_cases()
    keys = cases[0][0].keys()
    params = {k: np.array([c[0][k] for c in cases]) for k in keys}
    result = p2p_loss([c[1] for c in cases], **params)
    assert np.max(np.abs(result.loss_db - np.array([c[2] for c in cases]))) < 0.1


def test_tls_case_loss_and_intermediate_values():
    params, pfl, out = tls_case()
    r = p2p_loss([pfl], **params)
    assert abs(r.loss_db[0] - float(out["Basic Transmission Loss"])) < 0.1
    assert abs(r.a_fs_db[0] - float(out["Free Space"])) < 0.1
    assert abs(r.d_m[0] / 1000 - float(out["d__km"])) < 5e-4
    assert abs(r.theta_hzn_rad[0, 0] * 1000 - float(out["theta_hzn_tx"])) < 5e-4
    assert abs(r.theta_hzn_rad[1, 0] * 1000 - float(out["theta_hzn_rx"])) < 5e-4
    assert abs(r.d_hzn_m[0, 0] - float(out["d_hzn_tx__meter"])) < 1.0
    assert abs(r.d_hzn_m[1, 0] - float(out["d_hzn_rx__meter"])) < 1.0
    assert abs(r.h_e_m[0, 0] - float(out["h_e_tx__meter"])) < 0.05
    assert abs(r.h_e_m[1, 0] - float(out["h_e_rx__meter"])) < 0.05
    assert abs(r.n_s[0] - float(out["N_s"])) < 0.05
    assert abs(r.delta_h_m[0] - float(out["delta_h__meter"])) < 0.05
    assert abs(r.a_ref_db[0] - float(out["A_ref__db"])) < 0.05
    assert r.mode[0] == int(out["Mode of Propagation"])
    assert r.warnings[0] == int(out["ITM Warning Flags"], 16)


@pytest.mark.parametrize("case", qkpfl_cases(), ids=["41.5MHz", "573.3MHz"])
def test_qkpfl_quantiles(case):
    f, h_tx, h_rx, pfl, table = case
    keys = sorted(table)
    rel = np.array([k[0] for k in keys])
    conf = np.array([k[1] for k in keys])
    # QKPFL states N_s = 314 directly; NTIA takes N_0 at sea level, reduced by the path height
    r = p2p_loss_cr([pfl] * len(keys), h_tx, h_rx, confidence_pct=conf, reliability_pct=rel, f_mhz=f,
                    polarization=0, epsilon=15.0, sigma_s_per_m=0.005, n0=317.09, climate=5, mdvar=11)
    expected = np.array([table[k] for k in keys])
    assert np.max(np.abs(r.loss_db - expected)) < 0.1
    assert abs(r.n_s[0] - 314.0) < 0.05
