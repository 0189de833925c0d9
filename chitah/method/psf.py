"""PSF stamps: analytic models, checks and measurements.

A PSF stamp here is a 2-D float array with odd sides, the PSF centred on the central
pixel, pixel-integrated, summing to one.
"""

from __future__ import annotations

import numpy as np

from ..bounds import PSF_LOBE_FRACTION, PSF_LOBE_SIGNIFICANCE, PSF_SUM_TOL, check_psf

__all__ = [
    "PSF_LOBE_FRACTION",
    "PSF_LOBE_SIGNIFICANCE",
    "PSF_SUM_TOL",
    "check_psf",
    "gaussian_psf",
    "moffat_alpha_from_fwhm",
    "moffat_fwhm",
    "moffat_psf",
    "normalize_psf",
    "psf_fwhm",
]


def _pixel_integrated(profile, size, center, oversample):
    """Integrate ``profile(dx, dy)`` over the pixels of a ``size x size`` stamp."""
    o = int(oversample)
    sub = (np.arange(o) + 0.5) / o - 0.5
    c = (size - 1) / 2.0 if center is None else center
    idx = np.arange(size, dtype=float)
    yy = (idx[:, None] + sub[None, :]).ravel() - (c if np.isscalar(c) else c[1])
    xx = (idx[:, None] + sub[None, :]).ravel() - (c if np.isscalar(c) else c[0])
    vals = profile(xx[None, :], yy[:, None])
    return vals.reshape(size, o, size, o).mean(axis=(1, 3))


def gaussian_psf(size, fwhm, *, center=None, oversample=5):
    """Pixel-integrated circular Gaussian PSF, normalised to unit sum.

    Parameters
    ----------
    size : int
        Side of the stamp (pixels, odd).
    fwhm : float
        Full width at half maximum (pixels).
    center : (float, float), optional
        ``(x, y)`` of the PSF centre in pixel coordinates (default: the central pixel).
    oversample : int
        Sub-pixels per pixel side for the integration.

    Returns
    -------
    ndarray, (size, size)
    """
    sigma = fwhm / (2.0 * np.sqrt(2.0 * np.log(2.0)))
    img = _pixel_integrated(lambda x, y: np.exp(-0.5 * (x * x + y * y) / sigma**2), size,
                            center, oversample)
    return img / img.sum()


def moffat_fwhm(alpha, beta):
    """FWHM of a Moffat profile ``[1 + r^2/alpha^2]^-beta`` (units of alpha)."""
    return 2.0 * alpha * np.sqrt(2.0 ** (1.0 / beta) - 1.0)


def moffat_alpha_from_fwhm(fwhm, beta):
    """Moffat core width ``alpha`` giving the FWHM ``fwhm`` for index ``beta``."""
    return fwhm / (2.0 * np.sqrt(2.0 ** (1.0 / beta) - 1.0))


def moffat_psf(size, alpha, beta, *, center=None, oversample=5):
    """Pixel-integrated circular Moffat PSF, normalised to unit sum on the stamp.

    ``Moffat(r) = (beta - 1) / (pi alpha^2) [1 + r^2/alpha^2]^-beta``: Eq. (11) of the
    paper, whose typeset form squares ``r^2/alpha`` by mistake; with alpha = 0.78" and
    0.69" and beta = 3.2 this form has the paper's FWHM of 0.77" and 0.68".

    Parameters
    ----------
    size : int
        Side of the stamp (pixels, odd).
    alpha : float
        Core width (pixels).
    beta : float
        Power index (> 1).
    center, oversample
        As in :func:`gaussian_psf`.
    """
    img = _pixel_integrated(lambda x, y: (1.0 + (x * x + y * y) / alpha**2) ** (-beta), size,
                            center, oversample)
    return img / img.sum()


def normalize_psf(psf):
    """Return ``psf`` divided by its sum (for user stamps that are not normalised)."""
    psf = np.asarray(psf, dtype=float)
    return psf / psf.sum()


def psf_fwhm(psf):
    """FWHM (pixels) from the azimuthally averaged profile's half-maximum crossing.

    The centre is the flux-weighted centre of the 5x5 pixels around the peak, the profile
    is averaged in 0.25-pixel rings, the peak is the brightest pixel and the crossing is
    interpolated linearly.  This is the FWHM of the pixel-integrated PSF: slightly wider
    than that of the underlying profile for poorly sampled PSFs.
    """
    psf = np.asarray(psf, dtype=float)
    yy, xx = np.indices(psf.shape)
    w = np.clip(psf, 0, None)
    # flux-weighted centre near the peak
    iy, ix = np.unravel_index(np.argmax(psf), psf.shape)
    box = (slice(max(iy - 2, 0), iy + 3), slice(max(ix - 2, 0), ix + 3))
    cy = np.sum(yy[box] * w[box]) / w[box].sum()
    cx = np.sum(xx[box] * w[box]) / w[box].sum()
    r = np.hypot(yy - cy, xx - cx).ravel()
    v = psf.ravel()
    edges = np.arange(0.0, r.max() + 0.25, 0.25)
    which = np.digitize(r, edges) - 1
    counts = np.bincount(which, minlength=edges.size)
    sums = np.bincount(which, weights=v, minlength=edges.size)
    good = counts > 0
    rad = (np.bincount(which, weights=r, minlength=edges.size)[good] / counts[good])
    prof = sums[good] / counts[good]
    peak = max(prof[0], psf.max())
    below = np.flatnonzero(prof < 0.5 * peak)
    if below.size == 0:
        return float(2.0 * r.max())
    k = below[0]
    if k == 0:
        return float(2.0 * rad[0])
    r0, r1, p0, p1 = rad[k - 1], rad[k], prof[k - 1], prof[k]
    return float(2.0 * (r0 + (0.5 * peak - p0) * (r1 - r0) / (p1 - p0)))
