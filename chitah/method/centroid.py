"""The lens-light centroid: first moments of ``L`` in an aperture (Section 2.2)."""

from __future__ import annotations

import numpy as np

__all__ = ["lens_centroid"]


def lens_centroid(image, radius, *, start=None, mask=None, max_iter=10, tol=1e-3):
    """First moments of the positive part of ``image`` in a recentred circular aperture.

    Parameters
    ----------
    image : ndarray, (ny, nx)
        The lens-light image ``L``.
    radius : float
        Aperture radius (pixels).
    start : (float, float), optional
        Starting ``(x, y)`` (pixels: column, row); default the brightest pixel.
    mask : ndarray of bool, optional
        Pixels to ignore.
    max_iter : int
        Recentring iterations.
    tol : float
        Stop when the centre moves less than this (pixels).

    Returns
    -------
    x, y : float
        The centroid (fractional pixels).
    flux : float
        Sum of the positive ``L`` in the final aperture.

    Raises
    ------
    ValueError
        When the aperture holds no positive flux.
    """
    image = np.asarray(image, dtype=float)
    ok = np.isfinite(image) if mask is None else np.isfinite(image) & ~mask
    w_all = np.where(ok, np.clip(image, 0.0, None), 0.0)
    if start is None:
        iy, ix = np.unravel_index(int(np.argmax(w_all)), image.shape)
        x, y = float(ix), float(iy)
    else:
        x, y = (float(v) for v in start)
    yy, xx = np.indices(image.shape)
    flux = 0.0
    for _ in range(max_iter):
        w = np.where((xx - x) ** 2 + (yy - y) ** 2 <= radius**2, w_all, 0.0)
        flux = float(w.sum())
        if not flux > 0:
            msg = "lens_centroid: no positive lens light in the aperture"
            raise ValueError(msg)
        xn, yn = float(np.sum(w * xx) / flux), float(np.sum(w * yy) / flux)
        moved = np.hypot(xn - x, yn - y)
        x, y = xn, yn
        if moved < tol:
            break
    return x, y, flux
