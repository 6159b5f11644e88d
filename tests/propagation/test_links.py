import numpy as np
import pytest

from propagation import LinkInputError, RadioConfig, RadioParameters, analyse_links, p2p_loss
from propagation.itm import free_space_loss_db
from terrain import BUILTIN_BOX, BUILTIN_FRAME, builtin_dem_path, load_terrain, terrain_profiles

BASE = np.array([3750.0, 1450.0, 175.0])


@pytest.fixture(scope="module")
def grid(tmp_path_factory):
    return load_terrain(builtin_dem_path(tmp_path_factory.mktemp("bi")), BUILTIN_FRAME, BUILTIN_BOX, 10.0)


def plan(n=12):
    t = np.linspace(0, 1, n)
    return {"uav1": np.column_stack([3000 + 1100 * t, 1350 + 800 * t, 420 + 0 * t]),
            "uav2": np.column_stack([3000 - 200 * t, 1350 + 500 * t, 320 + 0 * t]),
            "base": BASE}


def test_every_ordered_pair_and_step(grid):
    df = analyse_links(plan(), grid, t_s=np.arange(12) * 5.0)
    assert len(df) == 12 * 3 * 2
    assert set(zip(df.tx, df.rx)) == {(a, b) for a in ("uav1", "uav2", "base") for b in ("uav1", "uav2", "base") if a != b}
    assert df.t_s.max() == 55.0
    assert (df.loss_db >= df.fspl_db - 1e-12).all()
    assert np.allclose(df.loss_db, np.fmax(df.itm_db, df.fspl_db))
    assert np.allclose(df.fspl_db, free_space_loss_db(df.distance_m, 2400.0))


def test_rows_match_a_direct_itm_call(grid):
    df = analyse_links(plan(), grid, RadioConfig(RadioParameters(profile_spacing_m=15.0)))
    row = df[(df.step == 7) & (df.tx == "base") & (df.rx == "uav2")].iloc[0]
    uav2 = plan()["uav2"][7]
    prof = terrain_profiles(grid, BASE[None], uav2[None], 15.0)
    ground = grid.height_at([BASE[0], uav2[0]], [BASE[1], uav2[1]])
    direct = p2p_loss(prof, BASE[2] - ground[0], uav2[2] - ground[1])
    assert row.itm_db == pytest.approx(direct.loss_db[0])
    assert row.h_tx_agl_m == pytest.approx(BASE[2] - ground[0])


def test_both_directions_differ_slightly_but_not_much(grid):
    df = analyse_links(plan(), grid)
    a = df[(df.tx == "uav1") & (df.rx == "base")].itm_db.to_numpy()
    b = df[(df.tx == "base") & (df.rx == "uav1")].itm_db.to_numpy()
    assert np.max(np.abs(a - b)) < 3.0


def test_the_ridge_shadows_a_low_link(grid):
    # behind the ridge, at the waypoints' altitude, the base station is out of sight
    shadowed = {"uav": np.array([2900.0, 1950.0, 300.0]), "base": BASE}
    clear = {"uav": np.array([3750.0, 2000.0, 550.0]), "base": BASE}
    low = analyse_links(shadowed, grid).iloc[0]
    high = analyse_links(clear, grid).iloc[0]
    assert low.itm_db > low.fspl_db + 6.0
    assert low.loss_db - low.fspl_db > high.loss_db - high.fspl_db + 5.0


def test_l_max_per_pair_and_exceedance(grid):
    cfg = RadioConfig(l_max_db=98.0, l_max_pair_db={("uav1", "base"): 80.0})
    df = analyse_links(plan(), grid, cfg)
    pair = df[(df.tx == "uav1") & (df.rx == "base")]
    assert (pair.l_max_db == 80.0).all() and (df[df.tx == "uav2"].l_max_db == 98.0).all()
    assert (df.exceeds_l_max == (df.loss_db > df.l_max_db)).all()
    assert pair.exceeds_l_max.any()


def test_co_located_nodes_use_free_space_only(grid):
    df = analyse_links({"a": np.array([3000.0, 1350.0, 300.0]), "b": np.array([3000.0, 1350.0, 350.0])}, grid)
    assert df.itm_db.isna().all() and np.allclose(df.loss_db, free_space_loss_db(50.0, 2400.0))


def test_bad_positions_name_node_and_step(grid):
    p = plan()
    p["uav2"] = p["uav2"].copy()
    p["uav2"][4, 2] = 10.0
    with pytest.raises(LinkInputError, match=r"node 'uav2' at step 4 is .* above the ground"):
        analyse_links(p, grid)
    with pytest.raises(LinkInputError, match=r"node 'x': positions must be"):
        analyse_links({"x": np.zeros((3, 2)), "base": BASE}, grid)
