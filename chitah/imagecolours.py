"""The colours of a lens candidate's images: one quasar, one colour.

The images of a lensed quasar are the same quasar seen along different paths: their
colours agree to a few tenths of a magnitude (chromatic microlensing, differential dust).
The point sources of a chance alignment - a star beside a galaxy and the galaxy's own
centre, two unrelated blue objects - need not.  The separation of Table 1 cannot see
this (it assigns every pixel one of two colours), so the colours are measured on the
PSF-matched cutouts themselves: in each band, a linear fit of the PSF at every image and
round Sersics of three sizes at the lens centre (the same shapes in both bands, so that
the galaxy's light under an image is taken out of both alike, their mix free per band,
so that a colour gradient is followed), fluxes free per band.
"""

from __future__ import annotations

import numpy as np

from .decompose import _galaxy_template, _stamp_at
from .pointsources import ShiftedPSF

__all__ = ["colour_difference", "image_colours"]

#: Half-light radii (in FWHM) of the round Sersic templates of the lens galaxy, fitted
#: with free fluxes in each band: together they follow the galaxy's profile and its
#: colour gradient, which one template of fixed size does not (its misfit under a faint
#: image near the lens moves that image's colour towards the galaxy's).
_GALAXY_SIZES = (0.4, 1.0, 2.5)


def image_colours(g, z, var_g, var_z, bad, psf, x, y, lens_x, lens_y, fwhm):
    """Blue - red colours (magnitudes, the bands' own units) of point sources and a lens.

    Parameters
    ----------
    g, z : ndarray, (ny, nx)
        PSF-matched cutouts.
    var_g, var_z : ndarray or None
        Their variances (None: uniform weights).
    bad : ndarray of bool
        Masked pixels.
    psf : ShiftedPSF
        The matched PSF.
    x, y : array_like
        Image positions (pixels).
    lens_x, lens_y : float
        Lens centre (pixels).
    fwhm : float
        Matched PSF FWHM (pixels): the galaxy template's half-light radius.

    Returns
    -------
    colours, errors : ndarray, (n,)
        ``-2.5 log10(flux_g / flux_z)`` of each image, with 1-sigma errors (NaN where a
        flux is not positive).
    """
    ny, nx = g.shape
    x, y = np.atleast_1d(np.asarray(x, float)), np.atleast_1d(np.asarray(y, float))
    basis = [_stamp_at(psf, xi - np.rint(xi), yi - np.rint(yi), int(np.rint(xi)),
                       int(np.rint(yi)), (ny, nx)) for xi, yi in zip(x, y, strict=True)]
    for size in _GALAXY_SIZES:
        galaxy = ShiftedPSF(_galaxy_template(psf.stamp / psf.stamp.sum(), size * fwhm))
        basis.append(_stamp_at(galaxy, lens_x - np.rint(lens_x), lens_y - np.rint(lens_y),
                               int(np.rint(lens_x)), int(np.rint(lens_y)), (ny, nx)))
    a = np.array(basis).reshape(len(basis), -1)
    fluxes, sigmas = [], []
    for img, var in ((g, var_g), (z, var_z)):
        w = np.ones(img.shape) if var is None else np.where(var > 0, 1.0 / np.where(
            var > 0, var, 1.0), 0.0)
        w = np.where(bad | ~np.isfinite(img), 0.0, w).ravel()
        sw = np.sqrt(w)
        design = (a * sw).T
        amp, *_ = np.linalg.lstsq(design, np.where(np.isfinite(img), img, 0.0).ravel() * sw,
                                  rcond=None)
        cov = np.linalg.pinv(design.T @ design)
        fluxes.append(amp)
        sigmas.append(np.sqrt(np.clip(np.diag(cov), 0.0, None)))
    n = x.size
    (fg, fz), (sg, sz) = (f[:n] for f in fluxes), (e[:n] for e in sigmas)
    with np.errstate(divide="ignore", invalid="ignore"):
        ok = (fg > 0) & (fz > 0)
        colours = np.where(ok, -2.5 * np.log10(np.where(ok, fg / fz, 1.0)), np.nan)
        errors = np.where(ok, 1.0857 * np.hypot(sg / fg, sz / fz), np.nan)
    return colours, errors


def colour_difference(colours, errors):
    """The largest colour difference between two images and its significance (sigma);
    images without a colour are left out (NaN, NaN with fewer than two)."""
    c, e = np.asarray(colours, float), np.asarray(errors, float)
    ok = np.isfinite(c) & np.isfinite(e)
    if ok.sum() < 2:
        return np.nan, np.nan
    c, e = c[ok], e[ok]
    i, j = int(np.argmax(c)), int(np.argmin(c))
    d = float(c[i] - c[j])
    return d, d / float(np.hypot(e[i], e[j])) if d > 0 else 0.0
