"""The potential quad / double rule of Chan et al. (2015), Section 2.3.

Of four fitted point sources with brightnesses ``B1 >= B2 >= B3 >= B4``, an object is a
*potential double* when ``B4 / B1 < 0.2`` and the angle ``theta12`` subtended by the two
brightest at the lens centre exceeds 120 deg, and a *potential quad* otherwise.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["DOUBLE_ANGLE", "DOUBLE_RATIO", "Configuration", "classify_configuration"]

#: B4/B1 below this (with a wide theta12) makes a potential double.
DOUBLE_RATIO = 0.2
#: theta12 above this (deg, with a faint B4) makes a potential double.
DOUBLE_ANGLE = 120.0


@dataclass(frozen=True)
class Configuration:
    """Outcome of the rule for N objects (arrays of length N).

    Attributes
    ----------
    kind : ndarray of str
        ``"quad"`` or ``"double"``.
    order : ndarray of int, (N, 4)
        Indices of the point sources by decreasing brightness (B1 first).
    b4_b1 : ndarray
        ``B4 / B1``.
    theta12 : ndarray
        Angle between B1 and B2 seen from the lens centre (deg, 0-180).
    """

    kind: np.ndarray
    order: np.ndarray
    b4_b1: np.ndarray
    theta12: np.ndarray


def classify_configuration(x, y, flux, center, *, ratio=DOUBLE_RATIO, angle=DOUBLE_ANGLE):
    """Apply the Section 2.3 rule to one or N four-point-source configurations.

    Parameters
    ----------
    x, y : array_like, (4,) or (N, 4)
        Point-source positions (arcsec or pixels: any unit, same as ``center``).
    flux : array_like, (4,) or (N, 4)
        Point-source brightnesses (any unit; B1 must be positive).
    center : array_like, (2,) or (N, 2)
        Lens-light centroid.
    ratio, angle : float
        Thresholds of the rule (paper: 0.2 and 120 deg).

    Returns
    -------
    Configuration
        With arrays of length 1 for a single configuration.

    Raises
    ------
    ValueError
        Non-finite input, a non-positive brightest flux, wrong shapes, or B1 / B2 on the
        lens centre (theta12 undefined).
    """
    x = np.atleast_2d(np.asarray(x, dtype=float))
    y = np.atleast_2d(np.asarray(y, dtype=float))
    flux = np.atleast_2d(np.asarray(flux, dtype=float))
    center = np.atleast_2d(np.asarray(center, dtype=float))
    if not (x.shape == y.shape == flux.shape and x.shape[1:] == (4,)):
        msg = f"x, y and flux must have shape (N, 4), got {x.shape}, {y.shape}, {flux.shape}"
        raise ValueError(msg)
    if center.shape != (x.shape[0], 2):
        msg = f"center must have shape (N, 2) = {(x.shape[0], 2)}, got {center.shape}"
        raise ValueError(msg)
    for name, a in (("x", x), ("y", y), ("flux", flux), ("center", center)):
        if not np.all(np.isfinite(a)):
            msg = f"{name} contains non-finite values"
            raise ValueError(msg)
    order = np.argsort(-flux, axis=1, kind="stable")
    b = np.take_along_axis(flux, order, axis=1)
    if np.any(b[:, 0] <= 0):
        msg = "the brightest point source must have a positive flux"
        raise ValueError(msg)
    rows = np.arange(x.shape[0])
    v1 = np.stack([x[rows, order[:, 0]], y[rows, order[:, 0]]], -1) - center
    v2 = np.stack([x[rows, order[:, 1]], y[rows, order[:, 1]]], -1) - center
    n1, n2 = np.hypot(*v1.T), np.hypot(*v2.T)
    if np.any((n1 == 0) | (n2 == 0)):
        msg = "B1 or B2 lies on the lens centre: theta12 is undefined"
        raise ValueError(msg)
    cross = v1[:, 0] * v2[:, 1] - v1[:, 1] * v2[:, 0]
    dot = np.sum(v1 * v2, axis=1)
    theta12 = np.rad2deg(np.abs(np.arctan2(cross, dot)))
    b4_b1 = b[:, 3] / b[:, 0]
    double = (b4_b1 < ratio) & (theta12 > angle)
    return Configuration(np.where(double, "double", "quad"), order, b4_b1, theta12)
