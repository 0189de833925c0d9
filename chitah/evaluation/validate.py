"""Validation on real lenses (Section 5 of the paper and beyond).

* :func:`known_lens_table`: every CASTLES quad (SIE) and double (SIS) through the lens
  model with the paper's settings, with the physical reason of every failure.
* :func:`render_known_lens`: a known lens seen by a CFHTLS-like survey, from its HST
  astrometry and photometry (for ``chitah classify``).
* :func:`render_cosmos5921`: the paper's Subaru view of COSMOS 5921+0638 (0.20"/pixel,
  PSF FWHM 0.55" B and 0.8" z', faintest image S/N ~ 8 in z', quasar bluer), a rendering
  from the Anguita et al. (2009) HST astrometry, labelled as such.
* :func:`fit_real_quad`: four point sources fitted to a real image, compared with
  published astrometry through the WCS.
"""

from __future__ import annotations

from itertools import permutations

import numpy as np
from astropy.table import Table

from ..lensmodel import fit_sie, fit_sis
from ..method.pointsources import ShiftedPSF, fit_point_sources
from ..method.psf import gaussian_psf
from ..method.settings import Settings
from ..sim.render import mag_to_flux, point_sources, sersic
from ..sim.simulate import SurveyConfig

__all__ = ["fit_real_quad", "known_lens_table", "render_cosmos5921", "render_known_lens"]

#: Vega -> AB offsets of the HST bands in the CASTLES table (approximate)
VEGA_TO_AB = {"F555W": -0.02, "F606W": 0.09, "F675W": 0.18, "F702W": 0.24, "F791W": 0.38,
              "F814W": 0.42, "F110W": 0.76, "F160W": 1.25, "F205W": 1.83}


def _lens_galaxies(system):
    return [n for n in system.lens_names]


def _reason(system, fit, kind):
    """Why a known lens is not described by a single SIE / SIS at sigma = 0.2"."""
    reasons = []
    others = [n for n in system.lens_names if n != "G"]
    if others:
        reasons.append(f"more lens galaxies listed ({', '.join(others)})")
    sep = np.max(np.hypot(system.x[:, None] - system.x[None], system.y[:, None] - system.y[None]))
    if sep > 6:
        reasons.append(f"cluster-scale separation ({sep:.1f}\")")
    if kind == "double":
        a = np.array([system.x[0], system.y[0]])
        b = np.array([system.x[1], system.y[1]])
        g = system.main_lens()
        ab = (b - a) / np.linalg.norm(b - a)
        off = abs((g - a)[0] * ab[1] - (g - a)[1] * ab[0])
        if off > 0.1:
            reasons.append(f"lens {off:.2f}\" off the image axis (ellipticity/shear)")
    else:
        sh = fit_sie(system.x, system.y, system.main_lens(), shear=True)
        if sh.chi2 < 0.5 * fit.chi2:
            reasons.append(f"external shear (SIE+shear chi2 {sh.chi2:.2f}, gamma {sh.gamma:.2f})")
    return "; ".join(reasons) or "unexplained"


def known_lens_table(systems, settings=None):
    """The lens-model stage on every system of a CASTLES-style table.

    Parameters
    ----------
    systems : dict of str -> chitah.io.lenses.KnownLens
    settings : Settings, optional
        The paper's sigma_image, sigma_center, thresholds by default.

    Returns
    -------
    astropy.table.Table
        ``name, n_images, kind, model, chi2, chi2_src, chi2_c, theta_e, theta_e_circ, q,
        pa, is_lens, note`` (note: why a fit fails, or why a system is not fitted).
    """
    s = settings or Settings()
    rows = []
    for name, sys_ in systems.items():
        n = sys_.n_images
        g = sys_.main_lens()
        base = {"name": name, "n_images": n, "kind": "other", "model": "", "chi2": np.nan,
                "chi2_src": np.nan, "chi2_c": np.nan, "theta_e": np.nan, "theta_e_circ": np.nan,
                "q": np.nan, "pa": np.nan, "is_lens": False, "note": ""}
        if g is None:
            base["note"] = "no lens galaxy position"
        elif n == 4 or n == 2:
            kind = "quad" if n == 4 else "double"
            fit = (fit_sie if n == 4 else fit_sis)(sys_.x, sys_.y, g, s.sigma_image,
                                                    s.sigma_center)
            th = s.chi2_quad if n == 4 else s.chi2_double
            base.update({"kind": kind, "model": fit.model, "chi2": fit.chi2,
                         "chi2_src": fit.chi2_src, "chi2_c": fit.chi2_c,
                         "theta_e": fit.theta_e, "theta_e_circ": fit.theta_e_circ, "q": fit.q,
                         "pa": fit.pa, "is_lens": bool(fit.chi2 < th)})
            if not fit.chi2 < th:
                base["note"] = _reason(sys_, fit, kind)
        else:
            base["note"] = f"{n} quasar images listed (not a quad or a double)"
        rows.append(base)
    return Table(rows=rows)


def _mag(mags, band, i, default):
    v = mags.get(band)
    if v is None or not np.isfinite(v[i]):
        return default
    return float(v[i]) + VEGA_TO_AB.get(band, 0.0)


def render_known_lens(system, *, survey=None, seed=0, qso_gz=0.3, lens_gz=1.8, reff=0.6):
    """A known lens as CFHTLS-like g and z cutouts (from its astrometry and photometry).

    Image z magnitudes are the F814W ones (else F160W + 1, else F555W - 0.3, converted to
    AB), the quasar ``g - z`` is ``qso_gz`` (blue) unless F555W and F814W give it; the
    lens light is a de Vaucouleurs profile of half-light radius ``reff`` (arcsec) with the
    lens galaxy's F814W magnitude and ``g - z = lens_gz``.

    Returns
    -------
    dict
        ``g``, ``z``, ``var_g``, ``var_z``, ``psf_g``, ``psf_z``, ``pixel_scale``, and
        ``x``, ``y`` (image positions in arcsec from the cutout centre, x = -dRA).
    """
    survey = survey or SurveyConfig()
    rng = np.random.default_rng(seed)
    n, s = survey.size, survey.pixel_scale
    pg, pz = survey.psfs()
    c = (n - 1) / 2
    lens = system.main_lens()
    x, y = system.x - lens[0], system.y - lens[1]
    zq, gq = [], []
    for i in range(system.n_images):
        z = _mag(system.image_mags, "F814W", i, np.nan)
        if not np.isfinite(z):
            z = _mag(system.image_mags, "F160W", i, np.nan) + 1.0
        if not np.isfinite(z):
            z = _mag(system.image_mags, "F555W", i, 21.0) - 0.3
        v = _mag(system.image_mags, "F555W", i, np.nan)
        zq.append(z)
        gq.append(v + 0.2 if np.isfinite(v) and abs(v - z) < 2.5 else z + qso_gz)
    k = system.lens_names.index("G") if "G" in system.lens_names else 0
    zl = _mag(system.lens_mags, "F814W", k, 19.5)
    img = {}
    sky = survey.sky_sigma()
    for band, psf, mags, off in (("g", pg, gq, lens_gz), ("z", pz, zq, 0.0)):
        light = sersic((n, n), c, c, mag_to_flux(zl + off), reff / s, 4.0, 0.8, 0.0, psf=psf)
        img[band] = light + point_sources((n, n), c + x / s, c + y / s,
                                          mag_to_flux(np.array(mags)), psf)
    out = {"pixel_scale": s, "psf_g": pg, "psf_z": pz, "x": x, "y": y}
    for band, sig in zip(("g", "z"), sky, strict=True):
        var = sig**2 + np.clip(img[band], 0, None) / survey.gain
        out[band] = img[band] + rng.normal(0, 1, (n, n)) * np.sqrt(var)
        out[f"var_{band}"] = var
    return out


def render_cosmos5921(system, *, seed=0, size=41, pixel_scale=0.20, fwhm_b=0.55, fwhm_z=0.8,
                      faint_snr=8.0, qso_bz=0.5, lens_bz=2.6, lens_z=20.0, reff=0.45):
    """The paper's ground-based view of COSMOS 5921+0638, rendered (not observed).

    Subaru Suprime-Cam B and z' at 0.20"/pixel with Gaussian PSFs of FWHM 0.55" (B) and
    0.8" (z') (Section 5 of the paper), the four images at their HST (F814W) positions and
    magnitudes (z' = F814W), quasar ``B - z' = qso_bz`` (bluer than the lens: Case 1),
    the lens a de Vaucouleurs profile with ``z' = lens_z``, ``B - z' = lens_bz``; the sky
    noise set so that the faintest image (D) has S/N = ``faint_snr`` in z'.

    Returns
    -------
    dict
        ``g`` (B), ``z`` (z'), ``var_g``, ``var_z``, ``psf_g``, ``psf_z``, ``pixel_scale``,
        ``x``, ``y`` (HST image positions, arcsec from the lens, x = -dRA), ``label``.
    """
    rng = np.random.default_rng(seed)
    n, s = size, pixel_scale
    c = (n - 1) / 2
    pb, pz = gaussian_psf(25, fwhm_b / s), gaussian_psf(25, fwhm_z / s)
    lens = system.main_lens()
    x, y = system.x - lens[0], system.y - lens[1]
    zq = np.array([system.image_mags["F814W"][i] for i in range(system.n_images)])
    f_faint = mag_to_flux(zq.max())
    sigma_z = f_faint / (faint_snr * np.sqrt(1.0 / np.sum(pz**2)))
    out = {"pixel_scale": s, "psf_g": pb, "psf_z": pz, "x": x, "y": y,
           "label": "rendering of the Subaru view from HST astrometry (Anguita et al. 2009)"}
    for band, psf, off, loff, sig in (("g", pb, qso_bz, lens_bz, sigma_z * 10**(-0.4 * 1.0)),
                                      ("z", pz, 0.0, 0.0, sigma_z)):
        img = sersic((n, n), c, c, mag_to_flux(lens_z + loff), reff / s, 4.0, 0.85, 0.0,
                     psf=psf)
        img = img + point_sources((n, n), c + x / s, c + y / s, mag_to_flux(zq + off), psf)
        var = np.full((n, n), sig**2)
        out[band] = img + rng.normal(0, sig, (n, n))
        out[f"var_{band}"] = var
    return out


def fit_real_quad(image, variance, wcs, ra, dec, x_ref, y_ref, *, fwhm_grid=None, mask=None):
    """Four point sources on a real image, compared with published relative astrometry.

    The PSF is a circular Gaussian whose FWHM is chosen on ``fwhm_grid`` (arcsec) by the
    lowest chi^2 of the four-source fit (an assumption: no star in the stamp).  Fitted
    pixels go to the sky through the WCS and to offsets ``x = -dRA cos(dec)``,
    ``y = dDec`` (arcsec) about (``ra``, ``dec``); they are matched to the published
    ``x_ref, y_ref`` (same convention) by the permutation and common shift that minimise
    the residuals.  The same is done with the x axis flipped (the wrong parity) to show
    the orientation is right.

    Returns
    -------
    dict
        ``fwhm`` (arcsec), ``offsets`` (arcsec, per published image), ``rms``,
        ``rms_flipped``, ``x``, ``y`` (fitted, matched order), ``flux``.
    """
    from astropy.wcs.utils import proj_plane_pixel_scales

    image = np.asarray(image, float)
    w = np.where(np.isfinite(variance) & (variance > 0), 1.0 / np.where(variance > 0,
                                                                          variance, 1), 0.0)
    if mask is not None:
        w[mask] = 0.0
    scale = float(np.mean(proj_plane_pixel_scales(wcs)) * 3600)
    fwhm_grid = np.arange(0.7, 1.81, 0.05) if fwhm_grid is None else fwhm_grid
    best = None
    for f in fwhm_grid:
        ps = fit_point_sources(np.where(w > 0, image, np.nan), ShiftedPSF(gaussian_psf(
            21, f / scale)), 4, weights=w, min_separation=0.5 * f / scale)
        if best is None or ps.chi2 < best[1].chi2:
            best = (f, ps)
    f, ps = best
    r, d = wcs.all_pix2world(ps.x, ps.y, 0)
    x = -(r - ra) * np.cos(np.deg2rad(dec)) * 3600
    y = (d - dec) * 3600

    def match(xx, yy):
        res = None
        for perm in permutations(range(4)):
            dx = x_ref - xx[list(perm)]
            dy = y_ref - yy[list(perm)]
            sx, sy = dx.mean(), dy.mean()
            rms = np.sqrt(np.mean((dx - sx) ** 2 + (dy - sy) ** 2))
            if res is None or rms < res[0]:
                res = (rms, perm, np.hypot(dx - sx, dy - sy))
        return res

    rms, perm, offs = match(x, y)
    rms_flip, _, _ = match(-x, y)
    p = list(perm)
    return {"fwhm": float(f), "offsets": offs.tolist(), "rms": float(rms),
            "rms_flipped": float(rms_flip), "x": x[p].tolist(), "y": y[p].tolist(),
            "flux": ps.flux[p].tolist(), "pixel_scale": scale}
