"""Analytic critical curves and caustics."""

import numpy as np
import pytest
from matplotlib.path import Path as MPath
from numpy.testing import assert_allclose

from chitah.lensmodel.critical import caustics, critical_curve
from chitah.lensmodel.solve import lens_map, solve_lens_equation


@pytest.mark.parametrize(("q", "g1", "g2"), [(1.0, 0, 0), (0.6, 0, 0), (0.45, 0.05, -0.04),
                                             (0.8, -0.1, 0.02)])
def test_critical_curve_has_infinite_magnification(q, g1, g2):
    x, y = critical_curve(1.2, q, 0.7, (0.1, -0.2), g1, g2)
    *_, a11, a22, a12 = lens_map(x, y, 1.2, q, 0.7, (0.1, -0.2), g1, g2)
    assert_allclose(a11 * a22 - a12 * a12, 0.0, atol=1e-12)  # 1 / mu = 0
    assert x[0] == pytest.approx(x[-1]) and y[0] == pytest.approx(y[-1])  # closed
    assert MPath(np.column_stack([x, y])).contains_point((0.1, -0.2))  # encloses the centre


def test_sis_critical_curve_is_the_einstein_circle():
    x, y = critical_curve(0.9, 1.0, 0.0)
    assert_allclose(np.hypot(x, y), 0.9, rtol=1e-12)


def test_caustic_is_the_image_of_the_critical_curve_and_bounds_the_quads():
    te, q, phi = 1.0, 0.6, 0.3
    (cx, cy), (ux, uy) = caustics(te, q, phi)
    x, y = critical_curve(te, q, phi)
    bx, by, *_ = lens_map(x, y, te, q, phi)
    assert_allclose(cx, bx)
    assert_allclose(cy, by)
    inside = MPath(np.column_stack([cx, cy]))
    rng = np.random.default_rng(0)
    for b in rng.uniform(-0.3, 0.3, (40, 2)):
        n = len(solve_lens_equation(b[0], b[1], te, q, phi))
        in_cut = MPath(np.column_stack([ux, uy])).contains_point(b)
        if inside.contains_point(b) and in_cut:
            assert n == 4
        elif in_cut:
            assert n == 2
