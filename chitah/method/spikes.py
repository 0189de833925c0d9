"""Isolated extreme pixels of cutouts (cosmic rays, hot pixels, a 1e30 in a corner): found
before classification, masked like non-finite pixels and flagged ``spike``."""

from __future__ import annotations

import numpy as np

__all__ = ["isolated_spikes"]

#: :func:`isolated_spikes`: a pixel is a spike when it exceeds ``_SPIKE_SLACK`` times what
#: the PSF allows above its brightest neighbour by more than ``_SPIKE_NSIGMA`` sigma.
_SPIKE_NSIGMA = 10.0
_SPIKE_SLACK = 3.0


def _neighbour_extremes(a):
    """Max and min over the 8 neighbours of every pixel of ``a`` (..., ny, nx); non-finite
    neighbours and those off the cutout are ignored (-inf / +inf)."""
    fin = np.isfinite(a)
    hi = np.pad(np.where(fin, a, -np.inf), [(0, 0)] * (a.ndim - 2) + [(1, 1), (1, 1)],
                constant_values=-np.inf)
    lo = np.pad(np.where(fin, a, np.inf), [(0, 0)] * (a.ndim - 2) + [(1, 1), (1, 1)],
                constant_values=np.inf)
    ny, nx = a.shape[-2:]
    nmax = np.full(a.shape, -np.inf)
    nmin = np.full(a.shape, np.inf)
    for dy in (0, 1, 2):
        for dx in (0, 1, 2):
            if dy == dx == 1:
                continue
            nmax = np.maximum(nmax, hi[..., dy:dy + ny, dx:dx + nx])
            nmin = np.minimum(nmin, lo[..., dy:dy + ny, dx:dx + nx])
    return nmax, nmin


def _psf_sharpness(psf):
    """Peak over brightest neighbour of a PSF stamp (>= 1): the sharpest a point source,
    centred on a pixel, can be; anything the sky holds is broader."""
    p = np.asarray(psf, float)
    c = np.unravel_index(np.argmax(p), p.shape)
    nb = p[max(c[0] - 1, 0):c[0] + 2, max(c[1] - 1, 0):c[1] + 2].copy()
    nb[min(c[0], 1), min(c[1], 1)] = -np.inf
    m = float(nb.max()) if nb.size > 1 else 0.0
    return float(p[c] / m) if m > 0 else np.inf


def isolated_spikes(img, var, psf):
    """Isolated extreme pixels (cosmic rays, hot pixels, a 1e30 in a corner) of cutouts.

    A pixel is a spike when it is higher than ``_SPIKE_SLACK`` times the PSF's peak over
    its brightest neighbour (:func:`_psf_sharpness`) times its brightest neighbour, by
    more than ``_SPIKE_NSIGMA`` sigma: a single-pixel peak sharper than the PSF cannot be
    light from the sky.  Likewise a pixel as far below its lowest (negative) neighbour.
    Sigma is the pixel's noise (``var``), or a robust one (MAD) of the cutout.

    Parameters
    ----------
    img : ndarray (N, ny, nx)
    var : ndarray (N, ny, nx) or None
    psf : ndarray (py, px) or (N, py, px)

    Returns
    -------
    ndarray of bool (N, ny, nx)
    """
    img = np.asarray(img, float)
    psf = np.asarray(psf, float)
    n = img.shape[0]
    sharp = (np.array([_psf_sharpness(p) for p in psf]) if psf.ndim == 3
             else np.full(n, _psf_sharpness(psf)))
    sharp = np.where(np.isfinite(sharp), sharp, 1e3)[:, None, None] * _SPIKE_SLACK
    with np.errstate(invalid="ignore"):
        fin = np.isfinite(img)
        med = np.array([np.median(a[f]) if f.any() else 0.0 for a, f in zip(img, fin,
                                                                             strict=True)])
        mad = np.array([np.median(np.abs(a[f] - m)) if f.any() else 0.0
                        for a, f, m in zip(img, fin, med, strict=True)])
        robust = (1.4826 * mad)[:, None, None]
        if var is None:
            sigma = np.broadcast_to(robust, img.shape)
        else:
            v = np.asarray(var, float)
            sigma = np.where(np.isfinite(v) & (v > 0), np.sqrt(np.abs(v)), robust)
        sigma = np.where(sigma > 0, sigma, np.inf)
        nmax, nmin = _neighbour_extremes(img)
        high = img - sharp * np.maximum(nmax, 0.0) > _SPIKE_NSIGMA * sigma
        low = -img - sharp * np.maximum(-nmin, 0.0) > _SPIKE_NSIGMA * sigma
        spikes = fin & (high | low) & np.isfinite(nmax)
    return spikes
