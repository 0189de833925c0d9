"""The field population of a simulated survey: stars and galaxies to the survey depth.

What a real tile holds besides lenses, and where a lens search meets its false
positives: galaxies of both colours and all sizes (smooth early types, discs, discs with
red bulges), stars over the whole magnitude range (the bright ones saturate), all placed
at random, so that galaxies overlap galaxies and stars as they do on the sky.

Numbers (z band, AB; :class:`FieldConfig`):

* Galaxy counts rise as ``dN/dm ~ 10^(0.33 m)`` from z = 17 to 24.5 (about 90,000 per
  deg^2, 25 per arcmin^2, the density of a CFHTLS-Wide-like i < 24.5 catalogue).
* Early types (red, ``g - z`` 1.3-2.4, Sersic n 3-5) are 40% at z = 18 and 15% at 24;
  late types are exponential discs (``g - z`` 0.2-1.3); 30% of the late types brighter
  than z = 22 carry a red bulge (20-50% of the z flux): the classic red-core, blue-ring
  look-alike of a lens.
* Half-light radii follow a size-magnitude relation, ``r_eff = 0.55" 10^(-0.15 (z - 20))``
  for early types, 1.3 times that for discs, 0.15 dex scatter, at least 0.1".
* Stars: ``dN/dm ~ 10^(0.12 m)`` from z = 14 to 24 (about 5,000 per deg^2); colours
  ``g - z`` 0.3-1.6 (halo), a third 1.6-3.5 (M dwarfs).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .render import mag_to_flux, sersic

__all__ = ["FieldConfig", "draw_galaxies", "draw_stars", "render_galaxy"]


@dataclass(frozen=True)
class FieldConfig:
    """The field population (densities per deg^2; magnitudes z band, AB)."""

    galaxy_density: float = 90000.0
    galaxy_mag: tuple = (17.0, 24.5)
    galaxy_slope: float = 0.33
    red_fraction_bright: float = 0.40   # at z = 18
    red_fraction_faint: float = 0.15    # at z = 24
    bulge_fraction: float = 0.30        # of discs brighter than z = 22
    reff_at_20: float = 0.55            # arcsec, early types at z = 20
    star_density: float = 5000.0
    star_mag: tuple = (14.0, 24.0)
    star_slope: float = 0.12


def _powerlaw_mags(rng, n, lo, hi, slope):
    """``n`` magnitudes in [lo, hi] with ``dN/dm ~ 10^(slope m)``."""
    a = 10 ** (slope * lo)
    b = 10 ** (slope * hi)
    return np.log10(a + rng.random(n) * (b - a)) / slope


def draw_stars(rng, n, cfg):
    """``(zmag, g - z)`` of ``n`` field stars."""
    zmag = _powerlaw_mags(rng, n, *cfg.star_mag, cfg.star_slope)
    dwarf = rng.random(n) < 1 / 3
    gz = np.where(dwarf, rng.uniform(1.6, 3.5, n), rng.uniform(0.3, 1.6, n))
    return zmag, gz


def draw_galaxies(rng, n, cfg):
    """Parameters of ``n`` field galaxies: a list of dicts (see :func:`render_galaxy`)."""
    zmag = _powerlaw_mags(rng, n, *cfg.galaxy_mag, cfg.galaxy_slope)
    t = np.clip((zmag - 18.0) / 6.0, 0.0, 1.0)
    red_frac = cfg.red_fraction_bright + t * (cfg.red_fraction_faint - cfg.red_fraction_bright)
    out = []
    for m, fr in zip(zmag, red_frac, strict=True):
        red = rng.random() < fr
        reff = cfg.reff_at_20 * 10 ** (-0.15 * (m - 20.0) + rng.normal(0, 0.15))
        g = {"zmag": float(m), "q": float(rng.uniform(0.5, 1.0) if red else
                                          rng.uniform(0.2, 1.0)),
             "pa": float(rng.uniform(0, np.pi))}
        if red:
            g.update(kind="early", n=float(rng.uniform(3.0, 5.0)), gz=float(rng.uniform(1.3, 2.4)),
                     reff=float(max(reff, 0.1)), gradient=float(rng.uniform(0.05, 0.25)))
        else:
            g.update(kind="disc", n=float(rng.uniform(0.7, 1.5)), gz=float(rng.uniform(0.2, 1.3)),
                     reff=float(max(1.3 * reff, 0.1)), gradient=0.0)
            if m < 22.0 and rng.random() < cfg.bulge_fraction:
                g.update(kind="bulge+disc", bulge_frac=float(rng.uniform(0.2, 0.5)),
                         bulge_gz=float(rng.uniform(1.4, 2.2)),
                         bulge_reff=float(max(0.25 * g["reff"], 0.1)))
        out.append(g)
    return out


def render_galaxy(gal, x, y, shape, psfs, pixel_scale, zeropoint=30.0):
    """Noise-free g and z stamps of one field galaxy centred at ``(x, y)`` (pixels).

    Parameters
    ----------
    gal : dict
        From :func:`draw_galaxies`: ``zmag``, ``gz``, ``n``, ``reff`` (arcsec), ``q``,
        ``pa`` (rad), ``gradient`` (g-band r_eff / z-band r_eff - 1), and for
        ``kind == "bulge+disc"`` ``bulge_frac`` (of the z flux), ``bulge_gz``,
        ``bulge_reff`` (arcsec).
    x, y : float
        Centre in stamp pixels.
    shape : (int, int)
    psfs : dict
        ``{"g": stamp, "z": stamp}``.
    pixel_scale : float
        Arcsec per pixel.

    Returns
    -------
    dict
        ``{"g": ndarray, "z": ndarray}``.
    """
    s = pixel_scale
    fz = mag_to_flux(gal["zmag"], zeropoint)
    parts = [(1.0, gal["gz"], gal["reff"], gal["n"], gal["q"], gal["gradient"])]
    if gal["kind"] == "bulge+disc":
        b = gal["bulge_frac"]
        parts = [(1 - b, gal["gz"], gal["reff"], gal["n"], gal["q"], 0.0),
                 (b, gal["bulge_gz"], gal["bulge_reff"], 4.0, min(1.0, gal["q"] + 0.3), 0.0)]
    out = {}
    for band in ("g", "z"):
        img = np.zeros(shape)
        for frac, gz, reff, n, q, grad in parts:
            flux = frac * fz * (10 ** (-0.4 * gz) if band == "g" else 1.0)
            r = reff * (1 + grad if band == "g" else 1.0) / s
            img += sersic(shape, x, y, flux, r, n, q, gal["pa"], psf=psfs[band])
        out[band] = img
    return out
