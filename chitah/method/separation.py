"""Colour separation of lens light and quasar light: Section 2.1 b)-d) and Table 1.

With PSF-matched cutouts ``g`` (blue) and ``z`` (red)::

    alpha = g(i_max) / z(i_max)     at the brightest z pixel           (step b, c)
    D1 = g - alpha z                                                    (Eq. 3)
    beta = z(i'_max) / D1(i'_max)   at the brightest |D1| pixel        (step d)
    D2 = z - beta D1                                                    (Eq. 4)

Table 1 maps ``D1`` and ``D2`` to the quasar image ``Q`` and the lens light ``L``:

========  ===================  =====================  ==========  ==========
case      colour               brighter in z          Q           L
========  ===================  =====================  ==========  ==========
1         quasar bluer         lens                   ``D1``      ``D2``
2         quasar bluer         quasar                 ``D2``      ``-D1``
3         quasar redder        lens                   ``-D1``     ``D2``
4         quasar redder        quasar                 ``D2``      ``D1``
========  ===================  =====================  ==========  ==========

Within a colour hypothesis the case follows from the sign of ``D1`` at its extreme pixel:
positive for cases 1 and 4, negative for cases 2 and 3.  Which hypothesis holds cannot be
told from the images; the classifier tries "bluer" first and retries "redder".
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .fftconv import fftconvolve

__all__ = ["HYPOTHESES", "Separation", "separate"]

HYPOTHESES = ("bluer", "redder")


@dataclass(frozen=True)
class Separation:
    """Quasar and lens images of one cutout under one colour hypothesis.

    Attributes
    ----------
    q, l : ndarray
        Quasar-only and lens-only images ``Q`` and ``L`` (units of the band they are
        scaled to: ``D1`` carries g units, ``D2`` z units).
    var_q, var_l : ndarray or None
        Their variances (from the input variances; None without them).
    case : int
        1-4 as in Table 1.
    alpha, beta : float
        The scale factors of Eqs. (3) and (4).
    peak_z, peak_d1 : tuple of int
        ``(row, col)`` of the brightest z pixel and of the extreme |D1| pixel.
    ambiguity : float
        The weaker extreme of ``D1`` over the stronger, ``min(max D1, -min D1) /
        max(...)``: near 0 the sign that picks the case is clear, near 1 a coin toss.
    """

    q: np.ndarray
    l: np.ndarray  # noqa: E741 - the paper's name
    var_q: np.ndarray | None
    var_l: np.ndarray | None
    case: int
    alpha: float
    beta: float
    peak_z: tuple
    peak_d1: tuple
    ambiguity: float = 0.0


def _argmax(image, mask):
    """(row, col) of the largest value outside ``mask``."""
    work = np.where(mask, -np.inf, image) if mask is not None else image
    return np.unravel_index(int(np.argmax(work)), image.shape)


def separate(g, z, hypothesis="bluer", *, var_g=None, var_z=None, mask=None, smooth=None,
             case=None):
    """Separate lens and quasar light in PSF-matched g and z cutouts.

    Parameters
    ----------
    g, z : ndarray, (ny, nx)
        PSF-matched, sky-subtracted cutouts in the blue and the red band.
    hypothesis : {"bluer", "redder"}
        Quasar bluer than the lens (cases 1/2) or redder (cases 3/4).
    var_g, var_z : ndarray, optional
        Pixel variances, propagated to ``Q`` and ``L``.
    mask : ndarray of bool, optional
        Pixels to ignore when locating the brightest pixels.
    smooth : ndarray, optional
        A kernel (e.g. the matched PSF) to smooth with before locating the brightest
        pixels and reading the scale factors there; ``None`` (the paper) uses raw pixels.
    case : int, optional
        Force a case of the hypothesis (1 or 2 for "bluer", 3 or 4 for "redder") instead
        of the one the sign of ``D1`` at its extreme picks.

    Returns
    -------
    Separation

    Raises
    ------
    ValueError
        For an unknown hypothesis, mismatched shapes, or when a scale factor is undefined
        (the z or D1 extreme is zero: a blank cutout).
    """
    if hypothesis not in HYPOTHESES:
        msg = f"hypothesis must be one of {HYPOTHESES}, got {hypothesis!r}"
        raise ValueError(msg)
    g = np.asarray(g, dtype=float)
    z = np.asarray(z, dtype=float)
    if g.shape != z.shape or g.ndim != 2:
        msg = f"g and z must be 2-D images of the same shape, got {g.shape} and {z.shape}"
        raise ValueError(msg)
    gs, zs = (g, z) if smooth is None else (fftconvolve(g, smooth, mode="same"),
                                           fftconvolve(z, smooth, mode="same"))
    iz, jz = _argmax(zs, mask)
    if not zs[iz, jz] > 0:
        msg = "the brightest z pixel is not positive: nothing to separate"
        raise ValueError(msg)
    alpha = gs[iz, jz] / zs[iz, jz]
    d1 = g - alpha * z
    d1s = d1 if smooth is None else gs - alpha * zs
    i1, j1 = _argmax(np.abs(d1s), mask)
    d1_peak = d1s[i1, j1]
    work = d1s[~mask] if mask is not None else d1s
    hi, lo = float(np.max(work)), float(-np.min(work))
    ambiguity = min(hi, lo) / max(hi, lo) if max(hi, lo) > 0 else 0.0
    if d1_peak == 0:
        msg = "D1 = g - alpha z vanishes everywhere: the bands have the same colour"
        raise ValueError(msg)
    beta = zs[i1, j1] / d1_peak
    d2 = z - beta * d1
    positive = d1_peak > 0
    if case is not None:
        allowed = (1, 2) if hypothesis == "bluer" else (3, 4)
        if case not in allowed:
            msg = f"case {case!r} does not belong to hypothesis {hypothesis!r} ({allowed})"
            raise ValueError(msg)
        positive = case in (1, 4)
    if hypothesis == "bluer":
        case, q, lens = (1, d1, d2) if positive else (2, d2, -d1)
    else:
        case, q, lens = (4, d2, d1) if positive else (3, -d1, d2)
    var_q = var_l = None
    if var_g is not None and var_z is not None:
        var_d1 = var_g + alpha**2 * var_z
        var_d2 = (1 + alpha * beta) ** 2 * var_z + beta**2 * var_g
        var_q, var_l = (var_d1, var_d2) if case in (1, 3) else (var_d2, var_d1)
    return Separation(q, lens, var_q, var_l, case, float(alpha), float(beta), (int(iz), int(jz)),
                      (int(i1), int(j1)), max(ambiguity, 0.0))
