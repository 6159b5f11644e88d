import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from terrain import Box, EnuFrame

from . import reference_geodesy as ref


def test_origin_maps_to_zero():
    frame = EnuFrame(63.43, 10.40, 120.0)
    x, y, z = frame.geodetic_to_enu(63.43, 10.40, 120.0)
    assert abs(x) < 1e-6 and abs(y) < 1e-6 and abs(z) < 1e-6


@given(lat=st.floats(-80, 80), lon=st.floats(-179, 179), h0=st.floats(-100, 3000),
       dx=st.floats(-20000, 20000), dy=st.floats(-20000, 20000), dz=st.floats(-500, 2000))
@settings(max_examples=60, deadline=None)
def test_matches_independent_geodesy_and_round_trips(lat, lon, h0, dx, dy, dz):
    frame = EnuFrame(lat, lon, h0)
    glat, glon, gh = ref.enu_to_geodetic(np.array([dx, dy, dz]), (lat, lon, h0))
    x, y, z = frame.geodetic_to_enu(glat, glon, gh)
    assert np.allclose([x, y, z], [dx, dy, dz], atol=1e-3)
    back = frame.enu_to_geodetic(x, y, z)
    again = frame.geodetic_to_enu(*back)
    assert np.allclose(again, [x, y, z], atol=1e-3)


def test_known_point_one_degree_north():
    # A point on the ellipsoid 1 degree north of an equatorial origin: x = 0, the meridian arc
    # gives y, and the tangent plane's rise gives a negative z.
    frame = EnuFrame(0.0, 0.0, 0.0)
    x, y, z = frame.geodetic_to_enu(1.0, 0.0, 0.0)
    expected = ref.geodetic_to_enu(1.0, 0.0, 0.0, (0.0, 0.0, 0.0))
    assert abs(x) < 1e-6
    assert np.allclose([x, y, z], expected, atol=1e-4)
    assert 110_000 < y < 111_500 and -1000 < z < -900


def test_curvature_drop_is_about_d2_over_2r():
    # the tangent plane 3 km east of the origin lies about d^2 / (2 R) = 0.70 m above the datum
    _, _, h = EnuFrame(63.43, 10.40, 0.0).enu_to_geodetic(3000.0, 0.0, 0.0)
    assert 0.6 < h < 0.8


def test_invalid_frame_and_box():
    with pytest.raises(ValueError, match="lat_deg"):
        EnuFrame(95.0, 0.0)
    with pytest.raises(ValueError, match="empty"):
        Box(10, 0, 0, 10)
    with pytest.raises(ValueError, match="positive"):
        Box(0, 10, 0, 10).node_axes(0)


def test_box_nodes_span_box_exactly_with_spacing_at_most_cell():
    xs, ys = Box(2700, 4200, 500, 2600).node_axes(7.0)
    assert xs[0] == 2700 and xs[-1] == 4200 and ys[0] == 500 and ys[-1] == 2600
    assert np.diff(xs).max() <= 7.0 + 1e-9 and np.diff(ys).max() <= 7.0 + 1e-9
