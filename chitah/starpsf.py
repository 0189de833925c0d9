"""PSFs from field stars (photutils ``EPSFBuilder``), or from a user's model.

Star selection rule (documented, configurable): sources within ``fwhm_tol`` of the
stellar locus (the median FWHM of the compact end of bright sources), round
(ellipticity < ``max_ellipticity``), well measured (S/N > ``snr_min``), unsaturated
(peak below ``saturation``), isolated (no other source within ``isolation`` arcsec) and
away from the tile edge; the brightest ``max_stars`` of them are stacked.
"""

from __future__ import annotations

import warnings

import numpy as np
from astropy.nddata import NDData
from astropy.table import Table

from .preselect import star_locus
from .psf import gaussian_psf, psf_fwhm

__all__ = ["PSFError", "build_psf", "psfex_stamp", "select_stars"]


class PSFError(ValueError):
    """No usable PSF (too few stars, a bad model)."""


def _nearest_neighbour(x, y):
    """Distance (pixels) from every point to its nearest other point (inf when alone).

    A k-d tree: memory linear in the number of detections (a real tile has 10^4-10^5).
    """
    if len(x) < 2:
        return np.full(len(x), np.inf)
    from scipy.spatial import cKDTree

    d, _ = cKDTree(np.column_stack([x, y])).query(np.column_stack([x, y]), k=2)
    return d[:, 1]


def select_stars(table, shape, pixel_scale, *, fwhm_tol=0.15, max_ellipticity=0.2,
                 snr_min=50.0, saturation=np.inf, isolation=3.0, edge=20, max_stars=60):
    """Indices of the detections that are good PSF stars (see the module docstring)."""
    n = len(table)
    if n == 0:
        return np.zeros(0, dtype=int)
    locus = star_locus(table)
    f = np.asarray(table["fwhm"], dtype=float)
    snr = np.asarray(table["flux"]) / np.maximum(np.asarray(table["flux_err"]), 1e-300)
    x, y = np.asarray(table["x"], dtype=float), np.asarray(table["y"], dtype=float)
    ny, nx = shape
    ok = (np.abs(f / locus - 1) < fwhm_tol) & (np.asarray(table["ellipticity"]) < max_ellipticity)
    ok &= (snr > snr_min) & (np.asarray(table["peak"]) < saturation)
    ok &= (x > edge) & (y > edge) & (x < nx - 1 - edge) & (y < ny - 1 - edge)
    ok &= _nearest_neighbour(x, y) * pixel_scale > isolation
    idx = np.flatnonzero(ok)
    return idx[np.argsort(-np.asarray(table["flux"])[idx])][:max_stars]


def build_psf(tile, table, *, size=31, oversampling=2, maxiters=8, min_stars=5, fallback=None,
              **select):
    """An ePSF stamp of ``tile`` from its field stars.

    Parameters
    ----------
    tile : chitah.io.tiles.Tile
    table : astropy.table.Table
        Detections of the tile (``x, y, flux, flux_err, fwhm, ellipticity, peak``).
    size : int
        Side of the stamp (odd, native pixels).
    oversampling, maxiters : int
        Of ``photutils.psf.EPSFBuilder``.
    min_stars : int
        Fewer usable stars is a failure.
    fallback : float, optional
        FWHM (arcsec) of a Gaussian PSF to use on failure instead of raising.
    **select
        Passed to :func:`select_stars`.

    Returns
    -------
    psf : ndarray (size, size)
    info : dict
        ``n_stars``, ``fwhm_pix``, ``fwhm_arcsec``, ``method`` ("epsf" or "fallback").

    Raises
    ------
    PSFError
        With fewer than ``min_stars`` stars and no fallback, naming the tile.
    """
    if size % 2 == 0:
        raise PSFError(f"PSF size must be odd, got {size}")
    idx = select_stars(table, tile.shape, tile.pixel_scale, **select)
    if len(idx) < min_stars:
        msg = (f"{tile.path}: only {len(idx)} usable PSF stars (need {min_stars}); "
               f"relax the star selection or set a fallback PSF FWHM in the config")
        if fallback is None:
            raise PSFError(msg)
        psf = gaussian_psf(size, fallback / tile.pixel_scale)
        return psf, {"n_stars": int(len(idx)), "fwhm_pix": psf_fwhm(psf),
                     "fwhm_arcsec": psf_fwhm(psf) * tile.pixel_scale, "method": "fallback",
                     "note": msg}
    from photutils.psf import EPSFBuilder, extract_stars

    h = size // 2 + 2
    data, cats = [], []
    for i in idx:
        x, y = float(table["x"][i]), float(table["y"][i])
        ix, iy = int(round(x)), int(round(y))
        img, _, bad = tile.read(iy - h, iy + h + 1, ix - h, ix + h + 1)
        if img.shape != (2 * h + 1, 2 * h + 1) or bad.any():
            continue
        data.append(NDData(img))
        cats.append(Table({"x": [x - (ix - h)], "y": [y - (iy - h)]}))
    if len(data) < min_stars:
        if fallback is None:
            raise PSFError(f"{tile.path}: only {len(data)} clean PSF star stamps "
                           f"(need {min_stars})")
        return build_psf(tile, table[:0], size=size, fallback=fallback, min_stars=min_stars)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        stars = extract_stars(data, cats, size=size)
        res = EPSFBuilder(oversampling=oversampling, maxiters=maxiters, progress_bar=False)(stars)
    epsf = res[0]
    yy, xx = np.mgrid[-(size // 2):size // 2 + 1, -(size // 2):size // 2 + 1]
    psf = np.asarray(epsf.evaluate(xx, yy, flux=1.0, x_0=0.0, y_0=0.0), dtype=float)
    psf = np.clip(psf, 0.0, None)
    psf /= psf.sum()
    f = psf_fwhm(psf)
    return psf, {"n_stars": int(len(stars)), "fwhm_pix": f, "fwhm_arcsec": f * tile.pixel_scale,
                 "method": "epsf"}


def psfex_stamp(path, x=0.0, y=0.0, size=None):
    """The PSF of a PSFEx model (``.psf``/FITS table) at pixel ``(x, y)``, native sampling.

    Polynomial PSFEx models (``POLNAME1/2``, ``POLZERO``, ``POLSCAL``, ``POLDEG``) are
    evaluated at the position, then resampled from ``PSF_SAMP`` to native pixels.
    """
    from astropy.io import fits
    from scipy.ndimage import map_coordinates

    with fits.open(path) as hdul:
        hdu = next((h for h in hdul if isinstance(h, fits.BinTableHDU)), None)
        if hdu is None:
            raise PSFError(f"{path}: no PSFEx table")
        hdr = hdu.header
        comps = np.asarray(hdu.data["PSF_MASK"][0], dtype=float)
    deg = int(hdr.get("POLDEG1", 0))
    samp = float(hdr.get("PSF_SAMP", 1.0))
    terms = [1.0]
    if deg > 0:
        dx = (x - hdr.get("POLZERO1", 0.0)) / hdr.get("POLSCAL1", 1.0)
        dy = (y - hdr.get("POLZERO2", 0.0)) / hdr.get("POLSCAL2", 1.0)
        terms = [dx**i * dy**j for j in range(deg + 1) for i in range(deg + 1 - j)]
    if comps.ndim == 2:
        comps = comps[None]
    model = np.tensordot(np.asarray(terms[: comps.shape[0]]), comps[: len(terms)], axes=1)
    n = model.shape[0]
    size = size or int(2 * ((n * samp) // 2) + 1)
    if size % 2 == 0:
        size += 1
    c = (n - 1) / 2.0
    g = (np.arange(size) - size // 2) / samp + c
    yy, xx = np.meshgrid(g, g, indexing="ij")
    stamp = map_coordinates(model, [yy, xx], order=3, mode="constant")
    stamp = np.clip(stamp, 0, None)
    if not stamp.sum() > 0:
        raise PSFError(f"{path}: the PSFEx model evaluates to zero")
    return stamp / stamp.sum()
