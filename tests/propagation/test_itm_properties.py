"""Physical and structural properties of the ITM port (hypothesis)."""

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from propagation.itm import ItmInputError, constants, free_space_loss_db, p2p_loss

C_MPS = 299_792_458.0


def flat(d_m, n=40, height_m=0.0):
    return [n, d_m / n] + [height_m] * (n + 1)


@given(d=st.floats(10.0, 1e6), f=st.floats(20.0, 20000.0))
def test_free_space_loss_is_the_closed_form(d, f):
    exact = 20 * np.log10(4 * np.pi * d * f * 1e6 / C_MPS)
    assert abs(free_space_loss_db(d, f) - exact) < 0.005


@given(d=st.floats(1000.0, 60e3), f=st.floats(100.0, 10000.0))
@settings(max_examples=30, deadline=None)
def test_result_carries_the_free_space_loss(d, f):
    r = p2p_loss([flat(d)], 50.0, 50.0, f_mhz=f)
    assert r.a_fs_db[0] == pytest.approx(free_space_loss_db(d, f))


def smooth_earth_horizon_m(h1, h2):
    a_e = 1 / (157e-9 * (1 - 0.04665 * np.exp(301 / 179.3)))
    return np.sqrt(2 * h1 * a_e) + np.sqrt(2 * h2 * a_e)


@given(h1=st.floats(10.0, 400.0), h2=st.floats(10.0, 400.0), f=st.floats(100.0, 10000.0),
       u=st.floats(0.0, 1.0), v=st.floats(0.0, 1.0))
@settings(max_examples=80, deadline=None)
def test_on_flat_smooth_earth_loss_grows_with_distance(h1, h2, f, u, v):
    # within the line-of-sight region (ITM's transitions beyond it are not monotonic)
    d_max = 0.9 * smooth_earth_horizon_m(h1, h2)
    d1, d2 = sorted((1000.0 + u * (d_max - 1000.0), 1000.0 + v * (d_max - 1000.0)))
    r = p2p_loss([flat(d1), flat(d2)], h1, h2, f_mhz=f)
    assert r.loss_db[1] >= r.loss_db[0] - 0.01


@given(h1=st.floats(30.0, 400.0), h2=st.floats(30.0, 400.0), d=st.floats(1000.0, 10e3),
       f1=st.floats(100.0, 5000.0), ratio=st.floats(2.0, 20.0))
@settings(max_examples=80, deadline=None)
def test_on_flat_smooth_earth_loss_grows_with_frequency(h1, h2, d, f1, ratio):
    # the two-ray interference makes the loss wobble by ~0.1 dB between nearby frequencies;
    # an octave or more up, it must grow
    f2 = min(f1 * ratio, 10000.0)
    assume(f2 >= 2 * f1)
    r = p2p_loss([flat(d)] * 2, h1, h2, f_mhz=np.array([f1, f2]))
    assert r.loss_db[1] > r.loss_db[0]


@given(st.lists(st.tuples(st.floats(200.0, 80e3), st.integers(1, 300), st.floats(1.0, 500.0),
                          st.floats(1.0, 500.0), st.integers(0, 1000)), min_size=1, max_size=12))
@settings(max_examples=40, deadline=None)
def test_batch_equals_one_by_one(links):
    pfls, h1s, h2s = [], [], []
    for d, n, h1, h2, seed in links:
        rng = np.random.default_rng(seed)
        pfls.append([n, d / n, *rng.uniform(0, 300, n + 1)])
        h1s.append(h1)
        h2s.append(h2)
    batch = p2p_loss(pfls, np.array(h1s), np.array(h2s))
    for k in range(len(links)):
        one = p2p_loss([pfls[k]], h1s[k], h2s[k])
        assert one.loss_db[0] == pytest.approx(batch.loss_db[k], abs=1e-9)
        assert one.warnings[0] == batch.warnings[k] and one.mode[0] == batch.mode[k]


def test_out_of_range_inputs_set_warning_flags_not_errors():
    r = p2p_loss([flat(500.0), flat(5000.0), flat(5000.0), flat(5000.0)], np.array([30, 30, 0.8, 30.0]),
                 30.0, f_mhz=np.array([2400, 30.0, 2400, 2400]))
    assert r.warnings[0] & constants.WARN_PATH_DISTANCE_TOO_SMALL_2
    assert r.warnings[1] & constants.WARN_FREQUENCY
    assert r.warnings[2] & constants.WARN_TX_TERMINAL_HEIGHT
    assert np.all(np.isfinite(r.loss_db))


@pytest.mark.parametrize("kwargs, message", [
    (dict(f_mhz=np.array([2400.0, 25000.0])), r"link 1: f_mhz = 25000.0 MHz is outside 20 MHz-20 GHz"),
    (dict(h_tx_m=np.array([10.0, 0.1])), r"link 1: h_tx_m = 0.1"),
    (dict(climate=9), r"link 0: climate = 9"),
    (dict(time_pct=100.0), r"time_pct = 100.0"),
    (dict(n0=100.0), r"n0 = 100.0"),
])
def test_invalid_inputs_name_the_link_and_value(kwargs, message):
    args = dict(h_tx_m=10.0, h_rx_m=10.0)
    args.update(kwargs)
    with pytest.raises(ItmInputError, match=message):
        p2p_loss([flat(3000.0), flat(4000.0)], **args)


def test_invalid_profiles_name_the_link():
    with pytest.raises(ItmInputError, match=r"link 1: profile spacing -5.0 m must be positive"):
        p2p_loss([flat(3000.0), [4, -5.0, 0, 0, 0, 0, 0]], 10.0, 10.0)
    with pytest.raises(ItmInputError, match=r"link 0: terrain profile holds a non-finite elevation"):
        p2p_loss([[2, 100.0, 0.0, float("nan"), 0.0]], 10.0, 10.0)
    with pytest.raises(ItmInputError, match=r"link 0: pfl\[0\] = 3 intervals needs 4 elevations"):
        p2p_loss([[3, 100.0, 0.0, 1.0, 0.0]], 10.0, 10.0)


def test_large_batches_are_chunked_without_changing_results(monkeypatch):
    import propagation.itm as itm

    rng = np.random.default_rng(4)
    pfls = [[n, 5000.0 / n, *rng.uniform(0, 200, n + 1)] for n in rng.integers(5, 80, 37)]
    whole = p2p_loss(pfls, 30.0, 20.0)
    monkeypatch.setattr(itm, "_CHUNK", 8)
    chunked = p2p_loss(pfls, 30.0, 20.0)
    assert np.array_equal(whole.loss_db, chunked.loss_db)
    assert np.array_equal(whole.h_e_m, chunked.h_e_m)
    bad = pfls[:30] + [[4, 100.0, 0, 0, 0, 0, 0]] + pfls[31:]
    with pytest.raises(ItmInputError, match=r"link 30: h_tx_m"):
        p2p_loss(bad, np.r_[np.full(30, 30.0), 0.1, np.full(6, 30.0)], 20.0)
