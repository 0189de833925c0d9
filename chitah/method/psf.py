"""PSF stamps: analytic models, checks and measurements.

A PSF stamp here is a 2-D float array with odd sides, the PSF centred on the central
pixel, pixel-integrated, summing to one.
"""

from __future__ import annotations

import numpy as np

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

#: Largest accepted deviation of a PSF's sum from one.
PSF_SUM_TOL = 1e-3
#: Largest accepted fraction of a PSF's flux cancelled by negative lobes: how far its
#: encircled flux (summed outwards from the centre) rises above its total.  Lobes (a
#: sharpened or badly background-subtracted stamp) that still sum to one make every real
#: lens look like a misfit (lobes cancelling 2% already turn a borderline mock quad of the
#: tests into a non-lens).  Pixel noise makes the encircled flux wander too (an ePSF with
#: 1% of the peak as noise per pixel: up to 4-7% in 99% of draws), so a lobe must also
#: stand out of the noise by ``PSF_LOBE_SIGNIFICANCE`` (noise alone: below 2.7 in 99%).
PSF_LOBE_FRACTION = 0.05
PSF_LOBE_SIGNIFICANCE = 4.0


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


def _lobes(psf):
    """``(lobes, noise)``: how far the encircled flux of a stamp (pixels summed by distance
    from the centre) rises above its total, and the wander pixel noise alone would give
    (the noise, from pixel-to-pixel differences in the outer half, times the square root
    of the number of pixels); both as fractions of the total."""
    cy, cx = psf.shape[0] // 2, psf.shape[1] // 2
    yy, xx = np.indices(psf.shape)
    r = np.hypot(yy - cy, xx - cx)
    total = psf.sum()
    ee = np.cumsum(psf.ravel()[np.argsort(r, axis=None, kind="stable")])
    diff = np.diff(psf, axis=1)[r[:, 1:] > min(psf.shape) / 4]
    sigma = 1.4826 * np.median(np.abs(diff - np.median(diff))) / np.sqrt(2) if diff.size else 0.0
    return float(max(ee.max() - total, 0.0) / total), float(sigma * np.sqrt(psf.size) / total)


def check_psf(psf, name="psf", *, tol=PSF_SUM_TOL):
    """Validate a PSF stamp; return it as float64.

    Raises
    ------
    ValueError
        Naming ``name``, if the stamp is not 2-D, has an even side, is not finite, does not
        sum to one within ``tol``, has negative lobes (its encircled flux rises more than
        ``PSF_LOBE_FRACTION`` above its total, and ``PSF_LOBE_SIGNIFICANCE`` times more than
        its pixel noise would make it), or does not peak within one pixel of its
        centre.
    """
    psf = np.asarray(psf, dtype=float)
    if psf.ndim != 2:
        msg = f"{name}: a PSF stamp must be 2-D, got shape {psf.shape}"
        raise ValueError(msg)
    if psf.shape[0] % 2 == 0 or psf.shape[1] % 2 == 0:
        msg = f"{name}: PSF stamp sides must be odd (centred on a pixel), got {psf.shape}"
        raise ValueError(msg)
    if not np.all(np.isfinite(psf)):
        msg = f"{name}: PSF stamp contains non-finite values"
        raise ValueError(msg)
    total = psf.sum()
    if abs(total - 1.0) > tol:
        msg = (f"{name}: PSF stamp must sum to 1 (got {total:.6g}); "
               f"normalise it (chitah.method.psf.normalize_psf) if that is intended")
        raise ValueError(msg)
    lobes, noise = _lobes(psf)
    if lobes > PSF_LOBE_FRACTION and lobes > PSF_LOBE_SIGNIFICANCE * noise:
        msg = (f"{name}: PSF stamp has negative lobes ({lobes:.1%} of its flux is cancelled "
               f"by negative pixels farther out, {lobes / max(noise, 1e-300):.0f} times what "
               f"its noise gives; accepted: {PSF_LOBE_FRACTION:.0%}); they "
               f"would veto real lenses. Measure the PSF again, or clip the lobes "
               f"(np.clip(psf, 0, None)) and normalise")
        raise ValueError(msg)
    iy, ix = np.unravel_index(np.argmax(psf), psf.shape)
    cy, cx = psf.shape[0] // 2, psf.shape[1] // 2
    if abs(iy - cy) > 1 or abs(ix - cx) > 1:
        msg = f"{name}: PSF peak at pixel ({iy}, {ix}) is not at the centre ({cy}, {cx})"
        raise ValueError(msg)
    return psf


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
