"""PSFs from field stars (a Fourier-registered stack, or photutils ``EPSFBuilder``), or
from a user's model.

Star selection rule (documented, configurable): sources within ``conc_tol`` of the
stellar locus in peak-to-flux ratio (:func:`concentration_locus`), round
(ellipticity < ``max_ellipticity``), well measured (S/N > ``snr_min``), unsaturated
(peak below ``saturation``), isolated (no other source within ``isolation`` arcsec) and
away from the tile edge; the brightest ``max_stars`` of them are stacked.
"""

from __future__ import annotations

import warnings

import numpy as np
from astropy.nddata import NDData
from astropy.table import Table

from ..method.psf import gaussian_psf, moffat_psf, psf_fwhm

__all__ = ["METHODS", "PSFError", "PSFFallbackWarning", "build_psf", "concentration_locus",
           "psfex_stamp", "select_stars", "star_locus"]


class PSFError(ValueError):
    """No usable PSF (too few stars, a bad model)."""


class PSFFallbackWarning(UserWarning):
    """A tile's PSF is the fallback (too few stars for a stack): its message names the
    tile and what was used, for callers to filter or log."""


def star_locus(table, *, snr_min=30.0):
    """Median FWHM (pixels) of bright compact sources: the stellar locus of the tile."""
    snr = np.asarray(table["flux"]) / np.maximum(np.asarray(table["flux_err"]), 1e-300)
    f = np.asarray(table["fwhm"], dtype=float)
    sel = (snr > snr_min) & np.isfinite(f) & (f > 0)
    if sel.sum() < 3:
        return float(np.nanmedian(f)) if np.isfinite(f).any() else np.nan
    low = f[sel] <= np.percentile(f[sel], 40)  # stars: the compact end
    return float(np.median(f[sel][low]))


def _nearest_neighbour(x, y):
    """Distance (pixels) from every point to its nearest other point (inf when alone).

    A k-d tree: memory linear in the number of detections (a real tile has 10^4-10^5).
    """
    if len(x) < 2:
        return np.full(len(x), np.inf)
    from scipy.spatial import cKDTree

    d, _ = cKDTree(np.column_stack([x, y])).query(np.column_stack([x, y]), k=2)
    return d[:, 1]


def _measures(table, max_ellipticity, saturation):
    """``flux``, ``snr``, ``conc = peak / flux`` of every detection, and which are usable
    as stars at all (finite concentration, round, unsaturated)."""
    flux = np.asarray(table["flux"], float)
    snr = flux / np.maximum(np.asarray(table["flux_err"], float), 1e-300)
    conc = np.asarray(table["peak"], float) / np.where(flux > 0, flux, np.nan)
    with np.errstate(invalid="ignore"):
        usable = np.isfinite(conc) & (conc > 0)
        usable &= np.asarray(table["ellipticity"], float) < max_ellipticity
        usable &= np.asarray(table["peak"], float) < saturation
    return flux, snr, conc, usable


def concentration_locus(table, *, snr_min=100.0, top=0.1, max_ellipticity=0.2,
                        saturation=np.inf, tol=0.15):
    """Peak-to-flux ratio of the tile's stars.

    Point sources share one ``peak / flux`` (the PSF's peak fraction) whatever their
    brightness, galaxies have less; unlike a FWHM locus it does not need stars to
    outnumber galaxies among the bright sources (a deep field's galaxies do).  Start at
    the median of the most concentrated ``top`` fraction (at least five) of the round,
    unsaturated sources with S/N > ``snr_min`` (30 when fewer than five have that), then
    move to the median of the sources within ``tol`` of it, three times.  Elongated
    sources are left out (a saturated star's bleed trail is both sharp and elongated: in a
    small tile two of them set the locus above every star), and so are faint ones (noise
    sharpens a faint star's peak by 10-20% at S/N 50, beyond the locus's width).

    Where fewer than five of those sources are stars (a tile with few bright stars, or
    one whose stars a masked region hides), the median of the top five falls between the
    stars and the galaxies and its window keeps too few stars.  So the same moves are also
    started from each of those most concentrated sources, and a more concentrated locus
    whose window holds more sources replaces it: the stars' clump.  (On the 109 tiles of
    the survey benchmark's releases, HSC- and DES-like ones included, the locus is the
    same; on a tile with a sixth of it masked, 0.0326 -> 0.0381, the unmasked tile's
    0.0373, and 2 -> 8 stars.)  And where a bright round source is sharper than the locus
    by more than twice ``tol`` and another round source of S/N > 30 is within ``tol`` of
    it (one or two bright stars among galaxies, 600 stars per deg^2), the locus is that
    source's: none of the 162 tiles of the benchmark's and the hostile tests' other
    releases has one.
    """
    _, snr, conc, base = _measures(table, max_ellipticity, saturation)
    sel = base & (snr > snr_min)
    if sel.sum() < 5:
        sel = base & (snr > 30.0)
    if sel.sum() < 3:
        return np.nan
    c = np.sort(conc[sel])[::-1]

    def settle(locus):
        for _ in range(3):
            near = c[np.abs(c / locus - 1) < tol]
            if near.size:
                locus = float(np.median(near))
        return locus, int(np.sum(np.abs(c / locus - 1) < tol))

    k = max(5, int(np.ceil(top * c.size)))
    locus, n = settle(float(np.median(c[:k])))
    start = locus
    for v in c[:k]:
        other, m = settle(float(v))
        if m > n and other > start:
            locus, n = other, m
    if c[0] > locus * (1 + 2 * tol):
        # a point source is the sharpest thing on a tile: a locus below a bright, round
        # source is galaxies' (a tile with one or two bright stars), so the locus is that
        # source's, whose window then holds what stars there are (too few: the tile says
        # so, rather than a PSF of compact galaxies 1.5 times too wide) -- where it has
        # company (another round source of S/N > 30 within ``tol``): one sharp source
        # alone is an artefact (a hot pixel, a star cut by a mask), not the stars
        faint = conc[base & (snr > 30.0)]
        if np.sum(np.abs(faint / c[0] - 1) < tol) >= 2:
            locus = settle(float(c[0]))[0]
    return locus


def select_stars(table, shape, pixel_scale, *, conc_tol=0.15, max_ellipticity=0.2,
                 snr_min=50.0, saturation=np.inf, isolation=3.0, edge=20, max_stars=60):
    """Indices of the detections that are good PSF stars (see the module docstring)."""
    n = len(table)
    if n == 0:
        return np.zeros(0, dtype=int)
    locus = concentration_locus(table, max_ellipticity=max_ellipticity,
                                saturation=saturation, tol=conc_tol)
    flux, snr, conc, usable = _measures(table, max_ellipticity, saturation)
    x, y = np.asarray(table["x"], dtype=float), np.asarray(table["y"], dtype=float)
    ny, nx = shape
    with np.errstate(invalid="ignore"):
        ok = usable & (np.abs(conc / locus - 1) < conc_tol) & (snr > snr_min)
    ok &= (x > edge) & (y > edge) & (x < nx - 1 - edge) & (y < ny - 1 - edge)
    ok &= _nearest_neighbour(x, y) * pixel_scale > isolation
    idx = np.flatnonzero(ok)
    return idx[np.argsort(-flux[idx])][:max_stars]


#: How a PSF is built from its stars (:func:`build_psf`).
METHODS = ("stack", "epsf")


def build_psf(tile, table, *, size=31, method="stack", oversampling=None, maxiters=8,
              min_stars=5, fallback=None, band_snr_min=30.0, **select):
    """The PSF stamp of ``tile`` from its field stars.

    Parameters
    ----------
    tile : chitah.io.tiles.Tile
    table : astropy.table.Table
        Detections of the tile (``x, y, flux, flux_err, fwhm, ellipticity, peak``).
    size : int
        Side of the stamp (odd, native pixels).
    method : {"stack", "epsf"}
        "stack": each star centred by a 2-D Gaussian fit (``photutils.centroids
        .centroid_2dg``), shifted onto the stamp's centre by the Fourier shift theorem
        (no interpolation blur), normalised, and median-stacked.  "epsf": photutils'
        ``EPSFBuilder``.  On the survey benchmark's tiles (6-16 usable stars) the stack
        is within 0.02" of the true FWHM in every tile and band, the ePSF 0.03-0.05" too
        wide at ``oversampling=1`` and, at ``oversampling=2``, twice 0.3" too narrow (a
        noise-dominated core); with 60 stars both are good (``benchmarks`` note in
        ``docs/scaling.md``).
    oversampling : int, optional
        Of ``EPSFBuilder``; default 2 with at least 20 clean stars, else 1.
    maxiters : int
        Of ``EPSFBuilder``.
    min_stars : int
        Fewer usable stars is a failure.
    fallback : float, optional
        Instead of raising with too few stars: a Moffat fitted to the stars there are
        (:func:`_moffat_fit`) where its FWHM is within a factor 1.5 of this one (arcsec),
        else a Gaussian of this FWHM; either way with a warning naming the tile and what
        was used (``info["note"]``).
    band_snr_min : float
        Least signal-to-noise ratio of a star in *this* band (within 1.5" of it): the
        stars are chosen on the detection band, where a red star can be bright and its
        blue image faint.
    **select
        Passed to :func:`select_stars`.

    Returns
    -------
    psf : ndarray (size, size)
    info : dict
        ``n_stars``, ``fwhm_pix``, ``fwhm_arcsec``, ``method`` (the method, or "fallback",
        then also ``fallback``: "moffat_fit" or "gaussian", and ``note``: why and what).

    Raises
    ------
    PSFError
        With fewer than ``min_stars`` stars and no fallback, naming the tile.
    """
    if size % 2 == 0:
        raise PSFError(f"PSF size must be odd, got {size}")
    if method not in METHODS:
        raise PSFError(f"PSF method must be one of {METHODS}, got {method!r}")
    idx = select_stars(table, tile.shape, tile.pixel_scale, **select)
    h = size // 2 + 4
    stamps = []
    yy, xx = np.mgrid[-h:h + 1, -h:h + 1]
    core = np.hypot(xx, yy) <= 1.5 / tile.pixel_scale
    xs, ys = (np.asarray(table[c], float)[idx] for c in ("x", "y"))
    ixs, iys = np.rint(xs).astype(int), np.rint(ys).astype(int)
    strips, read = tile.strips(), [None] * len(idx)  # read in row order, used in idx order
    for k in np.argsort(iys, kind="stable"):
        read[k] = strips.read(iys[k] - h, iys[k] + h + 1, ixs[k] - h, ixs[k] + h + 1)
    for k in range(len(idx)):
        x, y, ix, iy = xs[k], ys[k], int(ixs[k]), int(iys[k])
        img, var, bad = read[k]
        read[k] = None
        if img.shape != (2 * h + 1, 2 * h + 1) or bad.any():
            continue
        noise = np.sqrt(np.sum(var[core])) if var is not None else \
            1.4826 * np.median(np.abs(img[~core] - np.median(img[~core]))) * np.sqrt(core.sum())
        if not np.sum(img[core]) > band_snr_min * noise:
            continue
        stamps.append((img, x - (ix - h), y - (iy - h)))
    if len(stamps) < min_stars:
        msg = (f"{tile.path}: only {len(stamps)} usable PSF stars (isolated, unsaturated, "
               f"S/N > {band_snr_min:g} in band {tile.band}; need {min_stars}); relax the "
               f"star selection or set psf.fallback_fwhm (arcsec) in the config")
        if fallback is None:
            raise PSFError(msg)
        fit = _moffat_fit(stamps, 1.5 / tile.pixel_scale, 2.5 / tile.pixel_scale) \
            if stamps else None
        psf = None if fit is None else moffat_psf(size, *fit)
        if psf is not None and not 1 / 1.5 < psf_fwhm(psf) * tile.pixel_scale / fallback < 1.5:
            fit = psf = None  # not the seeing the config expects: galaxies taken for stars
        if fit is not None:  # the stars there are: their seeing, a smooth profile
            how = f"a Moffat (alpha {fit[0]:.2f} px, beta {fit[1]:.2f}) fitted to them"
        else:
            psf = gaussian_psf(size, fallback / tile.pixel_scale)
            how = f"a Gaussian of psf.fallback_fwhm = {fallback:g}\""
        warnings.warn(f"{msg}: using {how}", PSFFallbackWarning, stacklevel=2)
        return psf, {"n_stars": len(stamps), "fwhm_pix": psf_fwhm(psf),
                     "fwhm_arcsec": psf_fwhm(psf) * tile.pixel_scale, "method": "fallback",
                     "fallback": "moffat_fit" if fit is not None else "gaussian",
                     "note": f"{msg}: using {how}"}
    if method == "stack":
        psf = _registered_stack(stamps, size)
        info = {}
    else:
        psf, info = _epsf(stamps, size, oversampling, maxiters)
    psf = np.clip(psf, 0.0, None)
    psf /= psf.sum()
    f = psf_fwhm(psf)
    return psf, {"n_stars": len(stamps), "fwhm_pix": f, "fwhm_arcsec": f * tile.pixel_scale,
                 "method": method, **info}


def _moffat_fit(stamps, core_radius, fit_radius):
    """``(alpha, beta)`` (pixels) of the circular Moffat that fits the ``stamps``
    (``(image, x, y)``: each star with its own flux and background, centred on its light
    within ``core_radius`` of ``(x, y)``, fitted within ``fit_radius`` of that centre;
    pixels), or None where the fit fails.  The fallback of a tile with too few stars for a
    stack: a parametric profile, the usual model of seeing (Trujillo et al. 2001), with
    the stars' width and wings; a Gaussian lacks the wings, which the point-source fits
    then read as extra sources."""
    from scipy.optimize import least_squares

    data = []
    for img, x, y in stamps:
        yy, xx = np.indices(img.shape, dtype=float)
        r0 = np.hypot(xx - x, yy - y)
        w = np.where(r0 <= core_radius, np.clip(img - np.median(img), 0.0, None), 0.0)
        c = (np.sum(w * xx) / w.sum(), np.sum(w * yy) / w.sum()) if w.sum() > 0 else (x, y)
        edge = np.concatenate([img[:3].ravel(), img[-3:].ravel(), img[:, :3].ravel(),
                               img[:, -3:].ravel()])
        sigma = 1.4826 * np.median(np.abs(edge - np.median(edge))) or 1.0
        # the star within ``fit_radius`` (a neighbour, 3" or more away, mostly outside)
        disc = (np.hypot(xx - c[0], yy - c[1]) <= fit_radius).ravel()
        data.append((img.ravel(), img.shape[0], c, sigma, disc))

    def resid(u):
        alpha, beta = np.exp(u[0]), 1.0 + np.exp(u[1])
        out = []
        for z, n, c, sigma, disc in data:  # pixel-integrated, as the stamp it is
            m = moffat_psf(n, alpha, beta, center=c, oversample=3).ravel()[disc]
            a = np.column_stack([m, np.ones_like(m)])
            coef, *_ = np.linalg.lstsq(a, z[disc], rcond=None)
            out.append((z[disc] - a @ coef) / sigma)  # in units of each stamp's noise
        return np.concatenate(out)

    try:
        sol = least_squares(resid, [np.log(2.0), np.log(2.0)], bounds=([-3, -4], [4, 3]))
    except (ValueError, np.linalg.LinAlgError):
        return None
    alpha, beta = float(np.exp(sol.x[0])), float(1.0 + np.exp(sol.x[1]))
    return (alpha, beta) if sol.success and np.isfinite([alpha, beta]).all() else None


def _registered_stack(stamps, size):
    """Median of the stars centred by Fourier shifts (see :func:`build_psf`)."""
    from photutils.centroids import centroid_2dg

    out = []
    for img, _, _ in stamps:
        n = img.shape[0]
        c = n // 2
        border = np.concatenate([img[:3].ravel(), img[-3:].ravel(), img[:, :3].ravel(),
                                 img[:, -3:].ravel()])
        work = img - np.median(border)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            cx, cy = centroid_2dg(work[c - 4:c + 5, c - 4:c + 5])
        dx, dy = cx - 4, cy - 4
        if not (np.isfinite(dx) and np.isfinite(dy) and abs(dx) < 2 and abs(dy) < 2):
            continue
        ky = np.fft.fftfreq(n)[:, None]
        kx = np.fft.fftfreq(n)[None, :]
        shifted = np.real(np.fft.ifft2(np.fft.fft2(work) * np.exp(2j * np.pi * (kx * dx
                                                                             + ky * dy))))
        h = size // 2
        s = shifted[c - h:c + h + 1, c - h:c + h + 1]
        if s.sum() > 0:
            out.append(s / s.sum())
    if not out:
        raise PSFError("no star could be centred for the PSF stack")
    return np.median(out, axis=0)


def _epsf(stamps, size, oversampling, maxiters):
    from photutils.psf import EPSFBuilder, extract_stars

    if oversampling is None:
        oversampling = 2 if len(stamps) >= 20 else 1
    data = [NDData(img) for img, _, _ in stamps]
    cats = [Table({"x": [x], "y": [y]}) for _, x, y in stamps]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        stars = extract_stars(data, cats, size=size)
        res = EPSFBuilder(oversampling=oversampling, maxiters=maxiters, progress_bar=False)(stars)
    epsf = res[0]
    yy, xx = np.mgrid[-(size // 2):size // 2 + 1, -(size // 2):size // 2 + 1]
    psf = np.asarray(epsf.evaluate(xx, yy, flux=1.0, x_0=0.0, y_0=0.0), dtype=float)
    return psf, {"oversampling": int(oversampling)}


def _psfex_keywords(hdu):
    """The PSFEx model's keywords (upper case): the table header's, and where the header
    lacks them the first row's columns (the Legacy Surveys' merged PSFEx files store
    ``poldeg1``, ``polzero1``, ``psf_samp``, ... as columns, one row per CCD)."""
    out = {k.upper(): v for k, v in hdu.header.items()}
    for name in hdu.columns.names:
        key = name.upper()
        if key in out or key == "PSF_MASK":
            continue
        v = hdu.data[name][0]
        if np.ndim(v) == 0 and np.asarray(v).dtype.kind in "iuf":
            out[key] = v.item() if hasattr(v, "item") else v
    return out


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
        comps = np.asarray(hdu.data["PSF_MASK"][0], dtype=float)
        hdr = _psfex_keywords(hdu)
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
