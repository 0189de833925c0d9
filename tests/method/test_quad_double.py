"""The Section 2.3 quad/double rule."""

import numpy as np
import pytest
from numpy.testing import assert_allclose

from chitah.method.quad_double import classify_configuration


def test_double_needs_faint_b4_and_wide_theta12():
    x, y = [1.0, -1.0, 0.3, -0.2], [0.0, 0.1, 1.0, -1.2]
    double = classify_configuration(x, y, [10.0, 6.0, 1.0, 0.5], [0, 0])
    assert double.kind[0] == "double"
    assert_allclose(double.b4_b1[0], 0.05)
    assert_allclose(double.theta12[0], 180 - np.rad2deg(np.arctan(0.1)), rtol=1e-12)
    # all four bright: a quad, whatever the angle
    assert classify_configuration(x, y, [10.0, 6.0, 5.0, 4.0], [0, 0]).kind[0] == "quad"
    # faint B3/B4 but B1 and B2 on the same side (cusp-like): a quad
    cusp = classify_configuration([1.0, 0.9, -1.0, 0.0], [0.0, 0.5, 0.0, -1.0],
                                  [10.0, 9.0, 1.0, 0.5], [0, 0])
    assert cusp.kind[0] == "quad"
    assert cusp.theta12[0] < 120


def test_order_and_vectorised_input():
    x = np.array([[1.0, -1.0, 0.3, -0.2], [0.5, -0.5, 0.0, 0.1]])
    y = np.array([[0.0, 0.0, 1.0, -1.2], [0.5, -0.5, 0.9, -0.8]])
    f = np.array([[1.0, 8.0, 0.5, 9.0], [3.0, 3.0, 3.0, 3.0]])
    out = classify_configuration(x, y, f, np.zeros((2, 2)))
    assert out.order[0].tolist() == [3, 1, 0, 2]
    assert out.kind.tolist() == ["quad", "quad"]  # theta12 of row 0 ~ 71 deg
    assert_allclose(out.b4_b1, [0.5 / 9.0, 1.0])


def test_thresholds_are_strict_and_configurable():
    x, y, c = [1.0, -1.0, 0.3, -0.2], [0.0, 0.0, 1.0, -1.2], [0, 0]
    f = [10.0, 6.0, 3.0, 2.0]  # B4/B1 = 0.2 exactly: not < 0.2
    assert classify_configuration(x, y, f, c).kind[0] == "quad"
    assert classify_configuration(x, y, f, c, ratio=0.25).kind[0] == "double"


@pytest.mark.parametrize(
    ("flux", "center", "match"),
    [
        ([1.0, np.nan, 0.1, 0.1], [0, 0], "non-finite"),
        ([-1.0, -2.0, -3.0, -4.0], [0, 0], "positive"),
        ([1.0, 0.5, 0.1, 0.1], [1.0, 0.0], "on the lens centre"),
    ],
)
def test_bad_input(flux, center, match):
    with pytest.raises(ValueError, match=match):
        classify_configuration([1.0, -1.0, 0.3, -0.2], [0.0, 0.0, 1.0, -1.2], flux, center)
    with pytest.raises(ValueError, match="shape"):
        classify_configuration([1.0, -1.0, 0.3], [0.0, 0.0, 1.0], [1, 1, 1], [0, 0])
