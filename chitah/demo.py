"""A simulated data release: tiles with stars, field galaxies, injected lenses and duds.

The embedded default run of the workflow.  Each tile is a g and a z image on one TAN
grid (0.186"/pixel, North up, East left) with its own Moffat PSFs (g wider than z, both
varying from tile to tile), sky and Poisson noise from the depths of
:class:`chitah.simulate.SurveyConfig`, ~100 stars (for the PSF stage), ~150 field
galaxies, and mock quads, doubles and duds from :mod:`chitah.simulate`, rendered with the
tile's PSFs and placed at least 12" apart.  The truth table lists every injected object.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
from astropy.wcs import WCS

from .duds import render_dud
from .psf import moffat_alpha_from_fwhm, moffat_psf
from .render import add_noise, mag_to_flux, point_sources, sersic
from .simulate import PopulationConfig, SurveyConfig, _render_lens, _truth_row

__all__ = ["DemoConfig", "simulate_tile", "tile_names"]


@dataclass(frozen=True)
class DemoConfig:
    """The demo release (numbers per tile unless said otherwise)."""

    n_tiles: int = 4
    size: int = 1500
    pixel_scale: float = 0.186
    ra0: float = 150.1
    dec0: float = 2.2
    n_stars: int = 100
    n_galaxies: int = 150
    n_quads: int = 6
    n_doubles: int = 6
    n_duds: int = 8
    fwhm_g: float = 0.85
    fwhm_z: float = 0.72
    fwhm_scatter: float = 0.04
    moffat_beta: float = 3.2
    psf_size: int = 31
    seed: int = 1

    def population(self):
        """Lenses a survey can find: bright or faint, theta_e above 0.8"."""
        return PopulationConfig(theta_e=(0.8, 2.3), group_weights={"bright": 2.0, "faint": 1.0,
                                                                   "ultrafaint": 0.0})


def tile_names(cfg):
    """Names of the demo tiles."""
    return [f"demo{i:02d}" for i in range(cfg.n_tiles)]


def _wcs(cfg, i):
    w = WCS(naxis=2)
    step = cfg.size * cfg.pixel_scale / 3600.0
    w.wcs.ctype = ["RA---TAN", "DEC--TAN"]
    w.wcs.crval = [cfg.ra0 + (i % 2) * step / np.cos(np.deg2rad(cfg.dec0)),
                   cfg.dec0 + (i // 2) * step]
    w.wcs.crpix = [(cfg.size + 1) / 2.0, (cfg.size + 1) / 2.0]
    s = cfg.pixel_scale / 3600.0
    w.wcs.cd = [[-s, 0.0], [0.0, s]]
    return w


def _positions(rng, n, size, margin, min_dist, taken=()):
    pts = list(taken)
    out = []
    for _ in range(50 * n):
        if len(out) == n:
            break
        p = rng.uniform(margin, size - 1 - margin, 2)
        if all(np.hypot(*(p - q)) >= min_dist for q in pts):
            pts.append(p)
            out.append(p)
    return np.array(out).reshape(-1, 2)


def _add(image, stamp, x, y):
    """Add ``stamp`` (odd side) centred on integer pixel (x, y), clipped to the image."""
    h = stamp.shape[0] // 2
    ny, nx = image.shape
    y0, x0 = y - h, x - h
    ya, yb, xa, xb = max(y0, 0), min(y0 + stamp.shape[0], ny), max(x0, 0), min(x0 + stamp.shape[1],
                                                                               nx)
    if ya < yb and xa < xb:
        image[ya:yb, xa:xb] += stamp[ya - y0:yb - y0, xa - x0:xb - x0]


def simulate_tile(cfg, index):
    """Images, variances, WCS, PSFs and truth of demo tile ``index``.

    Returns
    -------
    dict
        ``images`` and ``variances`` ({"g", "z"} float32 arrays), ``wcs``, ``psfs``
        ({"g", "z"} true PSF stamps), ``fwhm`` ({"g", "z"} arcsec), ``truth`` (list of
        dicts of the injected objects, with ``id``, ``ra``, ``dec``, ``tile``).
    """
    rng = np.random.default_rng([cfg.seed, 1000 + index])
    s, n = cfg.pixel_scale, cfg.size
    fwhm = {"g": cfg.fwhm_g + rng.normal(0, cfg.fwhm_scatter),
            "z": cfg.fwhm_z + rng.normal(0, cfg.fwhm_scatter)}
    psfs = {b: moffat_psf(cfg.psf_size, moffat_alpha_from_fwhm(fwhm[b] / s, cfg.moffat_beta),
                          cfg.moffat_beta) for b in "gz"}
    survey = replace(SurveyConfig(psf="moffat"), pixel_scale=s)
    sky = survey.sky_sigma()
    model = {b: np.zeros((n, n)) for b in "gz"}
    pop = cfg.population()
    wcs = _wcs(cfg, index)
    name = tile_names(cfg)[index]
    # injected lenses and duds, 12" apart and from the edges
    kinds = ["quad"] * cfg.n_quads + ["double"] * cfg.n_doubles + ["dud"] * cfg.n_duds
    pos = _positions(rng, len(kinds), n, 40, 12.0 / s)
    truth = []
    for k, (kind, (px, py)) in enumerate(zip(kinds, pos, strict=False)):
        orng = np.random.default_rng([cfg.seed, 2000 + index, k])
        if kind == "dud":
            dud = pop.dud_kinds[k % len(pop.dud_kinds)]
            stamps, extra = render_dud(orng, dud, survey, (psfs["g"], psfs["z"]))
            t = _truth_row(survey.size)
            t.update(extra)
            t.update({"type": "dud", "dud_kind": dud})
        else:
            stamps, t = _render_lens(orng, kind, survey, pop, (psfs["g"], psfs["z"]))
        ix, iy = int(round(px)), int(round(py))
        for b in "gz":
            _add(model[b], stamps[b], ix, iy)
        ra, dec = wcs.wcs_pix2world([ix + t["light_x"] / s], [iy + t["light_y"] / s], 0)
        t.update({"id": f"{name}-inj{k:03d}", "tile": name, "ra": float(ra[0]),
                  "dec": float(dec[0]), "x": ix, "y": iy})
        truth.append(t)
    # stars, then field galaxies, away from the injected objects
    spos = _positions(rng, cfg.n_stars, n, 20, 6.0 / s, taken=pos)
    zmag = rng.uniform(17.5, 22.5, len(spos))
    gz = rng.uniform(0.2, 2.4, len(spos))
    for b, off in (("g", gz), ("z", 0.0)):
        model[b] += _points(spos, mag_to_flux(zmag + off), psfs[b], n)
    gpos = _positions(rng, cfg.n_galaxies, n, 20, 5.0 / s, taken=np.vstack([pos, spos]))
    for px, py in gpos:
        zm, col = rng.uniform(19.0, 23.5), rng.uniform(0.4, 2.2)
        reff, nser = rng.uniform(0.3, 1.2) / s, rng.uniform(1.0, 4.5)
        q, pa = rng.uniform(0.4, 1.0), rng.uniform(0, np.pi)
        ix, iy = int(round(px)), int(round(py))
        for b, off in (("g", col), ("z", 0.0)):
            st = sersic((61, 61), 30 + px - ix, 30 + py - iy, mag_to_flux(zm + off), reff, nser,
                        q, pa, psf=psfs[b])
            _add(model[b], st, ix, iy)
    images, variances = {}, {}
    for b, sig in zip("gz", sky, strict=True):
        img, var = add_noise(model[b], sig, survey.gain, rng)
        images[b], variances[b] = img.astype(np.float32), var.astype(np.float32)
    return {"images": images, "variances": variances, "wcs": wcs, "psfs": psfs, "fwhm": fwhm,
            "truth": truth}


def _points(pos, flux, psf, n):
    out = np.zeros((n, n))
    h = psf.shape[0] // 2 + 1
    for (px, py), f in zip(pos, flux, strict=True):
        ix, iy = int(round(px)), int(round(py))
        st = point_sources((2 * h + 1, 2 * h + 1), [h + px - ix], [h + py - iy], [f], psf)
        _add(out, st, ix, iy)
    return out
