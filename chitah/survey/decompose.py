"""A quick two-colour decomposition of detected objects, for the preselection.

A lensed quasar seen from the ground is a red extended galaxy with blue point sources
around it.  When the quasar outshines the galaxy (Table 1, Case 2: the common case for
bright quasars) the blend's colour is the quasar's and its centroid sits on the images,
so a colour cut on the blend throws the lens away.  This module measures the galaxy
under the quasar light, cheaply, with the paper's own idea (Section 2.1): light of one
colour is removed by subtracting the other band scaled by that colour.

For each object, on PSF-matched stamps of both bands (the narrower band convolved with
the hybrid kernel of :mod:`chitah.method.matching`):

1. ``f_g, f_z``: point-source flux maps (the matched PSF as a matched filter) and their
   variances.
2. The bluest significant point within ``radius`` of the object (a local maximum of
   ``f_g`` whose ratio ``f_g / f_z`` is known to 20%): its ratio ``r_q`` is the colour
   of the quasar light if the object has any.
3. ``D = f_z - f_g / r_q`` removes all light of that colour; what remains is light
   redder than it, in z flux units times ``(1 - r_gal / r_q)``.  Its most significant
   peak, if ``min_snr`` sigma or more, is the galaxy of a composite when that red light
   is extended there (its ``SPREAD_MODEL`` in ``D``, within 1.2 FWHM, above 5e-4 and 3
   sigma).  The composite's galaxy is then fitted, in each band, with the blue point
   sources (local maxima of ``f_g``, positions from a PSF fit in g) and a galaxy
   template at the peak: its colour is the ratio of the template's fluxes (or the
   colour at its centre, whichever is redder: quasar light left makes a galaxy bluer),
   its centre the peak.
   Whether the object holds light of two colours at all is decided by
   :func:`colour_residual`: it removes the red light's own colour (with a smooth
   gradient) from the blue band and finds what is left.  It sees what the peaks cannot
   tell apart (one blended peak in the flux maps: a red quasar's images over a bluer
   galaxy, faint blue images beside a bright red galaxy), and is not fooled, as the
   peaks are, by a galaxy bluer outside (its red core is "redder light" than a blue
   peak in its outskirts).
4. Point-like red light is a red quasar's images (or a red star, or the images of a
   compact lens too near its galaxy to tell apart): the galaxy is the more extended (in
   z) of the bluest light and the red peak.  Where it is the red peak (a compact
   blue-quasar lens), its colour is fitted with the blue point sources as a
   composite's, the redder of that and the colour at its centre.  Without red light the
   object is of one colour (a galaxy, a star, a blue galaxy): its centre is the
   brightest ``f_z`` point near the detection and its colour ``f_g / f_z`` there.
5. ``spread``: the extendedness of SExtractor's ``SPREAD_MODEL`` (Desai et al. 2012),
   ``G'Wx / P'Wx - G'WP / P'WP`` at the galaxy centre with the PSF ``P`` and ``G`` the PSF
   convolved with an exponential of scale FWHM / 16: 0 for a point source whatever its
   brightness, positive for extended light, with its 1-sigma error ``spread_err``.  It is
   measured on the PSF-matched red band with a composite's blue point sources removed,
   so a quasar's images do not make a star look extended.

Colours are flux ratios here (blue over red, in the stamps' own units); the
preselection turns them into magnitudes with the zero points.
"""

from __future__ import annotations

import numpy as np

from ..method.fftconv import fftconvolve
from ..method.matching import PSFMatch, convolve_stack
from ..method.pointsources import ShiftedPSF, fit_point_sources
from ..method.psf import psf_fwhm

__all__ = ["colour_residual", "decompose", "spread_model"]

#: The red light left is tested for extendedness within this many FWHM of its peak (not
#: farther: the images about a lens galaxy would enter) ...
_RED_WINDOW = 1.2
#: ... and is a galaxy when its SPREAD_MODEL there exceeds this and three times its error
#: (on the survey benchmark's bright lenses a blue quasar's lens galaxy gives 1.6e-3 to
#: 4.6e-3 in this window, a red quasar's images -2e-3 to 9e-4, a fold pair the most).
_RED_EXTENDED = 1.2e-3
#: Light of another colour (:func:`colour_residual`) makes an object two-coloured from
#: this significance: on the survey benchmark's dev release (seed 202) 99% of the field
#: galaxies the peaks call one-coloured stay below 6.7 sigma (half below 3.7), and the
#: Case 1 (faint blue images) and Case 4 (red quasar over a bluer galaxy) lenses that
#: the peaks miss reach 7-27 sigma.  Of the lens candidates of seeds 303, 202 and 404,
#: 82 of 83 real doubles and 73 of 75 real quads reach it, and 9 of the 22 false ones on
#: field galaxies: it is the whole two-colour test (the peaks' red light alone is not).
_OTHER_COLOUR_SNR = 7.0
#: The widths (in PSF sigma) of the smoothed red band that model a smooth colour gradient
#: in :func:`colour_residual` (two: a galaxy's g profile is both wider and less
#: concentrated than its z profile; a point source is never absorbed, it is narrower).
_GRADIENT_SCALES = (1.0, 2.0)


def _corr(images, kernel):
    """Cross-correlation of each image of a stack with ``kernel`` ('same' size)."""
    return fftconvolve(images, kernel[None, ::-1, ::-1], mode="same", axes=(-2, -1))


def _flux_maps(img, var, psf):
    """Point-source flux at every pixel (matched filter) and its variance."""
    norm = float(np.sum(psf**2))
    f = _corr(img, psf) / norm
    v = _corr(var, psf**2) / norm**2
    return f, np.where(v > 0, v, np.inf)


def _exp_kernel(scale, half):
    yy, xx = np.mgrid[-half:half + 1, -half:half + 1]
    k = np.exp(-np.hypot(xx, yy) / max(scale, 1e-3))
    return k / k.sum()


def spread_model(img, var, psf, x, y, *, window=2.5):
    """``SPREAD_MODEL`` and its error at sub-pixel ``(x, y)`` of each stamp.

    Parameters
    ----------
    img, var : ndarray, (N, ny, nx)
        Stamps and their pixel variances (non-finite or <= 0: masked).
    psf : ndarray
        The stamps' PSF (odd, centred, unit sum).
    x, y : ndarray, (N,)
        Positions (pixels, x = column).
    window : float
        Radius of the pixels used, in PSF FWHM.

    Returns
    -------
    spread, err : ndarray, (N,)
        NaN where the fit is undefined (masked or no flux).
    """
    fwhm = psf_fwhm(psf)
    galaxy = fftconvolve(psf, _exp_kernel(fwhm / 16.0, psf.shape[0] // 2), mode="same")
    n, ny, nx = img.shape
    sp, sg = ShiftedPSF(psf), ShiftedPSF(galaxy / galaxy.sum())
    out, err = np.full(n, np.nan), np.full(n, np.nan)
    yy, xx = np.mgrid[0:ny, 0:nx]
    for i in range(n):
        ix, iy = int(np.rint(x[i])), int(np.rint(y[i]))
        p = _stamp_at(sp, x[i] - ix, y[i] - iy, ix, iy, (ny, nx))
        g = _stamp_at(sg, x[i] - ix, y[i] - iy, ix, iy, (ny, nx))
        v = var[i]
        w = np.where(np.isfinite(v) & (v > 0) & np.isfinite(img[i])
                     & (np.hypot(xx - x[i], yy - y[i]) <= window * fwhm), 1.0 / np.where(
                         v > 0, v, 1.0), 0.0)
        d = np.where(w > 0, img[i], 0.0)
        a, b = np.sum(g * w * d), np.sum(p * w * d)
        gp, pp, gg = np.sum(g * w * p), np.sum(p * w * p), np.sum(g * w * g)
        if not (b > 0 and pp > 0):
            continue
        r = a / b
        out[i] = r - gp / pp
        var_r = (gg - 2 * r * gp + r * r * pp) / b**2
        err[i] = np.sqrt(max(var_r, 0.0))
    return out, err


def _stamp_at(shifted, dx, dy, ix, iy, shape):
    """The PSF of ``shifted`` at (ix + dx, iy + dy) on a frame of ``shape``."""
    st = shifted.render([dx], [dy])[0]
    h = shifted.half
    out = np.zeros(shape)
    ny, nx = shape
    y0, x0 = iy - h, ix - h
    ya, yb, xa, xb = max(y0, 0), min(y0 + st.shape[0], ny), max(x0, 0), min(x0 + st.shape[1], nx)
    if ya < yb and xa < xb:
        out[ya:yb, xa:xb] = st[ya - y0:yb - y0, xa - x0:xb - x0]
    return out


def _peak(m, allowed):
    """(row, col) of the largest ``m`` over ``allowed`` pixels per stamp, and its value."""
    work = np.where(allowed, m, -np.inf).reshape(m.shape[0], -1)
    k = np.argmax(work, axis=1)
    iy, ix = np.unravel_index(k, m.shape[1:])
    return iy, ix, work[np.arange(m.shape[0]), k]


def _refine(m, iy, ix):
    """Sub-pixel peak of each stamp of ``m`` by a quadratic through the 3 x 3 pixels."""
    n, ny, nx = m.shape
    x, y = ix.astype(float), iy.astype(float)
    for i in range(n):
        if 0 < iy[i] < ny - 1 and 0 < ix[i] < nx - 1:
            c = m[i, iy[i], ix[i]]
            l, r = m[i, iy[i], ix[i] - 1], m[i, iy[i], ix[i] + 1]  # noqa: E741
            d, u = m[i, iy[i] - 1, ix[i]], m[i, iy[i] + 1, ix[i]]
            den_x, den_y = l - 2 * c + r, d - 2 * c + u
            if den_x < 0:
                x[i] += float(np.clip(0.5 * (l - r) / den_x, -0.5, 0.5))
            if den_y < 0:
                y[i] += float(np.clip(0.5 * (d - u) / den_y, -0.5, 0.5))
    return x, y


def decompose(g, z, var_g, var_z, psf_g, psf_z, match: PSFMatch, *, radius=16.0,
              centre_radius=5.0, galaxy_radius=10.0, min_snr=5.0, aperture=5.0):
    """Galaxy and blue point-source light of each stamp.

    Parameters
    ----------
    g, z : ndarray, (N, ny, nx)
        Stamps of the blue and red band on one grid, the detection at the centre pixel;
        not PSF-matched; NaN where masked.
    var_g, var_z : ndarray, (N, ny, nx) or None
        Pixel variances (None: unit weights, an estimate from the stamps' edges).
    psf_g, psf_z : ndarray
        The bands' PSFs.
    match : chitah.method.matching.PSFMatch
        :func:`chitah.method.matching.match_psfs` of ``(psf_g, psf_z)``.
    radius : float
        Pixels from the centre within which the blue point and the red galaxy are looked
        for (a lens's images lie within ~3" of its galaxy, a blended centroid ~1" off it).
    centre_radius : float
        Pixels from the centre within which a one-colour object's centre is looked for.
    galaxy_radius : float
        Pixels from the centre within which the galaxy is looked for (a blend's centroid
        is pulled up to ~1.5" from its galaxy towards bright images).
    min_snr : float
        Significance of the red light left by the blue point's colour that makes an
        object a composite (and of the blue point sources removed from it).
    aperture : float
        Radius (pixels) of the galaxy's red-band flux ``flux_gal``.

    Returns
    -------
    dict of ndarray (N,)
        ``x, y`` (galaxy centre, stamp pixels), ``ratio_gal`` and ``ratio_point`` (g/z
        flux ratios of the galaxy and of the bluest point), ``snr_red`` (of the red light
        left), ``snr_colour`` (:func:`colour_residual`), ``composite`` (bool: extended
        red light with blue point sources),
        ``two_colour`` (bool: ``|snr_colour|`` of 7 sigma or more: light of a second
        colour), ``red_point`` (point-like red light, or light of another colour whose
        sign the peaks cannot tell: Case 3/4 doubles are allowed),
        ``flux_gal`` (red band: the galaxy template's flux
        for a composite, else the flux within ``aperture``),
        ``spread``, ``spread_err`` (of the galaxy's PSF-matched red light), ``masked``
        (the centre pixel is masked).
    """
    g = np.asarray(g, float)
    z = np.asarray(z, float)
    n, ny, nx = z.shape
    bad = ~(np.isfinite(g) & np.isfinite(z))
    if var_g is None or var_z is None:
        var_g, var_z = _edge_variance(g, bad), _edge_variance(z, bad)
    var_g = np.asarray(var_g, float)
    var_z = np.asarray(var_z, float)
    bad |= ~(np.isfinite(var_g) & (var_g > 0) & np.isfinite(var_z) & (var_z > 0))
    g0, z0 = np.where(bad, 0.0, g), np.where(bad, 0.0, z)
    vg0, vz0 = np.where(bad, 0.0, var_g), np.where(bad, 0.0, var_z)
    mg, mz, vmg, vmz = g0, z0, vg0, vz0
    if match.kernel is not None:
        if match.narrow == 0:
            mg, vmg = convolve_stack(g0, match.kernel), convolve_stack(vg0, match.kernel**2)
        else:
            mz, vmz = convolve_stack(z0, match.kernel), convolve_stack(vz0, match.kernel**2)
    psf = match.psf / match.psf.sum()
    fg, v_fg = _flux_maps(mg, vmg, psf)
    fz, v_fz = _flux_maps(mz, vmz, psf)
    cy, cx = (ny - 1) / 2.0, (nx - 1) / 2.0
    yy, xx = np.mgrid[0:ny, 0:nx]
    r = np.hypot(xx - cx, yy - cy)
    fwhm = max(match.fwhm)
    usable = ~_dilate(bad, int(np.ceil(fwhm)))
    inside = usable & (r <= radius)
    # 2. the bluest significant point: a local maximum of the blue flux whose colour is
    #    known to 20% (the brightest blue point where there is none)
    snr_g = fg / np.sqrt(v_fg)
    by, bx = _bluest_peak(fg, fz, snr_g, np.sqrt(v_fz), inside)
    k = np.arange(n)
    ratio_point = fg[k, by, bx] / np.where(fz[k, by, bx] > 0, fz[k, by, bx], np.nan)
    # 3. light redder than that point
    rp = np.where(np.isfinite(ratio_point) & (ratio_point > 0), ratio_point, np.inf)[:, None,
                                                                                     None]
    red = fz - fg / rp
    with np.errstate(invalid="ignore", divide="ignore"):  # masked pixels: no variance
        snr = red / np.sqrt(v_fz + v_fg / rp**2)
    # the galaxy of a composite lies within ``galaxy_radius`` of the detection (a blend's
    # centroid is pulled towards its images, not farther): red light beyond is a neighbour
    ry, rx, snr_red = _peak(snr, usable & (r <= galaxy_radius))
    red_found = np.isfinite(ratio_point) & (snr_red >= min_snr)
    # the red light is a galaxy only if it is extended: point-like red light is a red
    # quasar's images (the galaxy is then the bluest light) or a red star
    d_img, d_var = mz - mg / rp, vmz + vmg / rp**2
    rxf, ryf = _refine(red, ry, rx)  # sub-pixel: a point source off-centre looks extended
    red_spread, red_err = spread_model(np.where(bad, np.nan, d_img),
                                       np.where(bad, np.inf, d_var), psf, rxf, ryf,
                                       window=_RED_WINDOW)
    composite = red_found & (red_spread > np.maximum(_RED_EXTENDED, 3 * red_err))
    # 3b. light of another colour, of either sign: whether the object is two-coloured
    #     (also where the peaks see one blended peak, or are fooled by a gradient)
    snr_colour = colour_residual(mg, mz, vmg, vmz, psf, inside,
                                 usable & (r <= galaxy_radius))
    coloured = np.abs(np.nan_to_num(snr_colour)) >= _OTHER_COLOUR_SNR
    other = ~red_found & coloured
    # 4. one colour: the brightest red point near the detection; point-like red light:
    #    the galaxy is the more extended (in z) of the bluest light and the red peak (a red
    #    quasar's galaxy is its bluest light; a compact blue-quasar lens's galaxy the red
    #    peak, its images too near to tell apart)
    oy, ox, _ = _peak(fz, usable & (r <= centre_radius))
    red_point = red_found & ~composite
    zz, zv = np.where(bad, np.nan, mz), np.where(bad, np.inf, vmz)
    at_blue = spread_model(zz, zv, psf, bx.astype(float), by.astype(float),
                           window=_RED_WINDOW)[0]
    at_red = spread_model(zz, zv, psf, rxf, ryf, window=_RED_WINDOW)[0]
    blue_galaxy = red_point & ~(at_red > at_blue)
    oy = np.where(blue_galaxy, by, np.where(red_point, ry, oy))
    ox = np.where(blue_galaxy, bx, np.where(red_point, rx, ox))
    iy, ix = np.where(composite, ry, oy), np.where(composite, rx, ox)
    x, y = _refine(np.where((composite | (red_point & ~blue_galaxy))[:, None, None], red, fz),
                   iy, ix)
    # 5. the galaxy: its colour at its centre (a composite's: fitted with its blue point
    #    sources), its flux, the extendedness of its red-band light
    lg, lz = mg.copy(), mz.copy()
    fl_g, fl_z = _flux_maps(mg, vmg, psf)[0], _flux_maps(mz, vmz, psf)[0]
    ratio_gal = fl_g[k, iy, ix] / np.where(fl_z[k, iy, ix] > 0, fl_z[k, iy, ix], np.nan)
    ap = (np.hypot(xx[None] - x[:, None, None], yy[None] - y[:, None, None]) <= aperture)
    flux_gal = np.sum(np.where(ap & ~bad, mz, 0.0), axis=(1, 2))
    # ... and so is the red-peak galaxy of a compact blue-quasar lens (its images too
    # near to tell the red light from a point: the same blue point sources beside it)
    red_galaxy = red_point & ~blue_galaxy
    galaxy = _galaxy_template(psf, fwhm) if (composite | red_galaxy).any() else None
    for i in np.flatnonzero(composite | red_galaxy):
        gal_g, gal_z, gg, gz = _without_points(mg[i], mz[i], vmg[i], vmz[i], fg[i],
                                               snr_g[i], psf, galaxy, x[i], y[i], fwhm,
                                               inside[i], min_snr)
        # quasar light left in either estimate makes the galaxy look bluer: the redder
        if (gz > 0 and gg / gz < ratio_gal[i]) or not np.isfinite(ratio_gal[i]):
            ratio_gal[i] = gg / gz if gz > 0 else np.nan
        if composite[i]:
            lg[i], lz[i], flux_gal[i] = gal_g, gal_z, gz
    spread, spread_err = spread_model(np.where(bad, np.nan, lz), np.where(bad, np.inf, vmz),
                                      psf, x, y)
    masked = bad[k, np.clip(np.rint(y).astype(int), 0, ny - 1),
                 np.clip(np.rint(x).astype(int), 0, nx - 1)]
    return {"x": x, "y": y, "ratio_gal": ratio_gal, "ratio_point": ratio_point,
            "snr_red": snr_red, "snr_colour": snr_colour, "flux_gal": flux_gal,
            "composite": composite, "two_colour": coloured, "red_point": red_point | other,
            "spread": spread, "spread_err": spread_err,
            "masked": masked}


def colour_residual(mg, mz, vmg, vmz, psf, fit, search):
    """Significance of light of another colour than the object's: the blue light left
    when the red light is removed, at its most significant point.

    Each PSF-matched blue stamp is fitted, over the pixels ``fit``, as ``a z + b1 S1(z) +
    b2 S2(z) + c``: the red stamp scaled by one colour, plus the red stamp smoothed by
    Gaussians of one and two PSF sigma (``S1``, ``S2``: a smooth colour gradient, a galaxy
    bluer outside) and a constant.  An object of one colour leaves noise; light of
    another colour at other places (quasar images beside their galaxy, of either
    colour) is left whole.  The residual is matched-filtered by the PSF and its
    significance taken at its largest absolute value over ``search``.

    Parameters
    ----------
    mg, mz : ndarray, (N, ny, nx)
        PSF-matched blue and red stamps (masked pixels 0).
    vmg, vmz : ndarray, (N, ny, nx)
        Their pixel variances.
    psf : ndarray
        The matched PSF (unit sum).
    fit, search : ndarray of bool, (N, ny, nx)
        Pixels fitted, and where the residual's peak is looked for.

    Returns
    -------
    ndarray, (N,)
        Signed significance (sigma): positive where the light is bluer than the fitted
        mixture, negative where redder; NaN where fewer than 10 pixels can be fitted.
        Bright galaxies (z < 17.5) with a strong gradient (g ``r_eff`` 25% larger and a
        Sersic index 3 for 4) exceed 7 sigma: such an object is classified, not lost.
    """
    from scipy.ndimage import gaussian_filter

    sigma = psf_fwhm(psf) / 2.3548
    n = mg.shape[0]
    resid, var = np.zeros_like(mg), np.zeros_like(mg)
    ok = np.zeros(n, bool)
    for i in range(n):
        m = fit[i]
        if m.sum() < 10:
            continue
        smooth = [gaussian_filter(mz[i], k * sigma) for k in _GRADIENT_SCALES]
        design = np.stack([mz[i][m], *(sm[m] for sm in smooth), np.ones(m.sum())], axis=1)
        zsum = np.sum(mz[i][m])
        a = np.sum(mg[i][m]) / zsum if zsum > 0 else 0.0
        for _ in range(2):  # weights with the noise of the scaled red band
            w = 1.0 / np.sqrt(vmg[i][m] + a * a * vmz[i][m])
            coef = np.linalg.lstsq(design * w[:, None], mg[i][m] * w, rcond=None)[0]
            a = float(np.sum(coef[:-1]))
        model = coef[0] * mz[i] + sum(c * sm for c, sm in zip(coef[1:-1], smooth,
                                                               strict=True)) + coef[-1]
        resid[i] = np.where(m, mg[i] - model, 0.0)
        var[i] = np.where(m, vmg[i] + a * a * vmz[i], 0.0)
        ok[i] = True
    f, v = _flux_maps(resid, var, psf)
    snr = np.where(search & np.isfinite(v), f / np.sqrt(v), 0.0)
    flat = snr.reshape(n, -1)
    k = np.argmax(np.abs(flat), axis=1)
    return np.where(ok, flat[np.arange(n), k], np.nan)


def _galaxy_template(psf, r_eff, n=3.0):
    """A round Sersic (``r_eff`` pixels) convolved with ``psf``, unit sum, centred."""
    from ..sim.render import sersic

    size = psf.shape[0] + 2 * int(np.ceil(3 * r_eff))
    size += 1 - size % 2
    c = (size - 1) / 2.0
    t = sersic((size, size), c, c, 1.0, r_eff, n, psf=psf)
    return t / t.sum()


def _without_points(mg, mz, vmg, vmz, fg, snr_g, psf, galaxy, x, y, fwhm, allowed, min_snr,
                    max_points=4):
    """A composite's galaxy: its fluxes in g and z, and the matched stamps with the blue
    point sources removed: ``(g, z, flux_g, flux_z)``.

    The point sources are the local maxima of the blue flux of ``min_snr`` or more beyond
    one FWHM of the galaxy at (x, y) (sub-pixel peaks); each band is fitted as those
    point sources plus the ``galaxy`` template at (x, y), fluxes linear and free per band
    (so the quasar's colour need not be known).  The galaxy's fluxes are the template's:
    its colour does not depend on the template's size, as both bands are fitted with the
    same one.
    """
    from scipy.ndimage import maximum_filter

    ny, nx = mg.shape
    yy, xx = np.mgrid[0:ny, 0:nx]
    far = np.hypot(xx - x, yy - y) >= fwhm
    peaks = allowed & far & (fg == maximum_filter(fg, size=3)) & (snr_g >= min_snr)
    py, px = np.nonzero(peaks)
    order = np.argsort(-fg[py, px])[:max_points]
    py, px = py[order], px[order]
    shifted = ShiftedPSF(psf)
    gx, gy = int(np.rint(x)), int(np.rint(y))
    gal = _stamp_at(ShiftedPSF(galaxy), x - gx, y - gy, gx, gy, (ny, nx))
    if py.size:  # the blue positions from a fit of the g stamp, with the galaxy
        wg = np.where(vmg > 0, 1.0 / np.where(vmg > 0, vmg, 1.0), 0.0)
        try:
            ps = fit_point_sources(mg, shifted, py.size, weights=wg, init=(
                px.astype(float), py.astype(float)), templates=gal[None], max_iter=8,
                max_reseed=0)
            px_f, py_f = ps.x, ps.y
        except ValueError:
            px_f, py_f = px.astype(float), py.astype(float)
    else:
        px_f = py_f = np.zeros(0)
    points = [_stamp_at(shifted, fx - int(np.rint(fx)), fy - int(np.rint(fy)),
                        int(np.rint(fx)), int(np.rint(fy)), (ny, nx))
              for fx, fy in zip(px_f, py_f, strict=True)]
    basis = np.array([*points, gal])
    a = basis.reshape(len(basis), -1)
    out, gal_flux = [], []
    for img, var in ((mg, vmg), (mz, vmz)):
        sw = np.sqrt(np.where(var > 0, 1.0 / np.where(var > 0, var, 1.0), 0.0)).ravel()
        design = (a * sw).T
        amp, *_ = np.linalg.lstsq(design, img.ravel() * sw, rcond=None)
        out.append(img - np.tensordot(amp[:-1], basis[:-1], axes=1) if len(basis) > 1
                   else img)
        cov = np.linalg.pinv(design.T @ design)
        gal_flux.append((float(amp[-1]), float(np.sqrt(max(cov[-1, -1], 0.0)))))
    # a galaxy not seen in g: its flux there is below its noise (a colour lower limit)
    (fg_gal, sg_gal), (fz_gal, _) = gal_flux
    return out[0], out[1], max(fg_gal, sg_gal), fz_gal


def _bluest_peak(fg, fz, snr_g, err_z, allowed, rel_err=0.2):
    """(row, col) per stamp of the local maximum of ``fg`` with the largest ``fg / fz``
    among those whose ratio is known to ``rel_err``; else of the most significant."""
    from scipy.ndimage import maximum_filter

    peaks = allowed & (fg == maximum_filter(fg, size=(1, 3, 3))) & (fz > 0)
    with np.errstate(divide="ignore", invalid="ignore"):
        rel = np.hypot(1.0 / snr_g, err_z / fz)
        ratio = np.where(peaks & (rel < rel_err), fg / fz, -np.inf)
    iy, ix, best = _peak(ratio, np.isfinite(ratio))
    fy, fx, _ = _peak(snr_g, allowed & (fz > 0))
    ok = np.isfinite(best)
    return np.where(ok, iy, fy), np.where(ok, ix, fx)


def _dilate(bad, r):
    if r <= 0 or not bad.any():
        return bad
    from scipy.ndimage import binary_dilation

    yy, xx = np.ogrid[-r:r + 1, -r:r + 1]
    st = (xx**2 + yy**2 <= r * r)[None]
    return binary_dilation(bad, structure=st)


def _edge_variance(img, bad):
    """A constant variance per stamp from the median absolute deviation of its border."""
    n = img.shape[0]
    out = np.empty_like(img)
    for i in range(n):
        e = np.concatenate([img[i, :3].ravel(), img[i, -3:].ravel(), img[i, :, :3].ravel(),
                            img[i, :, -3:].ravel()])
        eb = np.concatenate([bad[i, :3].ravel(), bad[i, -3:].ravel(), bad[i, :, :3].ravel(),
                             bad[i, :, -3:].ravel()])
        e = e[~eb & np.isfinite(e)]
        s = 1.4826 * np.median(np.abs(e - np.median(e))) if e.size else 1.0
        out[i] = max(s, 1e-12) ** 2
    return out
