"""Readers of NTIA's published ITM test data (tests/data/itm, see SOURCE.md there)."""

from __future__ import annotations

import csv
from pathlib import Path

DATA = Path(__file__).resolve().parents[1] / "data" / "itm"


def p2p_cases():
    """(parameters, pfl, expected loss dB) for each row of p2p.csv."""
    rows = list(csv.DictReader((DATA / "p2p.csv").open()))
    pfls = [[float(v) for v in line.split(",")] for line in (DATA / "pfls.csv").read_text().splitlines() if line.strip()]
    assert len(rows) == len(pfls)
    cases = []
    for row, pfl in zip(rows, pfls):
        params = dict(h_tx_m=float(row["h_tx__meter"]), h_rx_m=float(row["h_rx__meter"]), f_mhz=float(row["f__mhz"]),
                      polarization=int(row["pol"]), epsilon=float(row["epsilon"]), sigma_s_per_m=float(row["sigma"]),
                      n0=float(row["N_0"]), climate=int(row["climate"]), mdvar=int(row["mdvar"]),
                      time_pct=float(row["time"]), location_pct=float(row["location"]),
                      situation_pct=float(row["situation"]))
        cases.append((params, pfl, float(row["A__db"])))
    return cases


def _key_values(path: Path) -> dict[str, str]:
    out = {}
    for line in path.read_text().splitlines():
        parts = line.replace(",", " ").split()
        if len(parts) >= 2:
            out.setdefault(parts[0], parts[1])
    return out


def tls_case():
    """The i_p2ptls.txt / pfl.txt case: (parameters, pfl, output values of o_p2ptls.txt)."""
    inp = _key_values(DATA / "i_p2ptls.txt")
    params = dict(h_tx_m=float(inp["h_tx__meter"]), h_rx_m=float(inp["h_rx__meter"]), f_mhz=float(inp["f__mhz"]),
                  polarization=int(inp["pol"]), epsilon=float(inp["epsilon"]), sigma_s_per_m=float(inp["sigma"]),
                  n0=float(inp["N_0"]), climate=int(inp["climate"]), mdvar=int(inp["mdvar"]),
                  time_pct=float(inp["time"]), location_pct=float(inp["location"]),
                  situation_pct=float(inp["situation"]))
    pfl = [float(v) for v in (DATA / "pfl.txt").read_text().replace("\n", ",").split(",") if v.strip()]
    out = {}
    for line in (DATA / "o_p2ptls.txt").read_text().splitlines():
        for key in ("Basic Transmission Loss", "Free Space", "d__km", "theta_hzn_tx", "theta_hzn_rx",
                    "d_hzn_tx__meter", "d_hzn_rx__meter", "h_e_tx__meter", "h_e_rx__meter", "N_s",
                    "delta_h__meter", "A_ref__db", "Mode of Propagation", "ITM Warning Flags"):
            if line.startswith(key + " "):
                out[key] = line[len(key):].split()[0]
    return params, pfl, out


def qkpfl_cases():
    """The two QKPFL tests: (f MHz, h_tx m, h_rx m, pfl, {(reliability, confidence): loss dB})."""
    lines = (DATA / "qkpfldat.txt").read_text().splitlines()
    elevations: list[float] = []
    for line in lines[2:]:
        if len(elevations) >= 157:
            break
        elevations += [float(v) for v in line.split()[1:]]
    distance_m = float(lines[0].split()[1]) * 1000.0
    pfl = [156.0, distance_m / 156.0, *elevations]
    answers = (DATA / "qkpflanx.txt").read_text().split("QKPFL TEST")[1:]
    tests = [(41.5, 143.9, 8.5), (573.3, 194.0, 9.1)]
    cases = []
    for (f, h1, h2), text in zip(tests, answers):
        table = {}
        for line in text.splitlines():
            parts = line.split()
            if len(parts) == 4 and all(p.replace(".", "", 1).isdigit() for p in parts):
                rel, *values = map(float, parts)
                for conf, value in zip((50.0, 90.0, 10.0), values):
                    table[(rel, conf)] = value
        assert len(table) == 15
        cases.append((f, h1, h2, pfl, table))
    return cases
