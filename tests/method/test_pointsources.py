"""Four-point-source fits (Section 2.2)."""

import numpy as np
import pytest
from numpy.testing import assert_allclose
from synth import SCALE, make_system, psfs

from chitah.method.pointsources import ShiftedPSF, clean_peaks, fit_point_sources
from chitah.method.psf import gaussian_psf
from chitah.sim.render import point_sources


def test_fourier_shift_renders_the_shifted_psf():
    psf = gaussian_psf(25, 4.0)
    sp = ShiftedPSF(psf)
    out = point_sources((43, 43), [20.3], [22.6], [1.0], sp)
    ref = np.zeros((43, 43))
    ref[11:36, 8:33] = gaussian_psf(25, 4.0, center=(12.3, 11.6))  # centre at (20.3, 22.6)
    assert_allclose(out, ref, atol=1e-6 * ref.max())
    # derivatives against finite differences
    _, dx, dy = sp.render(np.array([0.2]), np.array([-0.1]), derivatives=True)
    h = 1e-5
    vp = sp.render(np.array([0.2 + h]), np.array([-0.1]))
    vm = sp.render(np.array([0.2 - h]), np.array([-0.1]))
    assert_allclose(dx, (vp - vm) / (2 * h), atol=1e-8)
    up = sp.render(np.array([0.2]), np.array([-0.1 + h]))
    um = sp.render(np.array([0.2]), np.array([-0.1 - h]))
    assert_allclose(dy, (up - um) / (2 * h), atol=1e-8)


def _match(fx, fy, tx, ty):
    """Distance (pixels) from every true position to the nearest fitted one."""
    return np.array([np.min(np.hypot(fx - x, fy - y)) for x, y in zip(tx, ty, strict=True)])


@pytest.mark.parametrize("kind", ["quad", "double"])
@pytest.mark.parametrize("psf_kind", ["gaussian", "moffat"])
@pytest.mark.parametrize("masked", [False, True])
def test_positions_within_0p05_arcsec_at_high_snr(kind, psf_kind, masked):
    s = make_system(kind, psf=psf_kind, qso_z=20.0, noise=(0, 0))
    _, pz = psfs(psf_kind)
    rng = np.random.default_rng(1)
    q = s.qso_z + rng.normal(0, 1.0, s.qso_z.shape)  # SNR of the faintest image ~ 200
    w = np.ones_like(q)
    if masked:
        q[:, 24:26] = np.nan            # a bad column pair through the field
        w[rng.random(q.shape) < 0.05] = 0.0  # and 5% scattered dead pixels
    fit = fit_point_sources(q, pz, 4, weights=w, min_separation=0.5 * 3.8)
    d = _match(fit.x, fit.y, s.x, s.y) * SCALE
    assert np.all(d < 0.05), d
    # the true images carry the flux; extra sources of a double are faint
    order = np.argsort(-fit.flux)
    assert set(np.argsort(-fit.flux)[: s.n_images]) == {
        int(np.argmin(np.hypot(fit.x - x, fit.y - y))) for x, y in zip(s.x, s.y, strict=True)}
    if kind == "double":
        assert fit.flux[order[2]] < 0.02 * fit.flux[order[0]]


def test_variance_weighting_is_used():
    s = make_system("quad", qso_z=20.5, noise=(0, 0))
    _, pz = psfs("gaussian")
    rng = np.random.default_rng(2)
    sigma = np.full(s.qso_z.shape, 0.5)
    sigma[:, :20] = 50.0  # a very noisy left half
    q = s.qso_z + rng.normal(0, 1, s.qso_z.shape) * sigma
    weighted = fit_point_sources(q, pz, 4, weights=1 / sigma**2, min_separation=1.9)
    flat = fit_point_sources(q, pz, 4, min_separation=1.9)
    right = s.x > 22  # images on the clean side
    dw = _match(weighted.x, weighted.y, s.x[right], s.y[right])
    df = _match(flat.x, flat.y, s.x[right], s.y[right])
    assert np.max(dw) < np.max(df) or np.max(dw) < 0.05


def test_merging_keeps_two_sources_off_one_image():
    """A bright image must not take two of the four sources (that breaks theta12)."""
    _, pz = psfs("gaussian")
    q = point_sources((43, 43), [28.9, 19.6], [24.1, 20.4], [5e4, 4e3], pz)
    q = q + np.random.default_rng(0).normal(0, 2.0, q.shape) + 0.002 * np.roll(q, 1, axis=0)
    fit = fit_point_sources(q, pz, 4, min_separation=1.9)
    d = np.hypot(fit.x[:, None] - fit.x[None], fit.y[:, None] - fit.y[None])
    d[np.diag_indices(4)] = np.inf
    assert d.min() >= 1.9


def test_clean_peaks_and_bad_input():
    _, pz = psfs("gaussian")
    q = point_sources((43, 43), [10.0, 30.0], [12.0, 25.0], [100.0, 50.0], pz)
    x, y = clean_peaks(q, pz, 2)
    assert sorted(zip(x.tolist(), y.tolist(), strict=True)) == [(10.0, 12.0), (30.0, 25.0)]
    with pytest.raises(ValueError, match="every pixel is masked"):
        fit_point_sources(np.full((43, 43), np.nan), pz)
    with pytest.raises(ValueError, match="odd sides"):
        ShiftedPSF(np.ones((4, 4)) / 16)


def test_refit_off_centre_gives_the_central_residual_its_own_source():
    """Lens light left on the centre takes a source from the faintest image; the refit
    describes it by a nuisance source and puts the four sources on the four images."""
    from synth import C

    from chitah.method.pointsources import refit_off_centre

    s = make_system("quad", qso_z=20.5, noise=(0, 0))
    _, pz = psfs("gaussian")
    faint = np.min(np.abs([s.qso_z[int(round(y)), int(round(x))] for x, y in zip(s.x, s.y,
                                                                               strict=True)]))
    centre = point_sources(s.qso_z.shape, [C + 0.3], [C - 0.2], [1.0], pz)
    q = s.qso_z + 2.5 * faint * centre / centre.max()
    q = q + np.random.default_rng(3).normal(0, 1.0, q.shape)
    options = {"min_separation": 0.5 * 3.8}
    plain = fit_point_sources(q, pz, 4, **options)
    radius = 0.3 * 3.8
    assert np.min(np.hypot(plain.x - C, plain.y - C)) < radius  # the residual took one
    assert np.max(_match(plain.x, plain.y, s.x, s.y)) * SCALE > 0.2  # and an image is lost
    fit = refit_off_centre(plain, q, pz, 4, C, C, radius, **options)
    assert fit.x.size == 4 and fit.flux_err.shape == (4,)
    assert np.all(_match(fit.x, fit.y, s.x, s.y) * SCALE < 0.05)
    assert fit.chi2 < plain.chi2  # the nuisance source is part of the model
    # nothing on the centre: nothing to do
    assert refit_off_centre(fit, q, pz, 4, C, C, radius, **options) is None


def test_forced_fluxes_at_known_positions():
    from chitah.method.pointsources import forced_fluxes, point_model

    _, pz = psfs("gaussian")
    x, y, f = [12.3, 25.8, 26.9], [30.1, 14.4, 15.2], [300.0, 120.0, 80.0]
    image = point_model(pz, x, y, f, (43, 43))
    assert_allclose(image, point_sources((43, 43), x, y, f, pz), atol=1e-9)
    assert_allclose(forced_fluxes(image, pz, x, y), f, rtol=1e-6)  # even the close pair
    w = np.ones((43, 43))
    w[:, :20] = 0.0  # the first source masked: the others still exact
    assert_allclose(forced_fluxes(image, pz, x[1:], y[1:], w), f[1:], rtol=1e-6)


def test_a_far_neighbour_is_refitted_as_a_nuisance():
    """A point source far outside the image configuration (a neighbour) takes one of the
    four sources; refitted as a nuisance, the four go to the four images."""
    from synth import C

    from chitah.method.alternatives import Outlier
    from chitah.method.pointsources import refit_with_nuisance

    s = make_system("quad", qso_z=20.5, noise=(0, 0))
    _, pz = psfs("gaussian")
    q = s.qso_z + point_sources(s.qso_z.shape, [3.0], [39.0], [3e4], pz)
    q = q + np.random.default_rng(4).normal(0, 1.0, q.shape)
    options = {"min_separation": 0.5 * 3.8}
    plain = fit_point_sources(q, pz, 4, **options)
    far = Outlier.outliers(plain, C, C, 2.5)
    assert far.sum() == 1 and np.hypot(plain.x[far] - 3.0, plain.y[far] - 39.0) < 0.5
    fit = refit_with_nuisance(plain, q, pz, 4, far, C, C, 1.0, **options)
    assert np.all(_match(fit.x, fit.y, s.x, s.y) * SCALE < 0.05)
    assert not Outlier.outliers(fit, C, C, 2.5).any()


def test_extended_fraction_counts_the_ring_inside_the_disc_only():
    from chitah.method.pointsources import extended_fraction
    from chitah.sim.render import ring

    shape, x0, y0, fwhm = (43, 43), 21.0, 21.0, 4.0
    x, y, f = np.array([28.0, 14.0, 21.0, 21.0]), np.array([21.0, 21.0, 28.0, 14.0]), \
        np.full(4, 100.0)
    w = np.ones(shape)
    band = ring(shape, x0, y0, 120.0, 7.0, 0.8)  # well inside 7 + 1.5 FWHM = 13 pixels
    far = np.zeros(shape)
    far[2, 2] = 500.0  # 27 pixels from the centre: outside the disc
    got = extended_fraction(band + far, w, x, y, f, x0, y0, fwhm, n_sigma=0.0)
    assert_allclose(got, band.sum() / 400.0, rtol=1e-3)
    assert band.sum() / 400.0 == pytest.approx(0.3, rel=1e-2)
    # masked pixels (weight 0) do not count
    w_half = w.copy()
    w_half[:, :21] = 0.0
    assert extended_fraction(band, w_half, x, y, f, x0, y0, fwhm, n_sigma=0.0) < 0.6 * got
    # no positive point-source flux: undefined
    assert np.isnan(extended_fraction(band, w, x, y, -f, x0, y0, fwhm))


def test_extended_fraction_of_pure_noise_is_not_positive():
    from chitah.method.pointsources import extended_fraction

    rng = np.random.default_rng(5)
    sigma = 2.0
    x, y, f = np.array([28.0, 14.0, 21.0, 21.0]), np.array([21.0, 21.0, 28.0, 14.0]), \
        np.full(4, 50.0)
    w = np.full((43, 43), 1 / sigma**2)
    values = [extended_fraction(rng.normal(0, sigma, (43, 43)), w, x, y, f, 21.0, 21.0, 4.0)
              for _ in range(200)]
    # E - 2 sigma_E > 0 in ~2% of the draws; with n_sigma = 0 in about half
    assert np.mean(np.array(values) > 0) < 0.06
    raw = [extended_fraction(rng.normal(0, sigma, (43, 43)), w, x, y, f, 21.0, 21.0, 4.0,
                             n_sigma=0.0) for _ in range(200)]
    assert 0.35 < np.mean(np.array(raw) > 0) < 0.65


def _gaussian_psf(fwhm, half=10):
    yy, xx = np.mgrid[-half:half + 1, -half:half + 1]
    p = np.exp(-0.5 * (xx**2 + yy**2) / (fwhm / 2.3548) ** 2)
    return p / p.sum()


def test_fifth_source_measures_a_point_source_left_in_the_residual():
    from chitah.method.pointsources import ShiftedPSF, fifth_source, point_model

    shape, x0, y0, fwhm = (43, 43), 21.0, 21.0, 4.0
    psf = ShiftedPSF(_gaussian_psf(fwhm))
    x, y = np.array([29.0, 13.0, 21.0, 21.0]), np.array([21.0, 21.0, 29.0, 13.0])
    w = np.ones(shape)
    knot = point_model(psf, np.array([26.3]), np.array([26.0]), np.array([70.0]), shape)
    far = point_model(psf, np.array([3.0]), np.array([3.0]), np.array([900.0]), shape)
    flux, sigma, (px, py) = fifth_source(knot + far, w, psf, x, y, x0, y0, fwhm)
    assert sigma == pytest.approx(1 / np.sqrt(np.sum(psf.stamp**2)), rel=1e-6)  # unit noise
    assert flux == pytest.approx(70.0, rel=0.03)  # the matched filter's flux estimate
    assert abs(px - 26.3) <= 0.5 and abs(py - 26.0) <= 0.5  # the far one is outside
    # light on an image (PSF mismatch) or on the lens centre (its core) is left out but
    # for the wing of the matched filter beyond `exclusion` = 1 FWHM
    for sx, sy in ((29.0, 21.0), (21.0, 21.0)):
        on = point_model(psf, np.array([sx]), np.array([sy]), np.array([70.0]), shape)
        assert fifth_source(on, w, psf, x, y, x0, y0, fwhm)[0] < 0.3 * 70.0
    # inverse-variance weights do not bias it (the noise scales); a masked knot is not seen
    f4, s4, _ = fifth_source(knot, 0.25 * w, psf, x, y, x0, y0, fwhm)
    assert f4 == pytest.approx(70.0, rel=0.03) and s4 == pytest.approx(2 * sigma, rel=1e-6)
    masked = w.copy()
    masked[22:31, 22:31] = 0.0
    assert fifth_source(knot, masked, psf, x, y, x0, y0, fwhm)[0] < 0.3 * 70.0


def test_fifth_source_of_pure_noise_is_a_few_sigma():
    from chitah.method.pointsources import ShiftedPSF, fifth_source

    rng = np.random.default_rng(3)
    fwhm, sigma = 4.0, 2.0
    psf = ShiftedPSF(_gaussian_psf(fwhm))
    x, y = np.array([29.0, 13.0, 21.0, 21.0]), np.array([21.0, 21.0, 29.0, 13.0])
    w = np.full((43, 43), 1 / sigma**2)
    flux_sigma = sigma / np.sqrt(np.sum(psf.stamp**2))  # of one matched-filter flux
    found = [fifth_source(rng.normal(0, sigma, (43, 43)), w, psf, x, y, 21.0, 21.0, fwhm)
             for _ in range(50)]
    assert all(f[1] == pytest.approx(flux_sigma, rel=1e-6) for f in found)
    peaks = np.array([f[0] for f in found]) / flux_sigma
    # the maximum over a few independent PSF areas of a unit Gaussian
    assert 1.0 < np.median(peaks) < 3.5
