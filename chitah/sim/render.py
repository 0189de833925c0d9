"""Rendering of synthetic cutouts: Sersic galaxies, point sources, noise.

Used by the mock generator (:mod:`chitah.sim.simulate`) and the tests.  Images are in flux
units per pixel with positions in pixels (x = column, y = row).
"""

from __future__ import annotations

import numpy as np
from scipy.special import gamma, gammaincinv

from ..method.fftconv import fftconvolve
from ..method.pointsources import ShiftedPSF, psf_basis

__all__ = ["add_noise", "mag_to_flux", "point_sources", "ring", "sersic", "sersic_b"]


def mag_to_flux(mag, zeropoint=30.0):
    """Flux for an AB magnitude with the given zero point (default: 1 count = mag 30)."""
    return 10.0 ** (-0.4 * (np.asarray(mag, dtype=float) - zeropoint))


def sersic_b(n):
    """The Sersic ``b_n`` for which ``r_eff`` is the half-light radius."""
    return gammaincinv(2.0 * n, 0.5)


def _elliptical_radius(shape, x0, y0, q, pa, oversample):
    """Elliptical radius (pixels, major axis) on an ``oversample``-times finer grid.

    Returns an array of shape ``(ny * oversample, nx * oversample)`` whose rows and columns
    are the sub-pixel centres, so that ``.reshape(ny, o, nx, o).mean(axis=(1, 3))`` bins
    a profile evaluated on it back to pixels.
    """
    ny, nx = shape
    sub = (np.arange(oversample) + 0.5) / oversample - 0.5
    yy = (np.arange(ny)[:, None] + sub[None, :]).ravel() - y0
    xx = (np.arange(nx)[:, None] + sub[None, :]).ravel() - x0
    c, s = np.cos(pa), np.sin(pa)
    xr = c * xx[None, :] + s * yy[:, None]
    yr = -s * xx[None, :] + c * yy[:, None]
    return np.sqrt(xr**2 + (yr / q) ** 2)


def sersic(shape, x0, y0, flux, r_eff, n, q=1.0, pa=0.0, *, psf=None, oversample=5):
    """A PSF-convolved elliptical Sersic profile of total flux ``flux``.

    Parameters
    ----------
    shape : (int, int)
        Image shape (ny, nx).
    x0, y0 : float
        Centre (pixels).
    flux : float
        Total flux of the (infinite) profile; the image holds what falls on it.
    r_eff : float
        Half-light radius along the major axis (pixels).
    n : float
        Sersic index.
    q : float
        Axis ratio (minor/major).
    pa : float
        Major-axis position angle (radians, counter-clockwise from +x).
    psf : ndarray, optional
        PSF stamp to convolve with.
    oversample : int
        Sub-pixel sampling per side (more in the central pixel).

    Returns
    -------
    ndarray
    """
    ny, nx = shape
    o = oversample
    r = _elliptical_radius(shape, x0, y0, q, pa, o)
    b = sersic_b(n)
    # core: soften the cusp below a hundredth of r_eff (integrates the centre sensibly)
    prof = np.exp(-b * ((np.maximum(r, 0.01 * r_eff) / r_eff) ** (1.0 / n) - 1.0))
    img = prof.reshape(ny, o, nx, o).mean(axis=(1, 3))
    # normalisation of the analytic profile: L = 2 pi q r_e^2 n e^b b^-2n Gamma(2n)
    total = 2 * np.pi * q * r_eff**2 * n * np.exp(b) * b ** (-2 * n) * gamma(2 * n)
    img *= flux / total
    if psf is not None:
        img = fftconvolve(img, psf, mode="same")
    return img


def point_sources(shape, x, y, flux, psf):
    """Point sources at sub-pixel positions, smeared by ``psf`` (stamp or ShiftedPSF)."""
    psf = psf if isinstance(psf, ShiftedPSF) else ShiftedPSF(psf)
    x = np.atleast_1d(np.asarray(x, dtype=float))
    y = np.atleast_1d(np.asarray(y, dtype=float))
    flux = np.atleast_1d(np.asarray(flux, dtype=float))
    if x.size == 0:
        return np.zeros(shape)
    return np.tensordot(flux, psf_basis(psf, x, y, shape, False), axes=1)


def ring(shape, x0, y0, flux, radius, width, q=1.0, pa=0.0, *, psf=None, oversample=3):
    """An elliptical Gaussian annulus (a star-forming ring) of total flux ``flux``.

    ``radius`` and ``width`` (Gaussian sigma across the ring) in pixels along the major
    axis; ``q`` and ``pa`` as in :func:`sersic`.
    """
    ny, nx = shape
    o = oversample
    r = _elliptical_radius(shape, x0, y0, q, pa, o)
    img = np.exp(-0.5 * ((r - radius) / width) ** 2).reshape(ny, o, nx, o).mean(axis=(1, 3))
    total = img.sum()
    img = img * (flux / total) if total > 0 else img
    if psf is not None:
        img = fftconvolve(img, psf, mode="same")
    return img


def add_noise(model, sigma_sky, gain, rng):
    """Sky plus source Poisson noise: returns ``(image, variance)``.

    Parameters
    ----------
    model : ndarray
        Noise-free image (counts).
    sigma_sky : float
        Sky noise per pixel (counts).
    gain : float
        Electrons per count (source Poisson variance = model / gain).
    rng : numpy.random.Generator
    """
    var = sigma_sky**2 + np.clip(model, 0.0, None) / gain
    return model + rng.normal(0.0, 1.0, model.shape) * np.sqrt(var), var
