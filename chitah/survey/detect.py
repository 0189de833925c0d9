"""Source detection and measurement on a tile, block by block (photutils segmentation).

Memory does not grow with the tile: the tile is read in overlapping blocks, each
detected on its own, and a source is kept by the block whose core holds its centroid.
There is no deblending (it cut lenses into pieces re-centred on different things:
docs/survey.md); a segment's significant peaks far from its centroid are detected as
objects of their own (:func:`_sub_peaks`).
"""

from __future__ import annotations

import warnings

import numpy as np
from astropy.convolution import Gaussian2DKernel
from astropy.stats import sigma_clipped_stats
from astropy.table import Table, vstack
from astropy.utils.exceptions import AstropyUserWarning
from photutils.aperture import CircularAperture, aperture_photometry
from photutils.segmentation import SourceCatalog, detect_sources

from ..method.fftconv import fftconvolve

__all__ = ["detect_tile"]


def _blocks(n, size, margin):
    starts = list(range(0, n, size))
    return [(s, min(s + size, n), max(s - margin, 0), min(s + size + margin, n)) for s in starts]


def _measure_block(img, var, bad, nsigma, npixels, smooth_fwhm, background, pixel_scale):
    good = ~bad
    if good.sum() < 100:
        return None
    if background:
        _, med, _ = sigma_clipped_stats(img[good], sigma=3.0, maxiters=5)
        img = img - med
    if var is not None:
        noise = np.sqrt(np.where(good, var, np.nan))
    else:
        _, _, std = sigma_clipped_stats(img[good], sigma=3.0, maxiters=5)
        noise = np.full(img.shape, std)
    kernel = Gaussian2DKernel(smooth_fwhm / 2.3548).array
    work = np.where(good, img, 0.0)
    conv = fftconvolve(work, kernel, mode="same")
    # noise of the convolved image: sqrt(sum k^2) of the per-pixel noise (by a masked
    # region the transform's round-off can leave it below 0: NaN, no detection there)
    with np.errstate(invalid="ignore"):
        nconv = np.sqrt(fftconvolve(np.where(good, noise**2, 0.0), kernel**2, mode="same"))
    nconv = np.where(np.isfinite(nconv), nconv, np.inf)
    thresh = nsigma * nconv
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", AstropyUserWarning)
        seg = detect_sources(conv, thresh, n_pixels=npixels, mask=bad)
    if seg is None:
        return None
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        cat = SourceCatalog(work, seg, convolved_data=conv, error=np.where(good, noise, 0.0),
                            mask=bad)
        cols = {"x": cat.centroid[:, 0], "y": cat.centroid[:, 1],
                "flux": np.asarray(cat.segment_flux), "flux_err":
                    np.asarray(cat.segment_flux_err),
                "fwhm": np.asarray(cat.fwhm.value if hasattr(cat.fwhm, "value") else cat.fwhm),
                "ellipticity": np.asarray(cat.ellipticity.value if hasattr(cat.ellipticity, "value")
                                          else cat.ellipticity),
                "peak": np.asarray(cat.max_value), "area": np.asarray(
                    cat.area.value if hasattr(cat.area, "value") else cat.area)}
    t = Table(cols)
    t["sub_peak"] = np.zeros(len(t), bool)
    sub = _sub_peaks(conv, nconv, seg.data, np.asarray(cat.labels), cols["x"], cols["y"],
                     pixel_scale)
    if sub is not None:  # each a row of its own, with its segment's photometry
        parent, px, py = sub
        extra = t[parent]
        extra["x"], extra["y"] = px, py
        extra["sub_peak"] = True
        t = vstack([t, extra])
    return t, (img if background else None)


#: A segment's peak this far (arcsec) from its centroid is detected too ...
SUB_PEAK_SEPARATION = 1.5
#: ... where it is the highest point within this radius (arcsec) of the smoothed image
#: and this significant (sigma per smoothed pixel).
SUB_PEAK_RADIUS, SUB_PEAK_SNR = 1.0, 20.0


def _sub_peaks(conv, noise, segments, labels, cx, cy, pixel_scale):
    """The peaks of a segment that its centroid misses, as ``(segment row, x, y)``
    (pixels), or None (``segments``: the segmentation image; ``labels``, ``cx``, ``cy``:
    the label and centroid of each segment row).

    Detection has no deblending: a lens galaxy blended with a quasar image 1.5 mag
    brighter, or with a bright neighbour 3" away, is one segment whose centroid sits
    1.5-3" from the galaxy, beyond the decomposition's reach (``galaxy_radius`` 2").  Each
    such peak is an object of its own for the preselection, measured with its segment's
    photometry (the magnitude cut is on the whole object) and ``sub_peak`` True.  Where
    its analysis and its segment's end on the same galaxy, the release keeps one
    (:func:`chitah.steps.release.unique_objects`)."""
    from scipy.ndimage import maximum_filter

    window = 2 * max(1, int(round(SUB_PEAK_RADIUS / pixel_scale))) + 1
    snr = np.where(noise > 0, conv / np.where(noise > 0, noise, 1.0), 0.0)
    peak = (conv == maximum_filter(conv, size=window)) & (snr >= SUB_PEAK_SNR) \
        & (segments > 0)
    py, px = np.nonzero(peak)
    if not py.size:
        return None
    parent = np.searchsorted(labels, segments[py, px])
    far = np.hypot(px - cx[parent], py - cy[parent]) >= SUB_PEAK_SEPARATION / pixel_scale
    if not far.any():
        return None
    return parent[far], px[far].astype(float), py[far].astype(float)


def detect_tile(tile, *, nsigma=3.0, npixels=8, smooth_fwhm=2.0, background=False,
                block=1024, margin=64, forced=None, aperture_radius=1.0, zeropoint=30.0,
                progress=None):
    """Detect and measure sources on a :class:`chitah.io.tiles.Tile`.

    Parameters
    ----------
    tile : chitah.io.tiles.Tile
        The detection band.
    nsigma, npixels : float, int
        Detection threshold (sigma per smoothed pixel) and minimum area (pixels).
    smooth_fwhm : float
        FWHM (pixels) of the Gaussian smoothing before detection.
    background : bool
        Subtract a sigma-clipped median per block (tiles are expected sky-subtracted).
    block, margin : int
        Block side and overlap (pixels).
    forced : dict of str -> Tile, optional
        Other bands for forced aperture photometry at the detected positions (their
        ``x, y`` from the WCS).
    aperture_radius : float
        Radius (arcsec) of the forced and own aperture photometry.
    zeropoint : float or dict
        AB zero point (per band name when a dict).
    progress : callable, optional
        Called with the number of blocks done.

    Returns
    -------
    astropy.table.Table
        ``x, y`` (detection-band pixels), ``ra, dec`` (deg), ``flux, flux_err, mag``,
        ``fwhm`` (pixels), ``ellipticity``, ``peak``, ``area``, ``edge_dist`` (pixels to the
        tile edge), ``apflux_<band>``, ``apmag_<band>`` for the detection band and
        every forced band, and ``sub_peak`` (a segment's peak far from its centroid,
        :func:`_sub_peaks`, with the segment's photometry).
    """
    ny, nx = tile.shape
    zp = zeropoint if isinstance(zeropoint, dict) else {}
    tables = []
    for y_core0, y_core1, y0, y1 in _blocks(ny, block, margin):
        for x_core0, x_core1, x0, x1 in _blocks(nx, block, margin):
            img, var, bad = tile.read(y0, y1, x0, x1)
            out = _measure_block(img, var, bad, nsigma, npixels, smooth_fwhm, background,
                                 tile.pixel_scale)
            if progress is not None:
                progress(1)
            if out is None:
                continue
            t, _ = out
            t["x"] += x0
            t["y"] += y0
            keep = ((t["x"] >= x_core0 - 0.5) & (t["x"] < x_core1 - 0.5)
                    & (t["y"] >= y_core0 - 0.5) & (t["y"] < y_core1 - 0.5))
            tables.append(t[keep])
    if not tables:
        return _empty_table(tile.band, forced)
    t = vstack(tables)
    ra, dec = tile.wcs.wcs_pix2world(t["x"], t["y"], 0)
    t["ra"], t["dec"] = ra, dec
    t["mag"] = _mag(t["flux"], zp.get(tile.band, zeropoint if np.isscalar(zeropoint) else 30.0))
    t["edge_dist"] = np.minimum.reduce([t["x"], t["y"], nx - 1 - t["x"], ny - 1 - t["y"]])
    for band, other in {tile.band: tile, **(forced or {})}.items():
        flux = _aperture_fluxes(other, ra, dec, aperture_radius)
        t[f"apflux_{band}"] = flux
        t[f"apmag_{band}"] = _mag(flux, zp.get(band, zeropoint if np.isscalar(zeropoint)
                                               else 30.0))
    return t


def _mag(flux, zp):
    flux = np.asarray(flux, dtype=float)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(flux > 0, zp - 2.5 * np.log10(np.where(flux > 0, flux, 1.0)), np.nan)


def _aperture_fluxes(tile, ra, dec, radius, rows=256):
    """Aperture fluxes at sky positions (NaN off the tile or where a source's section of
    ``2 ceil(r) + 5`` pixels is all bad).  The sources are taken in row order, a band of
    ``rows`` rows at a time: the band's rows are read once (with the margin its apertures
    need) and measured in one :func:`photutils.aperture.aperture_photometry` call (one
    call per source, its overhead each time: 0.29 against 0.08 CPU-s per band of a
    2000-pixel tile)."""
    x, y = tile.wcs.wcs_world2pix(ra, dec, 0)
    r = radius / tile.pixel_scale
    h = int(np.ceil(r)) + 2
    ny, nx = tile.shape
    out = np.full(len(x), np.nan)
    ok = np.isfinite(x) & np.isfinite(y)
    ix, iy = np.zeros(len(x), int), np.zeros(len(x), int)
    ix[ok], iy[ok] = np.rint(x[ok]).astype(int), np.rint(y[ok]).astype(int)
    # a source's section, clipped to the tile (empty off it)
    sx0, sx1 = np.maximum(ix - h, 0), np.minimum(ix + h + 1, nx)
    sy0, sy1 = np.maximum(iy - h, 0), np.minimum(iy + h + 1, ny)
    ok &= (sx1 > sx0) & (sy1 > sy0)
    band = np.where(ok, iy // rows, -1)
    for b in np.unique(band[ok]):
        sel = np.flatnonzero(band == b)
        y0, y1 = int(sy0[sel].min()), int(sy1[sel].max())
        img, _, bad = tile.read(y0, y1, 0, nx)
        some = np.array([not bad[sy0[i] - y0:sy1[i] - y0, sx0[i]:sx1[i]].all() for i in sel])
        sel = sel[some]
        if not sel.size:
            continue
        ap = CircularAperture(np.column_stack([x[sel], y[sel] - y0]), r)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            res = aperture_photometry(np.where(bad, 0.0, img), ap, mask=bad)
        out[sel] = np.asarray(res["aperture_sum"], dtype=float)
    return out


def _empty_table(band, forced):
    names = ["x", "y", "flux", "flux_err", "fwhm", "ellipticity", "peak", "area", "ra", "dec",
             "mag", "edge_dist"]
    for b in [band, *(forced or {})]:
        names += [f"apflux_{b}", f"apmag_{b}"]
    return Table({**{n: np.zeros(0) for n in names}, "sub_peak": np.zeros(0, bool)})
