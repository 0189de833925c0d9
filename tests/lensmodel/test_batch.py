"""Analytic parameter Jacobians of the batched models and of the chi^2 residuals."""

import numpy as np
import pytest
from numpy.testing import assert_allclose

from chitah.lensmodel import profiles as pr
from chitah.lensmodel.batch import MODELS
from chitah.lensmodel.chi2 import residuals

RNG = np.random.default_rng(7)
X = np.array([1.7, -1.5, 0.3, -0.4])
Y = np.array([0.4, -0.3, 1.8, -1.9])

PARAMS = {
    "sis": np.array([[1.0, 0.05, -0.1], [0.7, -0.2, 0.15]]),
    "sie": np.array([[1.0, 0.1, -0.05, 0.05, -0.1], [0.8, -0.3, 0.2, -0.1, 0.1],
                     [1.2, 1e-4, 0.0, 0.0, 0.0]]),
    "sie_shear": np.array([[0.8, 0.1, -0.05, 0.05, -0.1, 0.03, -0.05],
                           [0.9, -0.2, 0.25, 0.1, 0.0, -0.1, 0.02]]),
}


def _fd(fun, p, h=1e-6):
    cols = []
    for j in range(p.shape[1]):
        dp = np.zeros_like(p)
        dp[:, j] = h
        cols.append((fun(p + dp) - fun(p - dp)) / (2 * h))
    return np.stack(cols, axis=-1)


@pytest.mark.parametrize("name", list(MODELS))
def test_model_jacobians_match_finite_differences(name):
    spec, p = MODELS[name], PARAMS[name]
    ev = spec.evaluate(p, X, Y, True)
    assert np.all(np.abs(ev.det) > 0.02), "test points must stay away from critical curves"
    assert_allclose(ev.dbeta, _fd(lambda q: spec.evaluate(q, X, Y).beta, p), atol=2e-7)
    assert_allclose(ev.dhess, _fd(lambda q: spec.evaluate(q, X, Y, True).hess, p), atol=2e-6)
    assert_allclose(ev.ddet, _fd(lambda q: spec.evaluate(q, X, Y).det, p), atol=2e-6)
    h = ev.hess
    assert_allclose(ev.det, (1 - h[..., 0]) * (1 - h[..., 1]) - h[..., 2] ** 2, atol=1e-12)


def test_sie_batch_agrees_with_profiles():
    te, e1, e2, cx, cy = PARAMS["sie"][1]
    e = np.hypot(e1, e2)
    q, phi = (1 - e) / (1 + e), 0.5 * np.arctan2(e2, e1)
    ev = MODELS["sie"].evaluate(PARAMS["sie"][1:2], X, Y, True)
    ax, ay = pr.sie_deflection(X, Y, te, q, phi, cx, cy)
    assert_allclose(ev.beta[0, :, 0], X - ax, atol=1e-13)
    assert_allclose(ev.beta[0, :, 1], Y - ay, atol=1e-13)
    assert_allclose(ev.hess[0].T, np.stack(pr.sie_hessian(X, Y, te, q, phi, cx, cy)), atol=1e-13)


@pytest.mark.parametrize("kind", ["paper", "tensor"])
@pytest.mark.parametrize("name", list(MODELS))
def test_chi2_jacobian_matches_finite_differences(kind, name):
    spec, p = MODELS[name], PARAMS[name]
    light = np.array([0.02, -0.03])
    sig = np.array([0.2, 0.2, 0.25, 0.2])
    ic = spec.center_index

    def res(q):
        ev = spec.evaluate(q, X, Y, True)
        return residuals(ev, q[:, ic:ic + 2], light, sig, 0.2, kind)[0][:, :-2]

    ev = spec.evaluate(p, X, Y, True)
    _, jac, _, _ = residuals(ev, p[:, ic:ic + 2], light, sig, 0.2, kind)
    assert_allclose(jac, _fd(res, p), rtol=1e-5, atol=1e-5)


def test_paper_chi2_is_equation_7():
    spec, p = MODELS["sie"], PARAMS["sie"][:1]
    ev = spec.evaluate(p, X, Y)
    r, _, src, mu = residuals(ev, p[:, 3:5], np.zeros(2), np.full(4, 0.2), 0.2, "paper")
    beta = ev.beta[0]
    w = np.sqrt(np.abs(mu[0]))
    rmodel = (w[:, None] * beta).sum(0) / w.sum()
    assert_allclose(src[0], rmodel, atol=1e-14)
    chi2_src = np.sum(np.sum((beta - rmodel) ** 2, axis=1) / (0.2**2 / np.abs(mu[0])))
    assert_allclose(np.sum(r[0, :-2] ** 2), chi2_src, rtol=1e-12)
    assert_allclose(np.sum(r[0, -2:] ** 2), np.sum(p[0, 3:5] ** 2) / 0.04, rtol=1e-12)


def test_tensor_source_is_the_minimiser():
    spec, p = MODELS["sie_shear"], PARAMS["sie_shear"][:1]
    ev = spec.evaluate(p, X, Y, True)
    r, _, src, _ = residuals(ev, p[:, 3:5], np.zeros(2), np.full(4, 0.2), 0.2, "tensor")
    chi2 = np.sum(r[0, :-2] ** 2)
    hxx, hyy, hxy = ev.hess[0].T
    a = np.stack([np.stack([1 - hxx, -hxy], -1), np.stack([-hxy, 1 - hyy], -1)], -2)
    minv = np.linalg.inv(a)
    for db in RNG.normal(0, 0.01, (10, 2)):
        dev = ev.beta[0] - (src[0] + db)
        other = np.sum(np.einsum("kab,kb->ka", minv, dev) ** 2) / 0.04
        assert other > chi2
