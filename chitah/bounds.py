"""Checks of user-given numbers and PSF stamps at the public boundaries, the parameter
named (used by the readers of :mod:`chitah.io` and by the method alike)."""

from __future__ import annotations

import numbers
from dataclasses import fields

import numpy as np

__all__ = ["PIXEL_SCALE_RANGE", "PSF_LOBE_FRACTION", "PSF_LOBE_SIGNIFICANCE", "PSF_SUM_TOL",
           "check_fields", "check_number", "check_pixel_scale", "check_psf", "from_mapping"]

#: Pixel scales (arcsec per pixel) accepted from a user, a stack or a tile's WCS: from
#: HST-like imaging (0.03") to the coarsest wide-field surveys (a few arcsec); outside it
#: a WCS in degrees taken for arcsec (or the reverse) is the usual cause.
PIXEL_SCALE_RANGE = (0.01, 5.0)


def check_number(value, name, *, integer=False, low=None, high=None, low_open=False,
                 high_open=False):
    """``value`` if it is a finite real number (an integer with ``integer``) within the
    bounds, else a ValueError naming ``name``.  A bool is not a number, nor is ``"3"``.

    Parameters
    ----------
    value : object
    name : str
        How the message names the parameter (``"SurveyConfig.size"``, ``"n_quads"``).
    integer : bool
    low, high : float, optional
        Bounds, included unless ``low_open`` / ``high_open``.

    Returns
    -------
    int or float
    """
    kind, what = (numbers.Integral, "an integer") if integer else (numbers.Real, "a number")
    if isinstance(value, bool) or not isinstance(value, kind):
        raise ValueError(f"{name} must be {what}, got {value!r}")
    if not np.isfinite(value):
        raise ValueError(f"{name} must be finite, got {value!r}")
    below = low is not None and (value < low or (low_open and value == low))
    above = high is not None and (value > high or (high_open and value == high))
    if below or above:
        lo = "" if low is None else f"{'>' if low_open else '>='} {low}"
        hi = "" if high is None else f"{'<' if high_open else '<='} {high}"
        raise ValueError(f"{name} must be {' and '.join(x for x in (lo, hi) if x)}, "
                         f"got {value!r}")
    return value


def check_pixel_scale(value, name="pixel_scale"):
    """A pixel scale (arcsec/pixel) within :data:`PIXEL_SCALE_RANGE`."""
    lo, hi = PIXEL_SCALE_RANGE
    try:
        return float(check_number(value, name, low=lo, high=hi))
    except ValueError as exc:
        raise ValueError(f"{exc} (arcsec per pixel)") from None


def check_fields(obj, bounds):
    """Every field of a dataclass instance named in ``bounds`` checked by
    :func:`check_number`, integer where the field's annotation is ``int``; the message
    names ``Class.field``.

    ``bounds`` maps a field to ``(low, high)`` (inclusive, None for no bound) or
    ``(low, high, low_open)``.
    """
    owner = type(obj).__name__
    for f in fields(obj):
        if f.name in bounds:
            lo, hi, *rest = bounds[f.name]
            check_number(getattr(obj, f.name), f"{owner}.{f.name}",
                         integer=str(f.type) == "int", low=lo, high=hi,
                         low_open=bool(rest and rest[0]))


def from_mapping(cls, mapping, what):
    """``cls(**mapping)`` for a dataclass, unknown keys (or a mapping that is none) a
    ValueError naming ``what`` (a file, a config section) and the keys."""
    if not isinstance(mapping, dict):
        raise ValueError(f"{what}: must be a mapping of {cls.__name__} fields, got "
                         f"{type(mapping).__name__}")
    names = [f.name for f in fields(cls)]
    unknown = sorted(set(mapping) - set(names))
    if unknown:
        raise ValueError(f"{what}: unknown key(s) {unknown} of {cls.__name__}; known: "
                         f"{', '.join(names)}")
    return cls(**mapping)


#: Largest accepted deviation of a PSF's sum from one.
PSF_SUM_TOL = 1e-3
#: Largest accepted fraction of a PSF's flux cancelled by negative lobes: how far its
#: encircled flux (summed outwards from the centre) rises above its total.  Lobes (a
#: sharpened or badly background-subtracted stamp) that still sum to one make every real
#: lens look like a misfit (lobes cancelling 2% already turn a borderline mock quad of the
#: tests into a non-lens).  Pixel noise makes the encircled flux wander too (an ePSF with
#: 1% of the peak as noise per pixel: up to 4-7% in 99% of draws), so a lobe must also
#: stand out of the noise by ``PSF_LOBE_SIGNIFICANCE`` (noise alone: below 2.7 in 99%).
PSF_LOBE_FRACTION = 0.05
PSF_LOBE_SIGNIFICANCE = 4.0


def _lobes(psf):
    """``(lobes, noise)``: how far the encircled flux of a stamp (pixels summed by distance
    from the centre) rises above its total, and the wander pixel noise alone would give
    (the noise, from pixel-to-pixel differences in the outer half, times the square root
    of the number of pixels); both as fractions of the total."""
    cy, cx = psf.shape[0] // 2, psf.shape[1] // 2
    yy, xx = np.indices(psf.shape)
    r = np.hypot(yy - cy, xx - cx)
    total = psf.sum()
    ee = np.cumsum(psf.ravel()[np.argsort(r, axis=None, kind="stable")])
    diff = np.diff(psf, axis=1)[r[:, 1:] > min(psf.shape) / 4]
    sigma = 1.4826 * np.median(np.abs(diff - np.median(diff))) / np.sqrt(2) if diff.size else 0.0
    return float(max(ee.max() - total, 0.0) / total), float(sigma * np.sqrt(psf.size) / total)


def check_psf(psf, name="psf", *, tol=PSF_SUM_TOL):
    """Validate a PSF stamp; return it as float64.

    Raises
    ------
    ValueError
        Naming ``name``, if the stamp is not 2-D, has an even side, is not finite, does not
        sum to one within ``tol``, has negative lobes (its encircled flux rises more than
        ``PSF_LOBE_FRACTION`` above its total, and ``PSF_LOBE_SIGNIFICANCE`` times more than
        its pixel noise would make it), or does not peak within one pixel of its
        centre.
    """
    psf = np.asarray(psf, dtype=float)
    if psf.ndim != 2:
        msg = f"{name}: a PSF stamp must be 2-D, got shape {psf.shape}"
        raise ValueError(msg)
    if psf.shape[0] % 2 == 0 or psf.shape[1] % 2 == 0:
        msg = f"{name}: PSF stamp sides must be odd (centred on a pixel), got {psf.shape}"
        raise ValueError(msg)
    if not np.all(np.isfinite(psf)):
        msg = f"{name}: PSF stamp contains non-finite values"
        raise ValueError(msg)
    total = psf.sum()
    if abs(total - 1.0) > tol:
        msg = (f"{name}: PSF stamp must sum to 1 (got {total:.6g}); "
               f"normalise it (chitah.method.psf.normalize_psf) if that is intended")
        raise ValueError(msg)
    lobes, noise = _lobes(psf)
    if lobes > PSF_LOBE_FRACTION and lobes > PSF_LOBE_SIGNIFICANCE * noise:
        msg = (f"{name}: PSF stamp has negative lobes ({lobes:.1%} of its flux is cancelled "
               f"by negative pixels farther out, {lobes / max(noise, 1e-300):.0f} times what "
               f"its noise gives; accepted: {PSF_LOBE_FRACTION:.0%}); they "
               f"would veto real lenses. Measure the PSF again, or clip the lobes "
               f"(np.clip(psf, 0, None)) and normalise")
        raise ValueError(msg)
    iy, ix = np.unravel_index(np.argmax(psf), psf.shape)
    cy, cx = psf.shape[0] // 2, psf.shape[1] // 2
    if abs(iy - cy) > 1 or abs(ix - cx) > 1:
        msg = f"{name}: PSF peak at pixel ({iy}, {ix}) is not at the centre ({cy}, {cx})"
        raise ValueError(msg)
    return psf
