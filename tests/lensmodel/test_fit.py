"""fit_sie / fit_sis: round trips, global minimum, determinism, bad input."""

import numpy as np
import pytest
from numpy.testing import assert_allclose

from chitah.lensmodel import fit_sie, fit_sie_batch, fit_sis, fit_sis_batch
from chitah.lensmodel.batch import MODELS, q_phi_to_ellipticity
from chitah.lensmodel.fit import SourcePlaneProblem, _prepare, _run
from chitah.lensmodel.solve import solve_lens_equation


def _quads(n, seed, shear=0.0):
    """Exact four-image configurations of random SIE (+ shear) lenses."""
    rng = np.random.default_rng(seed)
    out = []
    while len(out) < n:
        te, q, phi = rng.uniform(0.4, 2.2), rng.uniform(0.35, 0.95), rng.uniform(0, np.pi)
        g = rng.normal(0, shear, 2) if shear else np.zeros(2)
        c = rng.normal(0, 0.2, 2)
        b = c + rng.uniform(-0.2, 0.2, 2) * te * (1 - q)
        im = solve_lens_equation(b[0], b[1], te, q, phi, c, *g)
        if len(im) == 4:
            out.append((im, te, q, phi, c, g, b))
    return out


@pytest.mark.parametrize("kind", ["paper", "tensor"])
def test_sie_round_trip(kind):
    for im, te, q, phi, c, _, b in _quads(12, seed=1):
        fit = fit_sie(im.x, im.y, c, chi2=kind)
        assert fit.chi2 < 1e-8
        assert_allclose(fit.theta_e, te, rtol=1e-5)
        assert_allclose(fit.q, q, atol=1e-5)
        dpa = (fit.pa - np.rad2deg(phi) + 90) % 180 - 90
        assert abs(dpa) < 1e-3
        assert_allclose(fit.center, c, atol=1e-5)
        assert_allclose(fit.source, b, atol=1e-5)
        assert_allclose(fit.source_positions, np.tile(b, (4, 1)), atol=1e-5)
        assert_allclose(np.sort(np.abs(fit.magnification)), np.sort(np.abs(im.magnification)),
                        rtol=1e-4)


def test_sie_shear_round_trip():
    for im, te, q, _, c, g, _ in _quads(8, seed=2, shear=0.08):
        plain = fit_sie(im.x, im.y, c)
        fit = fit_sie(im.x, im.y, c, shear=True)
        assert fit.model == "sie_shear"
        assert fit.chi2 < 1e-6
        assert fit.chi2 <= plain.chi2 + 1e-12
        assert_allclose(fit.theta_e, te, rtol=1e-3)
        assert_allclose(fit.q, q, atol=1e-3)
        assert_allclose([fit.gamma1, fit.gamma2], g, atol=1e-3)


def test_sie_without_shear_absorbs_mild_shear():
    """The paper's Section 4.1: a shear is mostly absorbed into the SIE ellipticity."""
    chi2 = [fit_sie(im.x, im.y, c).chi2 for im, *_, c, _, _ in _quads(20, seed=3, shear=0.05)]
    assert np.median(chi2) < 1.0


def test_sis_round_trip():
    rng = np.random.default_rng(4)
    for _ in range(20):
        te, c = rng.uniform(0.3, 2.5), rng.normal(0, 0.3, 2)
        ang = rng.uniform(0, 2 * np.pi)
        u = np.array([np.cos(ang), np.sin(ang)])
        beta = rng.uniform(0.05, 0.8) * te
        pos = np.array([c + (beta + te) * u, c + (beta - te) * u])
        fit = fit_sis(pos[:, 0], pos[:, 1], c)
        assert fit.chi2 < 1e-10
        assert_allclose(fit.theta_e, te, rtol=1e-6)
        assert_allclose(fit.center, c, atol=1e-6)
        assert_allclose(fit.source, c + beta * u, atol=1e-6)
        assert fit.q == 1.0


def test_sis_offset_light_centre_costs_chi2():
    """Paper Section 4.1: a light centre off the image axis costs chi^2 (shared by both terms)."""
    near = fit_sis([1.5, -0.5], [0.0, 0.0], [0.0, 0.1])
    far = fit_sis([1.5, -0.5], [0.0, 0.0], [0.0, 0.3])
    assert 0.0 < near.chi2 < 0.25  # at most the prior cost (0.1/0.2)^2 of moving onto the axis
    assert 0.0 < near.center[1] < 0.1  # the mass sits between the light and the image axis
    assert far.chi2 > 5 * near.chi2
    assert near.chi2_src > 0 and near.chi2_c > 0


def test_batch_equals_single_calls():
    quads = _quads(5, seed=5)
    x = np.array([q[0].x for q in quads]) + 0.03
    y = np.array([q[0].y for q in quads]) - 0.02
    c = np.array([q[4] for q in quads])
    batch = fit_sie_batch(x, y, c)
    for i in range(5):
        single = fit_sie(x[i], y[i], c[i])
        assert_allclose(batch.chi2[i], single.chi2, rtol=1e-9, atol=1e-12)
        assert_allclose(batch.theta_e[i], single.theta_e, rtol=1e-9)
    d = fit_sis_batch(x[:, :2], y[:, :2], c)
    assert_allclose(d.chi2[3], fit_sis(x[3, :2], y[3, :2], c[3]).chi2, rtol=1e-9, atol=1e-12)


def test_deterministic():
    x, y, c = [1.1, -0.8, 0.3, -0.2], [0.2, -0.4, 1.0, -1.3], [0.05, -0.1]
    a, b = fit_sie(x, y, c), fit_sie(x, y, c)
    assert a.chi2 == b.chi2
    assert np.array_equal(a.params, b.params)


def test_finds_the_global_minimum_of_non_lens_configurations():
    """Against a 300-start reference search on random (mostly non-lens) configurations."""
    rng = np.random.default_rng(6)
    n = 40
    r = rng.uniform(0.5, 2.0, (n, 4))
    t = rng.uniform(0, 2 * np.pi, (n, 4))
    x, y, c = r * np.cos(t), r * np.sin(t), rng.normal(0, 0.1, (n, 2))
    fits = fit_sie_batch(x, y, c)
    m = 300
    worse = 0
    spec = MODELS["sie"]
    for i in range(n):
        xx, yy, cc, sig, sigc, _ = _prepare(x[i], y[i], c[i], 0.2, 0.2, 4, "t", "raise")
        e1, e2 = q_phi_to_ellipticity(rng.uniform(0.2, 1, m), rng.uniform(0, np.pi, m))
        starts = np.column_stack([np.exp(rng.uniform(np.log(0.2), np.log(8), m)), e1, e2,
                                  cc[0, 0] + rng.normal(0, 0.3, m),
                                  cc[0, 1] + rng.normal(0, 0.3, m)])
        prob = SourcePlaneProblem(spec, *(np.repeat(a, m, 0) for a in (xx, yy, cc, sig, sigc)),
                                  "paper", 0.2, 0.3)
        ref = np.nanmin(_run(prob, starts, 300)[1])
        assert fits.chi2[i] <= ref * 1.05 + 1e-6, (i, fits.chi2[i], ref)
        worse += fits.chi2[i] > ref * (1 + 1e-3) + 1e-5
    assert worse <= 0.1 * n


@pytest.mark.parametrize(
    ("x", "y", "center", "match"),
    [
        ([1.0, np.nan, 0.0, 0.3], [0.0, 1.0, -1.0, 0.2], [0, 0], "not finite"),
        ([1.0, np.inf, 0.0, 0.3], [0.0, 1.0, -1.0, 0.2], [0, 0], "not finite"),
        ([1.0, -1.0, 0.0], [0.0, 1.0, -1.0], [0, 0], "exactly 4"),
        ([1.0, 1.0, 0.0, 0.3], [0.0, 0.0, -1.0, 0.2], [0, 0], "coincide"),
        ([1.0, 0.0, -1.0, 0.3], [0.0, 0.0, 0.0, 0.9], [0, 0], "on the lens centre"),
        ([1.0, -1.0, 0.0, 0.3], [0.0, 1.0, -1.0, 0.2], [0, np.nan], "center"),
    ],
)
def test_bad_input_sie(x, y, center, match):
    with pytest.raises(ValueError, match=match):
        fit_sie(x, y, center)


def test_bad_input_sis_and_options():
    with pytest.raises(ValueError, match="exactly 2"):
        fit_sis([1.0, 0.0, 2.0], [0.0, 1.0, 1.0], [0, 0])
    with pytest.raises(ValueError, match="sigma_image"):
        fit_sis([1.0, -1.0], [0.0, 0.0], [0, 0.1], sigma_image=-1)
    with pytest.raises(ValueError, match="chi2 must be one of"):
        fit_sie([1.0, -1.0, 0.0, 0.3], [0.0, 1.0, -1.0, 0.2], [0, 0], chi2="image")
    with pytest.raises(ValueError, match="q_min"):
        fit_sie([1.0, -1.0, 0.0, 0.3], [0.0, 1.0, -1.0, 0.2], [0, 0], q_min=1.5)


def test_batch_masks_bad_configurations():
    x = np.array([[1.0, -1.0, 0.0, 0.3], [1.0, np.nan, 0.0, 0.3]])
    y = np.array([[0.0, 1.0, -1.0, 0.2], [0.0, 1.0, -1.0, 0.2]])
    with pytest.raises(ValueError, match=r"configuration 1\): image position"):
        fit_sie_batch(x, y, np.zeros((2, 2)))
    out = fit_sie_batch(x, y, np.zeros((2, 2)), errors="mask")
    assert np.isfinite(out.chi2[0])
    assert np.isnan(out.chi2[1])
    assert out.error[0] == ""
    assert "not finite" in out.error[1]
