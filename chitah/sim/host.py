"""The lensed host galaxy of a quasar: a Sersic source seen through an SIE + external shear.

Rays are shot from an oversampled pixel grid back to the source plane
(``beta = theta - alpha(theta)``), the source Sersic is evaluated there (lensing conserves
surface brightness), averaged back to pixels and convolved with the PSF.  The frames are
those of :func:`chitah.sim.simulate.render_lens`: image-plane angles in arcsec relative to
the light centre of the lens galaxy, the source in the frame of
:func:`chitah.lensmodel.solve.solve_lens_equation`.
"""

from __future__ import annotations

import numpy as np
from scipy.special import gamma

from ..lensmodel.profiles import shear_deflection, sie_deflection
from ..method.fftconv import fftconvolve
from .render import sersic_b

__all__ = ["lensed_host"]

#: A ray whose source-plane (elliptical) radius is below this many ray spacings (divided by
#: ``q_src``) is near the Sersic's central cusp: its cell is split 3 x 3, recursively.
CUSP_CELLS = 3.0
#: Cells are not split below this fraction of ``r_eff``, nor more than this many times.
MIN_CELL, MAX_LEVELS = 0.01, 6


def lensed_host(shape, center_x, center_y, pixel_scale, theta_e, q, phi, mass_offset, gamma1,
                gamma2, source_x, source_y, flux, r_eff, n, q_src, pa_src, psf, oversample=3):
    """Image of a Sersic host galaxy lensed by an SIE + external shear.

    Parameters
    ----------
    shape : (int, int)
        Image shape (ny, nx).
    center_x, center_y : float
        Light centre of the lens galaxy (pixels; x = column, y = row), the origin of the
        image-plane frame: pixel (col, row) is at ``((col - center_x) * pixel_scale,
        (row - center_y) * pixel_scale)`` arcsec.
    pixel_scale : float
        Arcsec per pixel.
    theta_e, q, phi : float
        SIE of :mod:`chitah.lensmodel.profiles` (Eq. 6): Einstein radius (arcsec, the
        semi-major-axis convention), axis ratio, position angle (radians, counter-clockwise
        from +x).
    mass_offset : (float, float)
        Mass centre minus light centre (arcsec); the shear is centred there too.
    gamma1, gamma2 : float
        External shear.
    source_x, source_y : float
        Source-plane position of the host centre (arcsec, relative to the light centre:
        the ``b`` of ``solve_lens_equation(b[0], b[1], theta_e, q, phi, mass_offset, ...)``).
    flux : float
        Unlensed total flux of the (infinite) Sersic.  The image holds ``flux`` times the
        host's total magnification, less what falls off the cutout.
    r_eff : float
        Half-light radius along the source's major axis (arcsec).
    n : float
        Sersic index.
    q_src : float
        Source axis ratio (minor/major).
    pa_src : float
        Source major-axis position angle (radians, counter-clockwise from +x, as ``phi``
        and as ``pa`` of :func:`chitah.sim.render.sersic`).
    psf : ndarray or None
        PSF stamp (odd size, unit sum), convolved with ``mode="same"``; None: no PSF.
    oversample : int
        Rays per pixel side on the base grid.  Cells near the images of the source centre
        (within ``CUSP_CELLS`` ray spacings in the source plane) are split further, down
        to ``0.01 r_eff``, so the Sersic cusp is integrated for any ``n`` and ``r_eff``
        (a uniform grid is not enough: at 15 rays per side an n = 4, 0.1" source is still
        off by up to 14%).  At the default 3 and 0.186"/pixel the total flux is within 1%
        (low by 0.2-0.7%) for ``0.02" <= r_eff <= 0.3"`` and ``n`` = 0.5 to 4, unlensed
        or lensed into arcs; about 6-8 ms for a 43 x 43 cutout.  The limit is the base
        grid: away from the cusp the profile must vary slowly on the scale
        ``pixel_scale / oversample`` (stretched by the inverse magnification: strongly
        demagnified images near the lens centre are the least accurate).

    Returns
    -------
    ndarray
        Image (flux units per pixel).
    """
    ny, nx = shape
    o = int(oversample)
    b = sersic_b(n)
    mx, my = mass_offset
    c, s = np.cos(pa_src), np.sin(pa_src)

    def profile(x, y):
        """Elliptical source radius (arcsec) and Sersic profile (1 at r_eff) at rays x, y."""
        ax, ay = sie_deflection(x, y, theta_e, q, phi, mx, my)
        sx, sy = shear_deflection(x, y, gamma1, gamma2, mx, my)
        dx, dy = x - ax - sx - source_x, y - ay - sy - source_y
        r = np.hypot(c * dx + s * dy, (-s * dx + c * dy) / q_src)
        return r, np.exp(-b * ((r / r_eff) ** (1.0 / n) - 1.0))

    sub = (np.arange(o) + 0.5) / o - 0.5
    x, y = np.meshgrid(((np.arange(nx)[:, None] + sub).ravel() - center_x) * pixel_scale,
                       ((np.arange(ny)[:, None] + sub).ravel() - center_y) * pixel_scale)
    h, w = pixel_scale / o, 1.0 / o**2  # cell size (arcsec) and weight in its pixel
    r, prof = profile(x, y)
    split = (r < CUSP_CELLS * h / q_src) & (h > MIN_CELL * r_eff)
    img = np.where(split, 0.0, prof).reshape(ny, o, nx, o).mean(axis=(1, 3)).ravel()
    pix = (np.arange(ny * o)[:, None] // o * nx + np.arange(nx * o) // o)[split]
    x, y = x[split], y[split]
    off = (np.arange(3) + 0.5) / 3 - 0.5
    for level in range(MAX_LEVELS):
        if x.size == 0:
            break
        x = (x[:, None] + h * np.tile(off, 3)).ravel()
        y = (y[:, None] + h * np.repeat(off, 3)).ravel()
        pix = np.repeat(pix, 9)
        h, w = h / 3, w / 9
        r, prof = profile(x, y)
        split = (r < CUSP_CELLS * h / q_src) & (h > MIN_CELL * r_eff) & (level < MAX_LEVELS - 1)
        img += w * np.bincount(pix[~split], prof[~split], minlength=ny * nx)
        x, y, pix = x[split], y[split], pix[split]
    # the analytic total of the profile (arcsec^2): 2 pi n q r_e^2 e^b b^-2n Gamma(2n)
    total = 2 * np.pi * n * q_src * r_eff**2 * np.exp(b) * b ** (-2 * n) * gamma(2 * n)
    img = img.reshape(ny, nx) * (flux * pixel_scale**2 / total)
    if psf is not None:
        img = fftconvolve(img, psf, mode="same")
    return img
