"""The hybrid PSF-matching kernel of Section 2.1 a)."""

import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy.signal import fftconvolve

from chitah.method.matching import convolve_stack, match_psfs, matching_kernel
from chitah.method.psf import gaussian_psf, moffat_alpha_from_fwhm, moffat_psf

SCALE = 0.186


def _moffat(fwhm_arcsec, size=31):
    return moffat_psf(size, moffat_alpha_from_fwhm(fwhm_arcsec / SCALE, 3.2), 3.2)


def _mismatch(wide, narrow, kernel):
    return np.abs(fftconvolve(narrow, kernel, mode="same") - wide).max() / wide.max()


def test_gaussian_psfs_match_exactly():
    """Gaussians: the matched PSF agrees with the wide one to far below 1% of peak."""
    wide, narrow = gaussian_psf(31, 0.8 / SCALE), gaussian_psf(31, 0.7 / SCALE)
    k = matching_kernel(wide, narrow)
    assert _mismatch(wide, narrow, k) < 1e-3
    # the kernel is the analytic one: a Gaussian of sigma^2 = sigma_w^2 - sigma_n^2
    s2 = ((0.8**2 - 0.7**2) / SCALE**2) / (8 * np.log(2))
    xx = np.indices(k.shape)[1] - k.shape[0] // 2
    assert_allclose(np.sum(k * xx**2), s2, rtol=0.02)


def test_moffat_psfs_match_to_one_and_a_half_percent():
    """Moffat (beta 3.2) PSFs: within 1.5% of peak.

    Where |FT{PSF_narrow}| < 0.1 (frequencies that carry 1% of the narrow PSF's power)
    the kernel is the Gaussian extrapolation, which a Moffat kernel is not; the measured
    mismatch is 1.1% of peak, the price of a kernel that stays stable on noisy PSFs.
    """
    wide, narrow = _moffat(0.8), _moffat(0.7)
    assert _mismatch(wide, narrow, matching_kernel(wide, narrow)) < 0.015


@pytest.mark.parametrize("profile", ["gaussian", "moffat"])
def test_more_robust_than_photutils_on_noisy_psfs(profile):
    """With 1% pixel noise on both PSFs (an ePSF from few stars) the hybrid kernel matches
    the true PSFs better than photutils' ratio kernel with any of its usual windows (by
    ~2.5x as measured).  With 0.1% noise photutils' TopHatWindow(0.7) does better on
    Moffat PSFs (0.8% vs 1.1% of peak): the Gaussian extrapolation then costs more than
    the noise it avoids."""
    from photutils.psf_matching import TopHatWindow, TukeyWindow, make_kernel

    rng = np.random.default_rng(3)
    if profile == "gaussian":
        w0, n0 = gaussian_psf(31, 0.8 / SCALE), gaussian_psf(31, 0.7 / SCALE)
    else:
        w0, n0 = _moffat(0.8), _moffat(0.7)
    ours, theirs = [], []
    for _ in range(5):
        w = w0 + rng.normal(0, 1e-2 * w0.max(), w0.shape)
        n = n0 + rng.normal(0, 1e-2 * n0.max(), n0.shape)
        w, n = w / w.sum(), n / n.sum()
        ours.append(_mismatch(w0, n0, matching_kernel(w, n)))
        theirs.append(min(_mismatch(w0, n0, make_kernel(n, w, window=win))
                          for win in (TopHatWindow(0.7), TukeyWindow(0.5), TopHatWindow(1.0))))
    assert np.median(ours) < 0.6 * np.median(theirs)
    # on exact PSFs photutils' plain ratio is fine too
    assert _mismatch(w0, n0, make_kernel(n0, w0, window=TopHatWindow(1.0))) < 1e-3


@pytest.mark.parametrize("blue_wider", [True, False])
def test_either_band_can_be_the_wide_one(blue_wider):
    a, b = gaussian_psf(31, 4.3), gaussian_psf(31, 3.5)
    pg, pz = (a, b) if blue_wider else (b, a)
    m = match_psfs(pg, pz)
    assert m.narrow == (1 if blue_wider else 0)
    narrow = pz if blue_wider else pg
    assert _mismatch(m.psf, narrow, m.kernel) < 1e-3
    assert match_psfs(a, a).kernel is None


def test_kernels_of_different_stamp_sizes_and_convolution():
    wide, narrow = gaussian_psf(41, 4.3), gaussian_psf(25, 3.5)
    k = matching_kernel(wide, narrow)
    assert k.shape == (41, 41)
    img = np.zeros((3, 43, 43))
    img[:, 21, 21] = 1.0
    img[1, 5, 5] = np.nan
    out = convolve_stack(img, k)
    assert out.shape == img.shape and np.isfinite(out).all()
    assert_allclose(out[0].sum(), 1.0, rtol=1e-6)
