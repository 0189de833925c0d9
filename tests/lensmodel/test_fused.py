"""The one-pass SIE and SIS objectives (chitah.lensmodel.fused) against the composed ones,
and the single-configuration fits against the batch."""

import numpy as np
import pytest
from numpy.testing import assert_allclose
from synth import lens_configurations

from chitah.lensmodel import fit_sie, fit_sie_batch, fit_sis, fit_sis_batch
from chitah.lensmodel.batch import MODELS, q_phi_to_ellipticity
from chitah.lensmodel.fit import SourcePlaneProblem, _prepare, sie_starts, sis_starts
from chitah.lensmodel.solve import solve_lens_equation


def _problem(seed, sigma_e=None, n=6):
    """A SourcePlaneProblem of random configurations and points around their starts."""
    rng = np.random.default_rng(seed)
    r, t = rng.uniform(0.4, 2.0, (n, 4)), rng.uniform(0, 2 * np.pi, (n, 4))
    x, y, c, sig, sigc, _ = _prepare(r * np.cos(t), r * np.sin(t), rng.normal(0, 0.1, (n, 2)),
                                     rng.uniform(0.05, 0.3, (n, 4)), rng.uniform(0.1, 0.3, n),
                                     4, "test", "raise")
    starts = sie_starts(x, y, c)  # (n, 40, 5): round, aligned and flattened starts
    m = starts.shape[1]
    prob = SourcePlaneProblem(MODELS["sie"], *(np.repeat(a, m, 0) for a in (x, y, c, sig, sigc)),
                              "paper", 0.2, 0.3, sigma_e)
    u = prob.to_internal(starts.reshape(n * m, 5))
    return prob, u + rng.normal(0, 0.3, u.shape) * (rng.random((u.shape[0], 1)) < 0.7)


@pytest.mark.parametrize("sigma_e", [None, 0.15])
def test_one_pass_equals_the_composition(sigma_e):
    prob, u = _problem(1, sigma_e)
    assert prob.fused
    # every regime: nearly round (the series of the cubic remainders), |u_e| below the
    # small-rho branch and at the E_MIN floor, images on the mass axes, a near-critical
    # image (|det A| floored)
    u[0, 1:3] = 1e-5
    u[1, 1:3] = (3e-7, -2e-7)
    u[2, 1:3] = 0.0
    u[3, 3:5] = prob.x[3, 0] - 1e-3, prob.y[3, 0]
    rows = np.arange(u.shape[0])
    res, jac = prob(u, rows)
    ref_res, ref_jac = prob.generic(u, rows)
    assert res.shape == ref_res.shape and jac.shape == ref_jac.shape
    scale = np.max(np.abs(ref_jac), axis=(1, 2), keepdims=True)
    assert_allclose(res, ref_res, rtol=1e-10, atol=1e-12 * np.max(np.abs(ref_res)))
    assert np.max(np.abs(jac - ref_jac) / scale) < 1e-10
    # a subset of rows (the solver's active ones) and all rows by slice
    sub = rows[1::3]
    assert_allclose(prob(u[sub], sub)[1], ref_jac[sub], rtol=1e-10, atol=1e-12 * scale.max())
    assert_allclose(prob(u, slice(None))[0], res, rtol=0, atol=0)


def test_one_pass_jacobian_matches_finite_differences():
    prob, u = _problem(2, 0.2)
    rows = np.arange(u.shape[0])
    jac = prob(u, rows)[1]
    num = np.zeros_like(jac)
    for k in range(5):
        d = np.zeros_like(u)
        d[:, k] = 1e-6
        num[:, :, k] = (prob(u + d, rows)[0] - prob(u - d, rows)[0]) / 2e-6
    assert np.max(np.abs(jac - num)) < 1e-5 * np.max(np.abs(jac))


def test_one_pass_sis_equals_the_composition_and_finite_differences():
    rng = np.random.default_rng(4)
    n = 12
    r, t = rng.uniform(0.3, 2.0, (n, 2)), rng.uniform(0, 2 * np.pi, (n, 2))
    x, y, c, sig, sigc, _ = _prepare(r * np.cos(t), r * np.sin(t), rng.normal(0, 0.1, (n, 2)),
                                     rng.uniform(0.05, 0.3, (n, 2)), 0.2, 2, "test", "raise")
    starts = sis_starts(x, y, c)
    m = starts.shape[1]
    prob = SourcePlaneProblem(MODELS["sis"], *(np.repeat(a, m, 0) for a in (x, y, c, sig, sigc)),
                              "paper", 0.5, 0.1)
    assert prob.fused
    u = prob.to_internal(starts.reshape(n * m, 3)) + rng.normal(0, 0.2, (n * m, 3))
    u[0, 1:] = prob.x[0, 0] + 2e-3, prob.y[0, 0]  # an image near the mass: |det A| floored
    rows = np.arange(n * m)
    res, jac = prob(u, rows)
    ref_res, ref_jac = prob.generic(u, rows)
    assert_allclose(res, ref_res, rtol=1e-10, atol=1e-12 * np.max(np.abs(ref_res)))
    assert np.max(np.abs(jac - ref_jac) / np.max(np.abs(ref_jac), axis=(1, 2),
                                                  keepdims=True)) < 1e-10
    num = np.zeros_like(jac)
    for k in range(3):
        d = np.zeros_like(u)
        d[:, k] = 1e-6
        num[:, :, k] = (prob(u + d, rows)[0] - prob(u - d, rows)[0]) / 2e-6
    ok = np.ones(n * m, bool)
    ok[0] = False  # the floor makes sqrt|mu| constant there: no derivative across it
    assert np.max(np.abs(jac - num)[ok]) < 1e-5 * np.max(np.abs(jac))


def test_other_models_and_chi2_take_the_composition():
    prob, _ = _problem(3)
    for spec, kind, se in [("sie", "tensor", None), ("sie_shear", "paper", None),
                           ("sis", "tensor", None), ("sis", "paper", 0.1)]:
        p = SourcePlaneProblem(MODELS[spec], prob.x, prob.y, prob.center, prob.sigma,
                               prob.sigma_c, kind, 0.2, 0.3, se)
        assert not p.fused


def test_single_fit_agrees_with_the_batch():
    """fit_sie is the batch fit of one configuration: the same minimum, the same lens."""
    confs = lens_configurations(6, 6, 11)
    x, y, c = (np.array([cf[k] for cf in confs]) for k in range(3))
    batch = fit_sie_batch(x, y, c)
    for i, (xi, yi, ci) in enumerate(confs):
        one = fit_sie(xi, yi, ci)
        assert_allclose(one.chi2, batch.chi2[i], rtol=1e-9, atol=1e-12)
        assert_allclose(one.params, batch.params[i], rtol=1e-7, atol=1e-9)
        assert_allclose(one.source, batch.source[i], atol=1e-9)
        assert_allclose(one.magnification, batch.magnification[i], rtol=1e-7)
        assert one.n_starts == batch.n_starts == 40
    doubles = fit_sis_batch(x[:, :2], y[:, :2], c)
    for i in range(len(confs)):
        one = fit_sis(x[i, :2], y[i, :2], c[i])
        assert_allclose(one.chi2, doubles.chi2[i], rtol=1e-9, atol=1e-12)
        assert_allclose(one.params, doubles.params[i], rtol=1e-7, atol=1e-9)


def test_single_fit_finds_a_noiseless_quad():
    """The true lens of an exact SIE quad, off-centre and at an arbitrary orientation."""
    te, q, phi, c = 1.3, 0.62, 2.1, np.array([0.15, -0.1])
    b = c + np.array([0.09, 0.05])  # the source, inside the caustic
    im = solve_lens_equation(*b, te, q, phi, c, 0.0, 0.0)
    assert len(im) == 4
    fit = fit_sie(im.x, im.y, c)
    assert fit.chi2 < 1e-10
    assert_allclose(fit.theta_e, te, rtol=1e-6)
    assert_allclose(fit.q, q, atol=1e-6)
    assert abs((fit.pa - np.rad2deg(phi) + 90) % 180 - 90) < 1e-4
    assert_allclose(fit.params[1:3], q_phi_to_ellipticity(q, phi), atol=1e-6)
    assert_allclose(fit.center, c, atol=1e-6)
    assert_allclose(fit.source, b, atol=1e-6)
    assert_allclose(np.sort(np.abs(fit.magnification)), np.sort(np.abs(im.magnification)),
                    rtol=1e-5)
