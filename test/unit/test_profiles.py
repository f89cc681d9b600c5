"""dual_arm_htn.profiles: the one trapezoid; time_path over a joint polyline keeps every joint within
its limits, passes through the waypoints' line and ends at rest at the path's end."""

import math

import numpy as np
import pytest

from dual_arm_htn.profiles import time_path, trapezoid_time, trapezoidal_profile


@pytest.mark.parametrize("dist, expected", [(0.0, 0.0), (0.25, 1.0), (1.0, 2.0), (3.0, 4.0)])
def test_trapezoid_time(dist, expected):
    # vmax = amax = 1: a triangle below 1 rad (2 sqrt(d)), else d + 1.
    assert trapezoid_time(dist) == pytest.approx(expected)
    assert trapezoid_time(-dist) == pytest.approx(expected)
    assert trapezoidal_profile(dist, 1.0, 1.0, 0.05)[0] == pytest.approx(expected)


def test_time_path_respects_the_limits_along_a_polyline():
    path = [[0.0, 0.0, 0.0], [1.0, 0.5, 0.0], [1.0, 0.5, -2.0]]
    vmax, amax = 1.0, 0.8
    samples = time_path(path, vmax, amax, dt=0.02)
    t = np.array([s[0] for s in samples])
    q = np.array([s[1] for s in samples])
    v = np.array([s[2] for s in samples])
    assert np.all(np.diff(t) > 0)
    np.testing.assert_allclose(q[0], path[0])
    np.testing.assert_allclose(q[-1], path[-1])
    np.testing.assert_allclose(v[[0, -1]], 0.0)
    assert np.abs(v).max() <= vmax + 1e-9
    # Mean speed per step within the limit; the arc length (L-inf) sets the duration.
    assert (np.abs(np.diff(q, axis=0)).max(axis=1) / np.diff(t)).max() <= vmax + 1e-6
    assert t[-1] == pytest.approx(trapezoid_time(3.0, vmax, amax))
    # Every sample lies on one of the two segments.
    on_first = np.abs(q[:, 2]) < 1e-9
    on_second = np.all(np.abs(q[:, :2] - [1.0, 0.5]) < 1e-9, axis=1)
    assert np.all(on_first | on_second)


def test_time_path_of_one_configuration_is_one_sample_at_rest():
    ((t, q, v),) = time_path([[0.1, 0.2]])
    assert t == 0.0 and list(q) == [0.1, 0.2] and list(v) == [0.0, 0.0]
    assert math.isclose(trapezoid_time(0.0), 0.0)
