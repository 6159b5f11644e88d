"""The built-in terrain: deterministic, a real GeoTIFF, and fit for the paper's Tables 1-2."""

import numpy as np
import pytest
import rasterio

from propagation import RadioConfig, analyse_links
from propagation.itm import free_space_loss_db
from terrain import BUILTIN_BOX, BUILTIN_FRAME, build_tin, builtin_dem_path, load_terrain, write_builtin_dem
from terrain.builtin import RELIEFS
from terrain.spectral import SpectralNoise

# Table 1 (tasks W1-W5) and Table 2 (initial positions) of the paper, ENU [m]
WAYPOINTS = [(4100, 2150, 200), (4000, 2250, 200), (3900, 2350, 200), (2800, 1850, 300), (2900, 1950, 300),
             (3000, 2050, 300), (3500, 1000, 250), (4000, 1200, 250), (4000, 1300, 250), (4000, 1400, 250),
             (4000, 1500, 250), (3000, 1450, 250)]
INITIAL = [(3000, 1350, 225), (3000, 1350, 300)]
BASE = (3750, 1450, 175)
D_TIN_M = 100.0


@pytest.fixture(scope="module")
def grids(tmp_path_factory):
    """Every built-in terrain's grid by name."""
    directory = tmp_path_factory.mktemp("builtin")
    return {name: load_terrain(builtin_dem_path(directory, name=name), BUILTIN_FRAME, BUILTIN_BOX, 10.0)
            for name in RELIEFS}


@pytest.fixture(scope="module")
def grid(grids):
    return grids["builtin"]


def test_deterministic_and_seeded(tmp_path):
    a = write_builtin_dem(tmp_path / "a.tif")
    b = write_builtin_dem(tmp_path / "b.tif")
    c = write_builtin_dem(tmp_path / "c.tif", seed=7)
    with rasterio.open(a) as ra, rasterio.open(b) as rb, rasterio.open(c) as rc:
        assert ra.crs.to_epsg() == 32632
        assert np.array_equal(ra.read(1), rb.read(1))
        assert not np.array_equal(ra.read(1), rc.read(1))


def test_builtin_path_is_reused(tmp_path):
    first = builtin_dem_path(tmp_path)
    mtime = first.stat().st_mtime_ns
    assert builtin_dem_path(tmp_path) == first and first.stat().st_mtime_ns == mtime


#: the least budget of tin_budget.TIN_BUDGETS at which Tables 1-2 clear each terrain's TIN: 32 on the
#: default terrain; the older versions' knoll needs 48 since the lift takes the least largest lift
LEAST_BUDGET = {"builtin": 32, "builtin:v2": 48, "builtin:headland": 48}


@pytest.mark.parametrize("name", sorted(RELIEFS))
@pytest.mark.parametrize("more", [0, 32])
def test_tables_1_2_are_feasible_over_the_conservative_tin(grids, name, more):
    grid = grids[name]
    budget = LEAST_BUDGET[name] + more
    tin = build_tin(grid, max_error_m=1.0, max_triangles=budget)
    points = np.array(WAYPOINTS + INITIAL, dtype=float)
    clearance = points[:, 2] - tin.height_at(points[:, 0], points[:, 1])
    assert clearance.min() >= D_TIN_M, f"waypoint clearance over the TIN {clearance.min():.1f} m < d_TIN"
    assert (points[:, 2] - grid.height_at(points[:, 0], points[:, 1])).min() >= D_TIN_M


def test_relief_matters(grid):
    # flying from W2 to W1 crosses a ridge higher than 250 m: the UAV must climb above 350 m
    t = np.linspace(0, 1, 300)
    a, b = np.array(WAYPOINTS[5][:2]), np.array(WAYPOINTS[0][:2])
    ridge = grid.height_at(a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])).max()
    assert ridge > 250
    # and the ridge blocks the line of sight from the base station to a UAV over W2
    w = np.array(WAYPOINTS[4], dtype=float)
    base = np.array(BASE, dtype=float)
    line = base[None] + t[:, None] * (w - base)[None]
    assert np.max(grid.height_at(line[:, 0], line[:, 1]) - line[:, 2]) > 0
    assert grid.z_m.min() > 0 and grid.z_m.max() < 450


def test_spectral_noise_has_the_spectral_exponent_it_is_given():
    # radially averaged power of the synthesised lattice falls as k^-beta inside the kept band
    for beta in (2.6, 3.2):
        noise = SpectralNoise(seed=3, x0_m=0.0, y0_m=0.0, size_m=5120.0, cell_m=20.0, beta=beta,
                              longest_m=2000.0, shortest_m=60.0)
        field = noise.lattice()
        assert abs(field.std() - 1.0) < 1e-9
        power = np.abs(np.fft.fft2(field)) ** 2
        k = np.fft.fftfreq(field.shape[0], d=20.0)
        kk = np.hypot(*np.meshgrid(k, k))
        edges = np.geomspace(1 / 1500.0, 1 / 80.0, 12)
        centres, means = [], []
        for lo, hi in zip(edges[:-1], edges[1:]):
            ring = (kk >= lo) & (kk < hi)
            centres.append(np.sqrt(lo * hi))
            means.append(power[ring].mean())
        slope = np.polyfit(np.log(centres), np.log(means), 1)[0]
        assert slope == pytest.approx(-beta, abs=0.25)


def test_the_valley_floor_is_smooth_and_the_walls_rough(grid):
    # the roughness grows with height above the floor: second differences on the floor are small
    z = grid.z_m
    curvature = np.abs(z[2:, 1:-1] + z[:-2, 1:-1] + z[1:-1, 2:] + z[1:-1, :-2] - 4 * z[1:-1, 1:-1])
    low = z[1:-1, 1:-1] < 60.0
    high = z[1:-1, 1:-1] > 150.0
    assert low.any() and high.any()
    assert np.median(curvature[high]) > 1.5 * np.median(curvature[low])


def _ground_m(grid, x_m, y_m):
    return grid.height_at(np.atleast_1d(np.asarray(x_m, dtype=float)), np.atleast_1d(np.asarray(y_m, dtype=float)))


def test_the_headland_variant_raises_the_ground_under_the_base_and_nothing_far_from_it(grids, tmp_path):
    plain, hilltop = grids["builtin:v2"], grids["builtin:headland"]  # the variant of version 2
    mast_plain = BASE[2] - _ground_m(plain, *BASE[:2])[0]
    mast_hilltop = BASE[2] - _ground_m(hilltop, *BASE[:2])[0]
    assert mast_plain > 60.0 and 3.0 < mast_hilltop < 25.0  # a tall mast on a low rise / a short one on a plateau
    x, y = np.meshgrid(plain.x_m, plain.y_m)
    far = np.hypot(x - BASE[0], y - BASE[1]) > 700.0
    assert np.allclose(plain.z_m[far], hilltop.z_m[far], atol=0.5)
    near = np.hypot(x - BASE[0], y - BASE[1]) < 150.0
    assert (hilltop.z_m[near] - plain.z_m[near]).mean() > 50.0  # a plateau, not a spike under the mast
    path = builtin_dem_path(tmp_path, name="builtin:headland")
    with rasterio.open(path) as src:
        assert src.tags()["DTNPLAN_SYNTHETIC"].startswith("builtin:headland seed=")
    assert path != builtin_dem_path(tmp_path)
    with pytest.raises(ValueError, match=r"unknown built-in terrain 'builtin:alps'; known: builtin, builtin:v2, builtin:headland"):
        builtin_dem_path(tmp_path, name="builtin:alps")


def _shadowed_shares(grids, altitude_m, names=("builtin:v2", "builtin:headland")):
    """Per terrain of ``names``, the share of the positions at ``altitude_m`` 150-750 m from the base (50 m lattice,
    at least d_TIN above the ground of every terrain) whose link to the base exceeds L_max = 98 dB (ITM)."""
    x, y = np.meshgrid(np.arange(2800.0, 4201.0, 50.0), np.arange(700.0, 2501.0, 50.0))
    x, y = x.ravel(), y.ravel()
    ring = np.hypot(x - BASE[0], y - BASE[1])
    keep = (ring > 150.0) & (ring < 750.0)
    grids = {name: grids[name] for name in names}
    for grid in grids.values():
        keep &= altitude_m - _ground_m(grid, x, y) >= D_TIN_M
    points = np.column_stack([x[keep], y[keep], np.full(keep.sum(), altitude_m)])
    shares = {}
    for name, grid in grids.items():
        links = analyse_links({"uav": points, "base": np.array(BASE, dtype=float)}, grid, RadioConfig(l_max_db=98.0))
        shares[name] = float(links[links.tx == "uav"].exceeds_l_max.mean())
    return shares


def test_the_headland_variant_shadows_more_of_the_links_to_the_base(grids):
    # the mast of about 11 m sees less past the plateau's rough edge, the knoll and the ridge's foot:
    # measured 4.1 % -> 8.1 % of the positions at 200 m, 8.3 % -> 11.3 % at 250 m
    low, mid = _shadowed_shares(grids, 200.0), _shadowed_shares(grids, 250.0)
    assert 0.02 < low["builtin:v2"] and low["builtin:headland"] > 1.5 * low["builtin:v2"]
    assert mid["builtin:headland"] > mid["builtin:v2"] + 0.02
    # a UAV north of the base, near W1: a free-space link over the plain terrain, 2.5 dB over L_max here
    uav = np.array([[3728.0, 2163.0, 275.0]])
    loss = {name: analyse_links({"uav": uav, "base": np.array(BASE, dtype=float)}, grids[name],
                                RadioConfig(l_max_db=98.0)).query("tx == 'uav'").loss_db.iloc[0]
            for name in RELIEFS}
    assert loss["builtin:v2"] < 98.0 < loss["builtin:headland"] - 1.0


def test_version_3_s_knoll_shadows_the_west_from_the_base_and_changes_nothing_far_from_the_knolls(grids):
    plain, knoll = grids["builtin:v2"], grids["builtin"]
    x, y = np.meshgrid(plain.x_m, plain.y_m)
    far = (np.hypot(x - 3380.0, y - 1480.0) > 700.0) & (np.hypot(x - 3520.0, y - 1420.0) > 700.0)
    assert np.allclose(plain.z_m[far], knoll.z_m[far], atol=0.5)
    top = _ground_m(knoll, 3520.0, 1420.0)[0]
    assert 250.0 < top < 320.0 and top - _ground_m(plain, 3520.0, 1420.0)[0] > 40.0  # the knoll moved, not grown
    assert abs(_ground_m(knoll, *BASE[:2])[0] - _ground_m(plain, *BASE[:2])[0]) < 20.0  # the mast stays tall
    # a UAV relaying from the start area's side at cruise altitude, 510-620 m west-south-west of the
    # base: a clear link over version 2, deep in the knoll's shadow on version 3
    west = np.array([[3167.0, 1311.0, 333.0], [3209.0, 1301.0, 319.0], [3251.0, 1292.0, 304.0]])
    # and one east of the base, over W4: the knoll is behind the mast and changes nothing
    east = np.array([[4000.0, 1300.0, 250.0]])
    for points, shadowed in ((west, True), (east, False)):
        loss = {name: analyse_links({"uav": points, "base": np.array(BASE, dtype=float)}, grids[name],
                                    RadioConfig(l_max_db=98.0)).query("tx == 'uav'").loss_db.to_numpy()
                for name in ("builtin:v2", "builtin")}
        assert (loss["builtin:v2"] < 98.0).all()
        assert ((loss["builtin"] > 98.0 + 20.0) if shadowed else (loss["builtin"] < 98.0)).all(), loss
        # an independent physical check of ITM's verdict: the single dominant knife edge of ITU-R P.526
        knife = np.array([_knife_edge_loss_db(grids["builtin"], p, BASE) for p in points])
        assert ((knife > 98.0 + 10.0) if shadowed else (knife < 98.0)).all(), knife
    shares = _shadowed_shares(grids, 250.0, names=("builtin:v2", "builtin"))
    assert shares["builtin"] > shares["builtin:v2"]


def _knife_edge_loss_db(grid, tx_m, rx_m, f_mhz=2400.0, spacing_m=5.0):
    """Free-space loss plus the diffraction loss J(v) of the profile's dominant edge (the largest
    Fresnel-Kirchhoff parameter v, ITU-R P.526-15 eq. 31) [dB], the antennas at their ENU heights."""
    tx, rx = np.asarray(tx_m, dtype=float), np.asarray(rx_m, dtype=float)
    d_m = float(np.hypot(*(rx[:2] - tx[:2])))
    s = np.linspace(0.0, 1.0, int(d_m / spacing_m) + 1)[1:-1]
    ground = _ground_m(grid, tx[0] + s * (rx[0] - tx[0]), tx[1] + s * (rx[1] - tx[1]))
    wavelength_m = 299.792458 / f_mhz
    h = ground - (tx[2] + s * (rx[2] - tx[2]))  # height of the ground above the line of sight
    d1, d2 = s * d_m, (1.0 - s) * d_m
    v = float(np.max(h * np.sqrt(2.0 / wavelength_m * (1.0 / d1 + 1.0 / d2))))
    j_db = 0.0 if v <= -0.78 else 6.9 + 20.0 * np.log10(np.sqrt((v - 0.1) ** 2 + 1.0) + v - 0.1)
    return float(free_space_loss_db(np.linalg.norm(rx - tx), f_mhz)) + j_db
