"""Cutouts of both bands on one pixel grid (the red band's), objects on the centre pixel.

The red-band cutout is a pixel-aligned section of its tile around the object's nearest
pixel (no resampling).  The blue band is cut from the same pixels when both tiles share
a grid; otherwise its section is resampled onto the red cutout's WCS with ``reproject``
(bilinear; fluxes per pixel scaled by the pixel-area ratio), and its PSF stamp resampled
to the red pixel scale.  Objects whose cutout crosses a tile edge are padded with NaN
(masked downstream) and flagged, never dropped.
"""

from __future__ import annotations

import warnings

import numpy as np
from reproject import reproject_interp
from scipy.ndimage import map_coordinates

__all__ = ["make_cutouts", "one_band_noise_message", "resample_psf", "same_grid"]


def one_band_noise_message(tile_blue, tile_red):
    """What the cutouts do when only one band's tile has a noise map: no variance for
    either band (the quasar image mixes both bands, so its variance needs both), the
    point-source fit weighted uniformly, as the paper does."""
    has, lacks = (tile_blue, tile_red) if tile_blue.noise is not None else (tile_red, tile_blue)
    return (f"{has.path} has a noise map but {lacks.path} has none: the cutouts carry no "
            f"variance for either band and the point-source fit weights pixels uniformly "
            f"(the paper's weighting); give both bands a noise map (VARIANCE/WEIGHT "
            f"extension or _var/_invvar sibling file) for inverse-variance weights")


def same_grid(a, b, tol=1e-3):
    """Whether two tiles' pixels coincide (tested through their WCSs)."""
    if a.shape != b.shape:
        return False
    ny, nx = a.shape
    px = np.array([0, nx - 1, 0, nx - 1, nx / 2])
    py = np.array([0, 0, ny - 1, ny - 1, ny / 2])
    ra, dec = a.wcs.wcs_pix2world(px, py, 0)
    qx, qy = b.wcs.wcs_world2pix(ra, dec, 0)
    return bool(np.all(np.hypot(qx - px, qy - py) < tol))


def resample_psf(psf, scale_in, scale_out):
    """A PSF stamp sampled at ``scale_in`` arcsec/pixel resampled to ``scale_out``."""
    if abs(scale_in / scale_out - 1) < 1e-6:
        return psf
    n_in = psf.shape[0]
    half_out = int(np.ceil((n_in // 2) * scale_in / scale_out))
    g = np.arange(-half_out, half_out + 1) * scale_out / scale_in + n_in // 2
    yy, xx = np.meshgrid(g, g, indexing="ij")
    out = np.clip(map_coordinates(psf, [yy, xx], order=3, mode="constant"), 0.0, None)
    return out / out.sum()


def _section(tile, ix, iy, h):
    """(image, variance, bad) of pixels [iy-h, iy+h] x [ix-h, ix+h], NaN-padded (``tile``: a
    :class:`chitah.io.tiles.Tile` or its :meth:`~chitah.io.tiles.Tile.strips`)."""
    n = 2 * h + 1
    img = np.full((n, n), np.nan)
    var = np.full((n, n), np.inf)
    bad = np.ones((n, n), dtype=bool)
    y0, x0 = iy - h, ix - h
    im, vr, bd = tile.read(y0, y0 + n, x0, x0 + n)
    ya, xa = max(y0, 0) - y0, max(x0, 0) - x0
    sl = (slice(ya, ya + im.shape[0]), slice(xa, xa + im.shape[1]))
    img[sl], bad[sl] = im, bd
    if vr is not None:
        var[sl] = vr
    edge = im.shape != (n, n)
    return img, (var if vr is not None else None), bad, edge


#: The sky side (arcsec) of a cutout whose size in pixels is not given: a lens's galaxy
#: and images (theta_e up to ~2.5") with the PSF's wings about them.
CUTOUT_ARCSEC = 8.0
#: The cutout sides (pixels) the workflow's schema allows for ``cutouts.size``.
CUTOUT_SIDES = (11, 201)


def cutout_side(pixel_scale, arcsec=CUTOUT_ARCSEC):
    """The odd number of pixels nearest ``arcsec`` at ``pixel_scale``, within
    :data:`CUTOUT_SIDES`.

    Parameters
    ----------
    pixel_scale : float
        Arcsec per pixel.
    arcsec : float
        Side on the sky (arcsec).

    Returns
    -------
    int
        43 at CFHTLS's 0.186", 47 at HSC's 0.168", 31 at DES's 0.263" for 8"; 11 from
        about 0.7"/pixel and 201 below about 0.04".
    """
    n = arcsec / float(pixel_scale)
    side = int(2 * np.floor((n - 1) / 2 + 0.5) + 1)
    return int(np.clip(side, *CUTOUT_SIDES))


def make_cutouts(tile_blue, tile_red, ra, dec, size):
    """Cutouts of both bands around sky positions, on the red band's pixel grid.

    Parameters
    ----------
    tile_blue, tile_red : chitah.io.tiles.Tile
    ra, dec : array_like
        Object positions (deg).
    size : int or None
        Cutout side (odd, red-band pixels); None: :data:`CUTOUT_ARCSEC` at the red tile's
        pixel scale (:func:`cutout_side`).

    Returns
    -------
    dict
        ``blue``, ``red`` (N, size, size) images with NaN where masked or off the tile;
        ``var_blue``, ``var_red`` (or None: both None, with a warning, when only one
        tile has a noise map); ``edge`` (N,) bool; ``x``, ``y`` (red-tile
        pixel of each cutout centre); ``pixel_scale`` (arcsec, red band); ``same_grid``.
    """
    if size is None:
        size = cutout_side(tile_red.pixel_scale)
    if size % 2 == 0:
        raise ValueError(f"cutout size must be odd, got {size}")
    h = size // 2
    x, y = tile_red.wcs.wcs_world2pix(np.asarray(ra, float), np.asarray(dec, float), 0)
    ix, iy = np.rint(x).astype(int), np.rint(y).astype(int)
    n = ix.size
    shared = same_grid(tile_blue, tile_red)
    have_var = tile_blue.noise is not None and tile_red.noise is not None
    if not have_var and (tile_blue.noise is not None or tile_red.noise is not None):
        warnings.warn(one_band_noise_message(tile_blue, tile_red), UserWarning, stacklevel=2)
    out = {k: np.full((n, size, size), np.nan) for k in ("blue", "red")}
    vout = {k: np.full((n, size, size), np.inf) for k in ("blue", "red")} if have_var else None
    edge = np.zeros(n, dtype=bool)
    area = (tile_red.pixel_scale / tile_blue.pixel_scale) ** 2
    # in row order, from strips of each tile read once (the same pixels as by section)
    red_strips, blue_strips = tile_red.strips(), tile_blue.strips() if shared else None
    for i in np.argsort(iy, kind="stable"):
        img, var, bad, e = _section(red_strips, ix[i], iy[i], h)
        out["red"][i] = np.where(bad, np.nan, img)
        if have_var:
            vout["red"][i] = np.where(bad, np.inf, var)
        if shared:
            bimg, bvar, bbad, be = _section(blue_strips, ix[i], iy[i], h)
        else:
            bimg, bvar, bbad, be = _resampled(tile_blue, tile_red, ix[i], iy[i], h, area)
        out["blue"][i] = np.where(bbad, np.nan, bimg)
        if have_var:
            vout["blue"][i] = np.where(bbad, np.inf, bvar)
        edge[i] = e or be
    return {"blue": out["blue"], "red": out["red"],
            "var_blue": None if vout is None else vout["blue"],
            "var_red": None if vout is None else vout["red"], "edge": edge,
            "x": ix, "y": iy, "pixel_scale": tile_red.pixel_scale, "same_grid": shared}


def window_wcs(wcs, x0, y0, nx, ny):
    """The WCS of a window of an image, which may start before its first column or row.

    (``astropy.wcs.WCS.slice`` counts a negative start from the far end when the WCS knows
    its image's shape, as numpy does: a window over the low edge then had its WCS from the
    opposite side of the tile.)

    Parameters
    ----------
    wcs : astropy.wcs.WCS
        The image's (SIP distortion included).
    x0, y0 : int
        The image pixel (column, row) of the window's pixel (0, 0).
    nx, ny : int
        The window's size (columns, rows).

    Returns
    -------
    astropy.wcs.WCS
        With ``pixel_shape`` ``(nx, ny)``.
    """
    from astropy.wcs import Sip

    x0, y0 = int(np.floor(x0)), int(np.floor(y0))
    lo = (max(y0, 0), max(x0, 0))
    out = wcs.slice((slice(lo[0], lo[0] + ny), slice(lo[1], lo[1] + nx)))
    shift = np.array([min(x0, 0), min(y0, 0)], float)  # x, y
    if shift.any():
        out.wcs.crpix = out.wcs.crpix - shift
        if out.sip is not None:
            out.sip = Sip(out.sip.a, out.sip.b, out.sip.ap, out.sip.bp, out.sip.crpix - shift)
    out.pixel_shape = (nx, ny)
    return out


def _resampled(tile_blue, tile_red, ix, iy, h, area):
    n = 2 * h + 1
    wcs_out = window_wcs(tile_red.wcs, ix - h, iy - h, n, n)
    g = np.linspace(-0.5, n - 0.5, 7)
    cy, cx = np.meshgrid(g, g, indexing="ij")
    ra, dec = wcs_out.wcs_pix2world(cx.ravel(), cy.ravel(), 0)
    bx, by = tile_blue.wcs.wcs_world2pix(ra, dec, 0)
    x0, x1 = int(np.floor(np.nanmin(bx))) - 2, int(np.ceil(np.nanmax(bx))) + 3
    y0, y1 = int(np.floor(np.nanmin(by))) - 2, int(np.ceil(np.nanmax(by))) + 3
    img, var, bad = tile_blue.read(y0, y1, x0, x1)
    ny, nx = tile_blue.shape
    edge = x0 < 0 or y0 < 0 or x1 > nx or y1 > ny
    if img.size == 0:
        return np.full((n, n), np.nan), None, np.ones((n, n), bool), True
    wcs_in = tile_blue.wcs.slice((slice(max(y0, 0), max(y0, 0) + img.shape[0]),
                                  slice(max(x0, 0), max(x0, 0) + img.shape[1])))

    def rep(a):
        r, foot = reproject_interp((a, wcs_in), wcs_out, shape_out=(n, n), order="bilinear")
        return r, foot

    clean = np.where(bad, 0.0, img)
    out, foot = rep(clean)
    badf, _ = rep(bad.astype(float))
    newbad = (foot < 0.999) | ~np.isfinite(out) | (badf > 0.01)
    v = None
    if var is not None:
        vv, _ = rep(np.where(bad | ~np.isfinite(var), 0.0, var))
        v = vv * area**2
    return out * area, v, newbad, edge
