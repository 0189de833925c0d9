"""Preselection of potential lens galaxies: the first stage of a survey search.

A lensed quasar from the ground is a red galaxy with blue point sources around it, and
when the quasar is bright it outshines the galaxy: the blend's colour is the quasar's,
its centroid sits on the images.  Cuts on the blend keep only the lenses whose galaxy
dominates.  So the colour and the extendedness are measured on the galaxy itself, after
a quick two-colour decomposition (:func:`chitah.survey.decompose.decompose`), and the object is
re-centred on the galaxy.  The cuts, in order, each recorded with the number left:

``magnitude``
    ``mag_min <= mag <= mag_max`` on the red-band magnitude of the whole object (galaxy
    and quasar light: a lens is never fainter than its galaxy).  Removes the faint
    majority of the detections, which the classifier could not use.
``masked``
    The galaxy's centre pixel is usable (not saturated, not off the tile).
``colour``
    ``colour_min <= colour <= colour_max`` on the galaxy's colour (blue - red, AB):
    the colour at the galaxy's centre once the blue point sources of a composite are
    removed.  Keeps red (early-type) lens galaxies whatever their quasars; removes blue
    galaxies, blue stars and quasars.  An object in which the decomposition found light
    of two colours (``two_colour``) passes whatever its colour: under the images of a
    bright quad the galaxy's colour is not measured (0.4-0.7, or 8, for four bright
    large quads of the survey benchmark whose galaxies have 1.4-2.1).
``extended``
    ``spread >= spread_min`` (SExtractor's ``SPREAD_MODEL`` of the galaxy's red light):
    removes stars and single point sources at every magnitude, the extendedness not
    shrinking with magnitude as a FWHM measured on an isophote does.

Objects whose galaxies coincide (within one FWHM: a lens detected as a galaxy and as
its brightest image) are kept once, the brighter detection (``duplicate``).
"""

from __future__ import annotations

import numpy as np

__all__ = ["CUTS", "DEFAULT_CUTS", "apply_cuts", "colour_in_range"]

#: The cuts in the order they are applied.
CUTS = ("magnitude", "masked", "colour", "extended", "duplicate")

#: Default cut values (red-band magnitudes and colours AB; ``spread`` dimensionless).
DEFAULT_CUTS = {"mag_min": 16.0, "mag_max": 22.5, "colour_min": 0.8, "colour_max": 3.5,
                "spread_min": 0.0015}


def check_cuts(cuts):
    """The default cuts updated by ``cuts``; unknown names or bad values raise ValueError
    naming them."""
    c = {**DEFAULT_CUTS, **(cuts or {})}
    unknown = set(c) - set(DEFAULT_CUTS)
    if unknown:
        msg = f"unknown preselection cut(s) {sorted(unknown)}; known: {sorted(DEFAULT_CUTS)}"
        raise ValueError(msg)
    for k, v in c.items():
        if isinstance(v, bool) or not isinstance(v, int | float) or not np.isfinite(v):
            raise ValueError(f"preselection cut {k!r} must be a finite number, got {v!r}")
    for lo, hi in (("mag_min", "mag_max"), ("colour_min", "colour_max")):
        if c[lo] > c[hi]:
            raise ValueError(f"preselection cuts: {lo} = {c[lo]} is above {hi} = {c[hi]}")
    return c


def colour_in_range(colour, cuts=None):
    """Whether each galaxy colour is within ``colour_min`` .. ``colour_max`` (inclusive;
    NaN: not), the colour cut without its two-colour exception.

    Parameters
    ----------
    colour : array_like
        Galaxy colours (blue - red, AB mag).
    cuts : dict, optional
        Overrides of :data:`DEFAULT_CUTS`.

    Returns
    -------
    ndarray of bool
    """
    c = check_cuts(cuts)
    colour = np.asarray(colour, dtype=float)
    with np.errstate(invalid="ignore"):
        return (colour >= c["colour_min"]) & (colour <= c["colour_max"])


def apply_cuts(mag, masked, colour, spread, x, y, cuts=None, *, duplicate_radius=4.0,
               two_colour=None):
    """Which objects pass, and the first cut each one failed.

    Parameters
    ----------
    mag : ndarray
        Red-band magnitude of the whole object.
    masked : ndarray of bool
        The galaxy's centre is masked.
    colour, spread : ndarray
        Of the galaxy (NaN where not measured: such objects fail the cut, the colour cut
        unless ``two_colour``).
    x, y : ndarray
        Galaxy centres (pixels of one frame), for the duplicate test.
    cuts : dict, optional
        Overrides of :data:`DEFAULT_CUTS`.
    duplicate_radius : float
        Pixels within which two galaxy centres are one object.
    two_colour : ndarray of bool, optional
        Where the decomposition found light of two colours: such objects pass the colour
        cut (None: none does).

    Returns
    -------
    keep : ndarray of bool
    failed : ndarray of str
        The name of the first cut failed (:data:`CUTS`), "" where kept.
    counts : dict
        Objects left after each cut, ``detected`` first.
    """
    c = check_cuts(cuts)
    mag, colour, spread = (np.asarray(a, dtype=float) for a in (mag, colour, spread))
    n = mag.size
    with np.errstate(invalid="ignore"):
        tests = {"magnitude": (mag >= c["mag_min"]) & (mag <= c["mag_max"]),
                 "masked": ~np.asarray(masked, dtype=bool),
                 "colour": colour_in_range(colour, c)
                 | (np.zeros(n, bool) if two_colour is None
                    else np.asarray(two_colour, dtype=bool)),
                 "extended": spread >= c["spread_min"]}
    keep = np.ones(n, bool)
    failed = np.full(n, "", dtype="U9")
    counts = {"detected": n}
    for name in CUTS[:-1]:
        drop = keep & ~tests[name]
        failed[drop] = name
        keep &= tests[name]
        counts[name] = int(keep.sum())
    dup = _duplicates(np.asarray(x, float), np.asarray(y, float), mag, keep, duplicate_radius)
    failed[dup] = "duplicate"
    keep &= ~dup
    counts["duplicate"] = int(keep.sum())
    return keep, failed, counts


def _duplicates(x, y, mag, keep, radius):
    """Kept objects whose centre lies within ``radius`` of a brighter kept one's."""
    idx = np.flatnonzero(keep)
    idx = idx[np.argsort(mag[idx], kind="stable")]
    out = np.zeros(x.size, bool)
    taken = []
    for i in idx:
        if any(np.hypot(x[i] - x[j], y[i] - y[j]) < radius for j in taken):
            out[i] = True
        else:
            taken.append(i)
    return out
