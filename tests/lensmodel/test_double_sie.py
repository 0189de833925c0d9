"""fit_sie_double_batch: the SIE of doubles with an ellipticity prior, and its image plane."""

import numpy as np
import pytest
from numpy.testing import assert_allclose

from chitah.lensmodel import fit_sie_batch, fit_sie_double_batch, fit_sis_batch
from chitah.lensmodel.batch import MODELS
from chitah.lensmodel.fit import SourcePlaneProblem
from chitah.lensmodel.imageplane import refine_image_plane
from chitah.lensmodel.solve import solve_lens_equation


def _doubles(n, seed, q_range=(0.5, 0.9), theta_e=1.2):
    """Exact two-image configurations of random SIE lenses centred on the origin."""
    rng = np.random.default_rng(seed)
    x, y, truth = [], [], []
    while len(x) < n:
        q, phi = rng.uniform(*q_range), rng.uniform(0, np.pi)
        b = rng.uniform(-0.8, 0.8, 2)
        im = solve_lens_equation(b[0], b[1], theta_e, q, phi, (0.0, 0.0), 0.0, 0.0)
        if len(im) == 2:
            x.append(im.x)
            y.append(im.y)
            truth.append((q, phi))
    return np.array(x), np.array(y), np.zeros((n, 2)), truth


def test_narrow_prior_is_the_sis():
    x, y, c, _ = _doubles(30, seed=1)
    sis = fit_sis_batch(x, y, c)
    sie = fit_sie_double_batch(x, y, c, sigma_e=1e-4)
    assert sie.model == "sie"
    assert_allclose(sie.chi2, sis.chi2, atol=1e-4)
    assert_allclose(sie.theta_e, sis.theta_e, atol=1e-4)
    assert_allclose(sie.center, sis.center, atol=1e-4)


def test_prior_lets_the_ellipticity_bend_the_configuration():
    """Doubles of flattened lenses, positions known to 0.02": the SIS cannot bend the
    images off the line through the centre; the SIE with a prior can, and pays the prior
    term for it."""
    x, y, c, _ = _doubles(40, seed=2, q_range=(0.5, 0.7))
    sis = fit_sis_batch(x, y, c, sigma_image=0.02, sigma_center=0.02)
    sie = fit_sie_double_batch(x, y, c, sigma_image=0.02, sigma_center=0.02, sigma_e=0.2)
    assert np.all(sie.chi2 <= sis.chi2 + 1e-9)
    assert np.median(sie.chi2) < 0.2 * np.median(sis.chi2)
    assert np.all(sie.chi2_prior > 0)
    assert_allclose(sie.chi2, sie.chi2_src + sie.chi2_c + sie.chi2_prior, rtol=1e-12)
    # a configuration's fit does not depend on the rest of the batch
    one = fit_sie_double_batch(x[3:4], y[3:4], c[3:4], sigma_image=0.02, sigma_center=0.02,
                               sigma_e=0.2)
    assert_allclose(one.chi2[0], sie.chi2[3], rtol=1e-6)


def test_wider_prior_fits_better():
    x, y, c, _ = _doubles(40, seed=3)
    chi2 = [np.median(fit_sie_double_batch(x, y, c, sigma_image=0.05, sigma_e=s).chi2)
            for s in (0.05, 0.15, 0.4)]
    assert chi2[0] > chi2[1] > chi2[2]


def test_jacobian_with_prior_matches_finite_differences():
    x, y, c, _ = _doubles(6, seed=4)
    fit = fit_sie_double_batch(x, y, c)
    rng = np.random.default_rng(0)
    prob = SourcePlaneProblem(MODELS["sie"], x, y, c, np.full(x.shape, 0.2), np.full(6, 0.2),
                              "paper", 0.2, 0.1, 0.15)
    u = prob.to_internal(fit.params + 0.02 * rng.normal(size=fit.params.shape))
    res, jac = prob(u, slice(None))
    assert res.shape[1] == 2 * 2 + 2 + 2
    num = np.zeros_like(jac)
    for k in range(u.shape[1]):
        d = np.zeros_like(u)
        d[:, k] = 1e-6
        num[:, :, k] = (prob(u + d, slice(None))[0] - prob(u - d, slice(None))[0]) / 2e-6
    assert np.max(np.abs(jac - num)) < 1e-6 * np.max(np.abs(jac))


def test_image_plane_keeps_the_prior_and_counts_images():
    x, y, c, _ = _doubles(20, seed=5)
    fit = fit_sie_double_batch(x, y, c, sigma_image=0.05, sigma_e=0.15)
    ip = refine_image_plane("sie", x, y, c, fit.params, fit.source, 0.05, 0.2, sigma_e=0.15,
                            max_images=2)
    assert np.all(np.isfinite(ip.chi2))
    assert np.all(ip.n_images == 2)
    prior = np.sum((ip.params[:, 1:3] / 0.15) ** 2, axis=1)
    assert np.all(prior > 0)
    assert_allclose(ip.chi2, ip.chi2_image + ip.chi2_c + prior, rtol=1e-10)
    # the model images reproduce the observed ones to well within sigma_image
    assert np.max(np.hypot(ip.model_x - x, ip.model_y - y)) < 0.05


def test_image_plane_rejects_a_model_with_more_images():
    """Four images of an SIE quad, refined with max_images=3: every model fails."""
    im = solve_lens_equation(0.05, 0.03, 1.0, 0.7, 0.3, (0.0, 0.0), 0.0, 0.0)
    assert len(im) == 4
    x, y, c = im.x[None], im.y[None], np.zeros((1, 2))
    fit = fit_sie_batch(x, y, c)
    free = refine_image_plane("sie", x, y, c, fit.params, fit.source)
    capped = refine_image_plane("sie", x, y, c, fit.params, fit.source, max_images=3)
    assert np.isfinite(free.chi2[0]) and free.n_images[0] == 4
    assert np.isinf(capped.chi2[0])


def test_bad_prior_width_is_refused():
    x, y, c, _ = _doubles(2, seed=6)
    for bad in (0.0, -0.1, np.nan):
        with pytest.raises(ValueError, match="sigma_e"):
            fit_sie_double_batch(x, y, c, sigma_e=bad)
