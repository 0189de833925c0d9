"""PSF matching of two bands: the hybrid kernel of Chan et al. (2015), Section 2.1 a).

The kernel ``K`` with ``PSF_wide = K * PSF_narrow`` is built in Fourier space.  Where the
narrow PSF carries power, ``FT{K}`` is the ratio ``FT{PSF_wide} / FT{PSF_narrow}``; at
high frequencies, where that ratio is noise, it is an elliptical Gaussian fitted to the
ratio (in log amplitude, weighted by ``|FT{PSF_narrow}|^2``) over the reliable
frequencies; a cosine taper in ``log |FT{PSF_narrow}|`` joins the two.  The band whose PSF
has the smaller FWHM is convolved with ``K``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.ndimage import binary_dilation

from .fftconv import fftconvolve
from .pointsources import ShiftedPSF
from .psf import check_psf, psf_fwhm

__all__ = ["PSFMatch", "PSFMatcher", "convolve_stack", "dilation_radius", "match_psfs",
           "matched_images", "matching_kernel"]

#: |FT{PSF_narrow}| (relative to its maximum) above which the ratio is used as is.
RATIO_LEVEL = 0.1
#: ... and below which the elliptical-Gaussian fit is used; tapered in between.
GAUSS_LEVEL = 0.01
#: Frequencies with |FT{PSF_narrow}| above this take part in the Gaussian fit.
FIT_LEVEL = 0.01


def _pad_to(psf, n):
    out = np.zeros((n, n))
    py, px = psf.shape
    oy, ox = (n - py) // 2, (n - px) // 2
    out[oy:oy + py, ox:ox + px] = psf
    return out


def matching_kernel(psf_wide, psf_narrow, *, ratio_level=RATIO_LEVEL, gauss_level=GAUSS_LEVEL,
                    fit_level=FIT_LEVEL, size=None):
    """Hybrid PSF-matching kernel ``K`` with ``psf_wide = K * psf_narrow``.

    Parameters
    ----------
    psf_wide, psf_narrow : ndarray
        PSF stamps (odd sides, centred, unit sum); they may differ in size.
    ratio_level, gauss_level : float
        Where ``|FT{psf_narrow}|`` (relative to its maximum) exceeds ``ratio_level`` the
        kernel is the Fourier ratio; below ``gauss_level`` it is the Gaussian fit.
    fit_level : float
        Frequencies with ``|FT{psf_narrow}| > fit_level`` constrain the Gaussian fit.
    size : int, optional
        Side of the kernel (odd); default: the larger PSF stamp side.

    Returns
    -------
    ndarray, (size, size)
        The kernel, centred, unit sum.
    """
    psf_wide = check_psf(psf_wide, "psf_wide")
    psf_narrow = check_psf(psf_narrow, "psf_narrow")
    n = size or max(*psf_wide.shape, *psf_narrow.shape)
    if n % 2 == 0:
        msg = f"matching kernel size must be odd, got {n}"
        raise ValueError(msg)
    wide = np.fft.fft2(np.fft.ifftshift(_pad_to(psf_wide, n)))
    narrow = np.fft.fft2(np.fft.ifftshift(_pad_to(psf_narrow, n)))
    amp = np.abs(narrow) / np.abs(narrow).max()
    ratio = wide / np.where(amp > 1e-12, narrow, 1.0)
    k = np.fft.fftfreq(n)
    ky, kx = np.meshgrid(k, k, indexing="ij")

    # elliptical Gaussian in Fourier space: ln|R| = a0 - 2 pi^2 (Sxx kx^2 + Syy ky^2 + 2 Sxy kx ky)
    fit = (amp > fit_level) & (np.abs(ratio) > 0)
    w = amp[fit]
    design = np.column_stack([np.ones(w.size), -2 * np.pi**2 * kx[fit] ** 2,
                              -2 * np.pi**2 * ky[fit] ** 2, -4 * np.pi**2 * kx[fit] * ky[fit]])
    coef, *_ = np.linalg.lstsq(design * w[:, None], np.log(np.abs(ratio[fit])) * w, rcond=None)
    a0, sxx, syy, sxy = coef
    cov = np.array([[sxx, sxy], [sxy, syy]])
    evals, evecs = np.linalg.eigh(cov)
    cov = evecs @ np.diag(np.maximum(evals, 1e-3)) @ evecs.T  # a proper (positive) Gaussian
    gauss = np.exp(a0 - 2 * np.pi**2 * (cov[0, 0] * kx**2 + cov[1, 1] * ky**2
                                        + 2 * cov[0, 1] * kx * ky))

    # taper from the ratio (strong narrow-PSF power) to the Gaussian (weak)
    t = np.clip((np.log(amp + 1e-300) - np.log(gauss_level))
                / (np.log(ratio_level) - np.log(gauss_level)), 0.0, 1.0)
    blend = 0.5 - 0.5 * np.cos(np.pi * t)
    khat = blend * ratio + (1.0 - blend) * gauss
    kernel = np.fft.fftshift(np.real(np.fft.ifft2(khat)))
    return kernel / kernel.sum()


@dataclass(frozen=True)
class PSFMatch:
    """How two bands are brought to a common PSF.

    Attributes
    ----------
    kernel : ndarray or None
        Matching kernel applied to the narrower band (None when the PSFs are equal).
    narrow : int
        Index (0 or 1) of the band that is convolved (-1 when none is).
    fwhm : tuple of float
        Measured FWHM of the two input PSFs (pixels).
    psf : ndarray
        The common (wider) PSF of the matched images.
    """

    kernel: np.ndarray | None
    narrow: int
    fwhm: tuple
    psf: np.ndarray


def match_psfs(psf_a, psf_b, *, rtol=1e-3, **kernel_options):
    """Decide which band is narrower and build the kernel that widens it.

    Parameters
    ----------
    psf_a, psf_b : ndarray
        PSF stamps of the two bands (e.g. g and z).
    rtol : float
        FWHMs equal within this relative tolerance need no matching.
    **kernel_options
        Passed to :func:`matching_kernel`.

    Returns
    -------
    PSFMatch
    """
    psf_a = check_psf(psf_a, "psf of band 0")
    psf_b = check_psf(psf_b, "psf of band 1")
    fa, fb = psf_fwhm(psf_a), psf_fwhm(psf_b)
    if abs(fa - fb) <= rtol * max(fa, fb):
        return PSFMatch(None, -1, (fa, fb), psf_a if fa >= fb else psf_b)
    wide, narrow, i = (psf_a, psf_b, 1) if fa > fb else (psf_b, psf_a, 0)
    return PSFMatch(matching_kernel(wide, narrow, **kernel_options), i, (fa, fb), wide)


def convolve_stack(images, kernel):
    """Convolve every image of an (N, ny, nx) stack (or one image) with ``kernel``.

    Zero padding outside the images ('same' output size).  Non-finite pixels are replaced
    by zeros first; the caller tracks them as masked.
    """
    images = np.asarray(images, dtype=float)
    clean = np.where(np.isfinite(images), images, 0.0)
    axes = (-2, -1)
    k = kernel.reshape((1,) * (clean.ndim - 2) + kernel.shape)
    return fftconvolve(clean, k, mode="same", axes=axes)


class PSFMatcher:
    """PSF matching with one kernel (and one point-source model) per distinct PSF pair.

    Parameters
    ----------
    settings : chitah.method.settings.Settings
        Its ``kernel_ratio_level`` and ``kernel_gauss_level`` build the kernels.
    """

    def __init__(self, settings):
        self.settings = settings
        self.cache = {}

    def get(self, psf_g, psf_z):
        """``(match, psf, dilate, fwhm)`` of a PSF pair: the :class:`PSFMatch`, the matched
        PSF as a :class:`chitah.method.pointsources.ShiftedPSF`, the mask dilation
        (:func:`dilation_radius`, pixels) and the matched FWHM (pixels); computed once
        per distinct pair."""
        key = (hash(psf_g.tobytes()), psf_g.shape, hash(psf_z.tobytes()), psf_z.shape)
        if key not in self.cache:
            m = match_psfs(check_psf(psf_g, "psf of the blue band"),
                           check_psf(psf_z, "psf of the red band"),
                           ratio_level=self.settings.kernel_ratio_level,
                           gauss_level=self.settings.kernel_gauss_level)
            psf = m.psf if m.psf.shape[0] == m.psf.shape[1] else _pad_to(m.psf, max(m.psf.shape))
            self.cache[key] = (m, ShiftedPSF(psf), dilation_radius(m), max(m.fwhm))
        return self.cache[key]


def dilation_radius(match: PSFMatch):
    """Pixels around a masked pixel contaminated by the matching convolution.

    Parameters
    ----------
    match : PSFMatch

    Returns
    -------
    int
        Radius (pixels) within which the kernel exceeds 2% of its peak; 0 without a
        kernel.
    """
    if match.kernel is None:
        return 0
    k = np.abs(match.kernel)
    yy, xx = np.indices(k.shape)
    c = k.shape[0] // 2
    big = k > 0.02 * k.max()
    return int(np.ceil(np.max(np.hypot(yy[big] - c, xx[big] - c))))


def matched_images(g, z, var_g, var_z, match, dilate):
    """PSF-matched images, variances and the mask of unusable pixels.

    Parameters
    ----------
    g, z : ndarray, (ny, nx)
        The blue and red cutouts.
    var_g, var_z : ndarray or None
        Their pixel variances (non-finite or <= 0: masked).
    match : PSFMatch
        The kernel and the band it widens (:func:`match_psfs`).
    dilate : int
        Radius (pixels) by which the mask grows (:func:`dilation_radius`).

    Returns
    -------
    g, z, var_g, var_z : ndarray
        Matched images (masked pixels zero) and variances (None where not given).
    bad : ndarray of bool
        Unusable pixels.
    """
    bad = ~(np.isfinite(g) & np.isfinite(z))
    if var_g is not None:
        bad |= ~(np.isfinite(var_g) & (var_g > 0) & np.isfinite(var_z) & (var_z > 0))
    g = np.where(bad, 0.0, g)
    z = np.where(bad, 0.0, z)
    vg = None if var_g is None else np.where(bad, 0.0, var_g)
    vz = None if var_z is None else np.where(bad, 0.0, var_z)
    if match.kernel is not None:
        k2 = match.kernel**2
        if match.narrow == 0:
            g = convolve_stack(g, match.kernel)
            vg = None if vg is None else convolve_stack(vg, k2)
        else:
            z = convolve_stack(z, match.kernel)
            vz = None if vz is None else convolve_stack(vz, k2)
        if bad.any() and dilate > 0:
            yy, xx = np.ogrid[-dilate:dilate + 1, -dilate:dilate + 1]
            bad = binary_dilation(bad, structure=xx**2 + yy**2 <= dilate**2)
    return g, z, vg, vz, bad
