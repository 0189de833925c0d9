"""PSF stamps: models, checks, FWHM."""

import numpy as np
import pytest
from numpy.testing import assert_allclose

from chitah.method.psf import (
    check_psf,
    gaussian_psf,
    moffat_alpha_from_fwhm,
    moffat_fwhm,
    moffat_psf,
    normalize_psf,
    psf_fwhm,
)


@pytest.mark.parametrize("fwhm", [2.5, 3.8, 5.0])
def test_fwhm_of_models(fwhm):
    assert_allclose(psf_fwhm(gaussian_psf(31, fwhm)), fwhm, rtol=0.05)
    alpha = moffat_alpha_from_fwhm(fwhm, 3.2)
    assert_allclose(moffat_fwhm(alpha, 3.2), fwhm, rtol=1e-12)
    # pixel integration widens the cuspy Moffat core most at small FWHM
    assert_allclose(psf_fwhm(moffat_psf(41, alpha, 3.2)), fwhm, rtol=0.08)


def test_paper_moffat_parameters_give_its_fwhm():
    # alpha = 0.78", 0.69" with beta = 3.2 "correspond to" FWHM 0.8", 0.7" (paper Section 3)
    assert_allclose(moffat_fwhm(0.78, 3.2), 0.8, rtol=0.05)
    assert_allclose(moffat_fwhm(0.69, 3.2), 0.7, rtol=0.05)


def test_models_are_normalised_and_centred():
    for psf in (gaussian_psf(25, 4.0), moffat_psf(25, 3.0, 3.2)):
        assert_allclose(psf.sum(), 1.0, rtol=1e-12)
        yy, xx = np.indices(psf.shape)
        assert_allclose([np.sum(psf * xx), np.sum(psf * yy)], [12, 12], atol=1e-9)
    off = gaussian_psf(25, 4.0, center=(12.3, 11.8))
    yy, xx = np.indices(off.shape)
    assert_allclose([np.sum(off * xx), np.sum(off * yy)], [12.3, 11.8], atol=1e-3)


@pytest.mark.parametrize(
    ("psf", "match"),
    [
        (np.ones((4, 5)) / 20, "odd"),
        (np.ones((5, 5)), "sum to 1"),
        (np.ones(25) / 25, "2-D"),
        (np.full((5, 5), np.nan), "non-finite"),
    ],
)
def test_check_psf_rejects(psf, match):
    with pytest.raises(ValueError, match=match):
        check_psf(psf, "psf/g")


def test_check_psf_names_the_band_and_finds_off_centre_peaks():
    p = np.zeros((9, 9))
    p[0, 0] = 1.0
    with pytest.raises(ValueError, match="psf/z: PSF peak"):
        check_psf(p, "psf/z")
    assert_allclose(normalize_psf(np.ones((3, 3))).sum(), 1.0)


def _lobed(depth):
    """A Gaussian core with a negative ring (a sharpened stamp) that sums to 1."""
    psf = (1 + depth) * gaussian_psf(21, 3.0) - depth * gaussian_psf(21, 6.0)
    return psf / psf.sum()


def test_check_psf_rejects_negative_lobes_and_keeps_noisy_stamps():
    lobed = _lobed(0.6)
    assert_allclose(lobed.sum(), 1.0)
    with pytest.raises(ValueError, match=r"psf/z: PSF stamp has negative lobes \(\d+\.\d% of "
                                         r"its flux is cancelled"):
        check_psf(lobed, "psf/z")
    check_psf(_lobed(0.05), "psf/z")  # a slight sharpening: accepted
    rng = np.random.default_rng(0)  # an ePSF from few stars, 1% and 3% of the peak as noise
    for noise in (0.01, 0.01, 0.03, 0.03):
        noisy = gaussian_psf(31, 3.0)
        noisy = noisy + rng.normal(0, noise * noisy.max(), noisy.shape)
        check_psf(noisy / noisy.sum(), "psf/g")
    lobed = _lobed(0.6)  # the lobes stand out of 1% noise too
    with pytest.raises(ValueError, match="negative lobes"):
        check_psf(lobed + rng.normal(0, 0.01 * lobed.max(), lobed.shape), "psf/z", tol=0.05)
