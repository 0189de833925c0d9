"""Non-lenses that look like lenses: the kinds of the paper's false positives.

Section 4.1 and Figure 6 of Chan et al. (2015) name what the Space Warps duds were and
what fooled CHITAH: chance alignments of blue point sources near galaxies, blue
star-forming rings and knots, spiral arms with blue clumps, blue companions, stars next
to galaxies; and plain galaxies whose colour gradients leave blue residuals.  Each kind
is rendered here around a galaxy at the cutout centre, with lens-like separations
(0.5"-3") and brightnesses.
"""

from __future__ import annotations

import numpy as np

from .render import mag_to_flux, point_sources, ring, sersic

__all__ = ["DUD_KINDS", "render_dud"]

DUD_KINDS = ("chance", "ring", "spiral", "companion", "star", "plain")


def _galaxy(rng, survey, psfs, c, *, gz=(1.3, 2.2), n=(2.5, 5.0), zmag=(17.8, 21.0),
            reff=(0.4, 1.4), gradient=(0.05, 0.25)):
    s = survey.pixel_scale
    gradient = rng.uniform(*gradient)
    p = {"colour_gradient": gradient, "lens_zmag": rng.uniform(*zmag),
         "lens_gz": rng.uniform(*gz), "lens_n": rng.uniform(*n),
         "lens_reff": rng.uniform(*reff), "lens_q": rng.uniform(0.45, 1.0),
         "lens_pa": rng.uniform(0, 180.0)}
    shape = (survey.size, survey.size)
    imgs = {}
    for band, psf, off, grad in (("g", psfs[0], p["lens_gz"], 1 + gradient),
                                 ("z", psfs[1], 0.0, 1.0)):
        imgs[band] = sersic(shape, c[0], c[1], mag_to_flux(p["lens_zmag"] + off,
                                                          survey.zeropoint),
                            p["lens_reff"] * grad / s, p["lens_n"], p["lens_q"],
                            np.deg2rad(p["lens_pa"]), psf=psf)
    return imgs, p


def _points(rng, k, rmin, rmax, center, s):
    r = rng.uniform(rmin, rmax, k) / s
    a = rng.uniform(0, 2 * np.pi, k)
    return center[0] + r * np.cos(a), center[1] + r * np.sin(a)


def _add(imgs, survey, psfs, x, y, zmag, gz, kind="point", size=0.0, q=1.0, pa=0.0):
    shape = (survey.size, survey.size)
    for band, psf, off in (("g", psfs[0], gz), ("z", psfs[1], 0.0)):
        f = mag_to_flux(np.asarray(zmag) + off, survey.zeropoint)
        if kind == "point":
            imgs[band] = imgs[band] + point_sources(shape, x, y, f, psf)
        else:
            for xi, yi, fi in zip(np.atleast_1d(x), np.atleast_1d(y), np.atleast_1d(f),
                                  strict=True):
                imgs[band] = imgs[band] + sersic(shape, xi, yi, fi, size / survey.pixel_scale,
                                                 1.0, q, pa, psf=psf)


def render_dud(rng, kind, survey, psfs):
    """Noise-free g and z images of one dud, and its truth columns.

    Parameters
    ----------
    rng : numpy.random.Generator
    kind : str
        One of :data:`DUD_KINDS`.
    survey : chitah.sim.simulate.SurveyConfig
    psfs : (ndarray, ndarray)
        g and z PSF stamps.

    Returns
    -------
    images : dict
        ``{"g": ndarray, "z": ndarray}``.
    truth : dict
        Galaxy parameters and ``light_x``, ``light_y`` (arcsec from the centre).
    """
    s = survey.pixel_scale
    c0 = (survey.size - 1) / 2.0
    c = c0 + rng.uniform(-0.5, 0.5, 2)
    if kind == "chance":  # blue point sources (quasars, blue stars) at lens-like offsets
        imgs, p = _galaxy(rng, survey, psfs, c)
        k = int(rng.integers(2, 5))
        x, y = _points(rng, k, 0.5, 2.8, c, s)
        _add(imgs, survey, psfs, x, y, rng.uniform(20.0, 24.5, k), rng.normal(0.4, 0.3, k))
    elif kind == "ring":  # a blue star-forming ring with knots
        imgs, p = _galaxy(rng, survey, psfs, c, n=(1.0, 2.5), gz=(1.0, 1.8))
        radius, q, pa = rng.uniform(0.8, 2.0), rng.uniform(0.6, 1.0), rng.uniform(0, np.pi)
        for band, psf, off in (("g", psfs[0], rng.uniform(0.3, 0.8)), ("z", psfs[1], 0.0)):
            f = mag_to_flux(rng.uniform(21.0, 23.0) + off, survey.zeropoint)
            imgs[band] = imgs[band] + ring((survey.size,) * 2, c[0], c[1], f, radius / s,
                                           rng.uniform(0.12, 0.3) / s, q, pa, psf=psf)
        k = int(rng.integers(3, 7))
        a = rng.uniform(0, 2 * np.pi, k)
        x = c[0] + radius / s * np.cos(a) * np.cos(pa) - q * radius / s * np.sin(a) * np.sin(pa)
        y = c[1] + radius / s * np.cos(a) * np.sin(pa) + q * radius / s * np.sin(a) * np.cos(pa)
        _add(imgs, survey, psfs, x, y, rng.uniform(22.0, 24.5, k), rng.normal(0.4, 0.3, k))
    elif kind == "spiral":  # a disc with two arms of blue clumps
        imgs, p = _galaxy(rng, survey, psfs, c, n=(0.8, 1.5), gz=(0.9, 1.5), reff=(0.8, 1.8),
                          zmag=(18.5, 21.0))
        arms, k = 2, int(rng.integers(5, 11))
        t = rng.uniform(0.3, 2.5, k)
        arm = rng.integers(0, arms, k)
        a0, pitch = rng.uniform(0, 2 * np.pi), rng.uniform(0.25, 0.45)
        r = 0.5 * np.exp(pitch * t * 2) / s
        ang = a0 + t * 2 + arm * np.pi
        _add(imgs, survey, psfs, c[0] + r * np.cos(ang), c[1] + r * np.sin(ang),
             rng.uniform(22.0, 24.5, k), rng.normal(0.3, 0.3, k), kind="clump",
             size=0.15)
    elif kind == "companion":  # small blue galaxies near a red one
        imgs, p = _galaxy(rng, survey, psfs, c)
        k = int(rng.integers(1, 3))
        x, y = _points(rng, k, 1.0, 3.0, c, s)
        _add(imgs, survey, psfs, x, y, rng.uniform(20.5, 23.5, k), rng.normal(0.6, 0.3, k),
             kind="clump", size=rng.uniform(0.15, 0.4), q=rng.uniform(0.5, 1.0),
             pa=rng.uniform(0, np.pi))
    elif kind == "star":  # a foreground star beside the galaxy
        imgs, p = _galaxy(rng, survey, psfs, c)
        x, y = _points(rng, 1, 1.0, 3.0, c, s)
        _add(imgs, survey, psfs, x, y, rng.uniform(18.0, 22.5, 1), rng.uniform(-0.3, 2.5, 1))
    elif kind == "plain":  # an early-type galaxy with its colour gradient, nothing else
        imgs, p = _galaxy(rng, survey, psfs, c)
    else:
        msg = f"unknown dud kind {kind!r}; known: {DUD_KINDS}"
        raise ValueError(msg)
    p["light_x"], p["light_y"] = (c[0] - c0) * s, (c[1] - c0) * s
    return imgs, p
