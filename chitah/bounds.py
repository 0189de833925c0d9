"""Checks of user-given numbers at the public boundaries, the parameter named."""

from __future__ import annotations

import numbers
from dataclasses import fields

import numpy as np

__all__ = ["PIXEL_SCALE_RANGE", "check_fields", "check_number", "check_pixel_scale",
           "from_mapping"]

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
