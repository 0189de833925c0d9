"""The analytic SIE / SIS / shear profiles against themselves and against lenstronomy."""

import numpy as np
import pytest
from numpy.testing import assert_allclose

from chitah.lensmodel import profiles as pr

QS = [0.2, 0.45, 0.7, 0.95, 0.999999]
PHIS = [0.0, 0.4, 1.3, 2.9]
RNG = np.random.default_rng(20150401)
XS = RNG.uniform(-2.5, 2.5, 40)
YS = RNG.uniform(-2.5, 2.5, 40)


def _num_grad(f, x, y, h=1e-6):
    return ((f(x + h, y) - f(x - h, y)) / (2 * h), (f(x, y + h) - f(x, y - h)) / (2 * h))


@pytest.mark.parametrize("q", QS)
@pytest.mark.parametrize("phi", PHIS)
def test_deflection_is_gradient_of_potential(q, phi):
    args = (1.3, q, phi, 0.1, -0.2)
    ax, ay = pr.sie_deflection(XS, YS, *args)
    gx, gy = _num_grad(lambda x, y: pr.sie_potential(x, y, *args), XS, YS)
    assert_allclose(ax, gx, atol=1e-7)
    assert_allclose(ay, gy, atol=1e-7)


@pytest.mark.parametrize("q", QS)
@pytest.mark.parametrize("phi", PHIS)
def test_hessian_matches_finite_differences_of_deflection(q, phi):
    args = (0.8, q, phi, -0.3, 0.25)
    hxx, hyy, hxy = pr.sie_hessian(XS, YS, *args)
    dxx, dxy = _num_grad(lambda x, y: pr.sie_deflection(x, y, *args)[0], XS, YS)
    dyx, dyy = _num_grad(lambda x, y: pr.sie_deflection(x, y, *args)[1], XS, YS)
    assert_allclose(hxx, dxx, atol=2e-6)
    assert_allclose(hyy, dyy, atol=2e-6)
    assert_allclose(hxy, dxy, atol=2e-6)
    assert_allclose(hxy, dyx, atol=2e-6)
    # Poisson equation: trace = 2 kappa
    assert_allclose(hxx + hyy, 2 * pr.sie_kappa(XS, YS, *args), rtol=1e-12)


def test_kappa_is_equation_6():
    q, phi, te = 0.6, 0.7, 1.1
    xl, yl = 0.4, -0.9  # along the major / minor axis
    x = np.cos(phi) * xl - np.sin(phi) * yl
    y = np.sin(phi) * xl + np.cos(phi) * yl
    expected = te / (2 * np.sqrt(xl**2 + yl**2 / q**2))
    assert_allclose(pr.sie_kappa(x, y, te, q, phi), expected, rtol=1e-14)


def test_mean_convergence_inside_theta_e_ellipse_is_one():
    """theta_e is the semi-major axis of the ellipse with <kappa> = 1 (the stated convention)."""
    q, te = 0.55, 1.2
    # flux of alpha through the ellipse x^2 + y^2/q^2 = te^2 equals 2 * mass (Gauss)
    t = np.linspace(0, 2 * np.pi, 20001)[:-1]
    x, y = te * np.cos(t), q * te * np.sin(t)
    ax, ay = pr.sie_deflection(x, y, te, q, 0.0)
    nx, ny = q * te * np.cos(t), te * np.sin(t)  # outward normal times |dl/dt|
    flux = np.sum(ax * nx + ay * ny) * (t[1] - t[0])
    area = np.pi * q * te**2
    assert_allclose(flux / (2 * area), 1.0, rtol=1e-6)


def test_sie_tends_to_sis():
    for q in (1.0, 1 - 1e-10, 1 - 1e-6):
        ax, ay = pr.sie_deflection(XS, YS, 0.9, q, 0.3, 0.05, 0.1)
        sx, sy = pr.sis_deflection(XS, YS, 0.9, 0.05, 0.1)
        tol = 1e-8 if q < 1 else 1e-14
        assert_allclose(ax, sx, atol=max(tol, 2 * (1 - q)))
        assert_allclose(ay, sy, atol=max(tol, 2 * (1 - q)))
        assert_allclose(np.stack(pr.sie_hessian(XS, YS, 0.9, q, 0.3, 0.05, 0.1)),
                        np.stack(pr.sis_hessian(XS, YS, 0.9, 0.05, 0.1)),
                        atol=max(tol, 4 * (1 - q)))


def test_sie_magnification_is_one_over_one_minus_two_kappa():
    hxx, hyy, hxy = pr.sie_hessian(XS, YS, 1.0, 0.5, 0.2)
    det = (1 - hxx) * (1 - hyy) - hxy**2
    assert_allclose(det, 1 - 2 * pr.sie_kappa(XS, YS, 1.0, 0.5, 0.2), atol=1e-12)


def test_shear_derivatives():
    gx, gy = _num_grad(lambda x, y: 0.5 * 0.07 * (x**2 - y**2) + (-0.03) * x * y, XS, YS)
    ax, ay = pr.shear_deflection(XS, YS, 0.07, -0.03)
    assert_allclose(ax, gx, atol=1e-8)
    assert_allclose(ay, gy, atol=1e-8)


# --- independent reference: lenstronomy -----------------------------------------------------

lenstronomy = pytest.importorskip("lenstronomy", reason="lenstronomy is a test-only cross-check")


def _lenstronomy_kwargs(te, q, phi, cx, cy):
    e = (1 - q) / (1 + q)
    return {"theta_E": np.sqrt(q) * te, "e1": e * np.cos(2 * phi), "e2": e * np.sin(2 * phi),
            "center_x": cx, "center_y": cy}


@pytest.mark.parametrize("q", [0.25, 0.5, 0.8, 0.97])
@pytest.mark.parametrize("phi", [0.0, 0.6, 2.0])
def test_deflection_matches_lenstronomy_sie(q, phi):
    from lenstronomy.LensModel.lens_model import LensModel

    kw = _lenstronomy_kwargs(1.2, q, phi, 0.15, -0.1)
    lax, lay = LensModel(["SIE"]).alpha(XS, YS, [kw])
    ax, ay = pr.sie_deflection(XS, YS, 1.2, q, phi, 0.15, -0.1)
    assert_allclose(ax, lax, atol=1e-6)
    assert_allclose(ay, lay, atol=1e-6)


@pytest.mark.parametrize("q", [0.3, 0.75])
def test_hessian_matches_lenstronomy_epl_gamma2(q):
    from lenstronomy.LensModel.lens_model import LensModel

    kw = _lenstronomy_kwargs(0.9, q, 1.1, 0.0, 0.2)
    kw["gamma"] = 2.0
    fxx, fxy, _, fyy = LensModel(["EPL_NUMBA"]).hessian(XS, YS, [kw])
    hxx, hyy, hxy = pr.sie_hessian(XS, YS, 0.9, q, 1.1, 0.0, 0.2)
    assert_allclose(hxx, fxx, atol=1e-8)
    assert_allclose(hyy, fyy, atol=1e-8)
    assert_allclose(hxy, fxy, atol=1e-8)


def test_shear_matches_lenstronomy():
    from lenstronomy.LensModel.lens_model import LensModel

    lax, lay = LensModel(["SHEAR"]).alpha(XS, YS, [{"gamma1": 0.04, "gamma2": -0.07}])
    ax, ay = pr.shear_deflection(XS, YS, 0.04, -0.07)
    assert_allclose(ax, lax, atol=1e-12)
    assert_allclose(ay, lay, atol=1e-12)
