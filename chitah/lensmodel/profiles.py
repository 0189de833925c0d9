"""Analytic lens profiles: SIE (Eq. 6 of Chan et al. 2015), SIS and external shear.

All angles on the sky are in arcsec, in a Cartesian frame with x to the right and y up.
Position angles ``phi`` are in radians, measured counter-clockwise from +x to the
major axis of the surface density.

Conventions
-----------
The SIE surface density is Eq. (6) of the paper, in the frame rotated by ``phi``::

    kappa(x', y') = theta_e / (2 sqrt(x'^2 + y'^2 / q^2)),   0 < q <= 1.

``theta_e`` is the semi-major axis of the iso-density ellipse inside which the mean
convergence is one.  The circularised (equal-area) Einstein radius is
``sqrt(q) * theta_e``, and that is exactly lenstronomy's ``theta_E`` for its ``SIE`` /
``EPL(gamma=2)`` profiles (lenstronomy writes ``kappa = theta_E / 2 / sqrt(q x^2 + y^2/q)``),
with lenstronomy's ``e1, e2 = (1 - q)/(1 + q) * (cos 2 phi, sin 2 phi)``.

The deflection is the closed form of Kormann, Schneider & Bartelmann (1994) / Keeton
(2001) with ``b = q * theta_e`` and ``q' = sqrt(1 - q^2)``::

    alpha_x' = b / q' * arctan (q' x' / psi),   alpha_y' = b / q' * arctanh(q' y' / psi),
    psi = sqrt(q^2 x'^2 + y'^2).

Its Hessian is ``2 kappa t t^T`` with ``t`` the unit tangential vector, so the
magnification of an SIE alone is ``1 / (1 - 2 kappa)``; the critical curve is the
ellipse ``psi = b``.
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "shear_deflection",
    "shear_hessian",
    "sie_deflection",
    "sie_hessian",
    "sie_kappa",
    "sie_potential",
    "sis_deflection",
    "sis_hessian",
]

#: Below this value of ``q' = sqrt(1 - q^2)`` the series forms are used.
_QPRIME_MIN = 1e-8
#: Radii below this (arcsec) are treated as this, to keep the singular centre finite.
R_MIN = 1e-12


def _rotate_in(dx, dy, phi):
    c, s = np.cos(phi), np.sin(phi)
    return c * dx + s * dy, -s * dx + c * dy


def _rotate_out(ax, ay, phi):
    c, s = np.cos(phi), np.sin(phi)
    return c * ax - s * ay, s * ax + c * ay


def _arctan_ratio(t):
    """``arctan(t) / t``, exact limit 1 at t = 0."""
    t = np.asarray(t, dtype=float)
    small = np.abs(t) < 1e-4
    ts = np.where(small, 1.0, t)
    return np.where(small, 1.0 - t * t / 3.0, np.arctan(ts) / ts)


def _arctanh_ratio(t):
    """``arctanh(t) / t``, exact limit 1 at t = 0."""
    t = np.asarray(t, dtype=float)
    small = np.abs(t) < 1e-4
    ts = np.where(small, 0.5, t)
    return np.where(small, 1.0 + t * t / 3.0, np.arctanh(ts) / ts)


def _cubic_remainder(t, fn, sign):
    """``(fn(t) - t) / t^3`` for fn = arctan (sign -1) or arctanh (sign +1), stable near 0."""
    t = np.asarray(t, dtype=float)
    small = np.abs(t) < 0.05
    if not small.any():
        return (fn(t) - t) / t**3
    ts = np.where(small, 0.5, t)
    out = (fn(ts) - ts) / ts**3
    t2 = t[small] ** 2
    out[small] = sign / 3 + t2 / 5 + sign * t2**2 / 7 + t2**3 / 9
    return out


def arctan_cubic(t):
    """``(arctan(t) - t) / t^3``, stable near 0 (limit -1/3)."""
    return _cubic_remainder(t, np.arctan, -1.0)


def arctanh_cubic(t):
    """``(arctanh(t) - t) / t^3``, stable near 0 (limit 1/3)."""
    return _cubic_remainder(t, np.arctanh, 1.0)


def sie_local(xl, yl, theta_e, q):
    """SIE deflection and convergence in the frame of the major axis.

    Parameters
    ----------
    xl, yl : array_like
        Coordinates relative to the lens centre along the major and minor axes (arcsec).
    theta_e : array_like
        Einstein radius of Eq. (6) (arcsec).
    q : array_like
        Axis ratio, ``0 < q <= 1``.

    Returns
    -------
    ax, ay : ndarray
        Deflection along the major and minor axes (arcsec).
    kappa : ndarray
        Convergence.
    psi : ndarray
        ``sqrt(q^2 xl^2 + yl^2)`` (arcsec), floored at a tiny radius.
    """
    qp = np.sqrt(np.maximum(1.0 - q * q, 0.0))
    qp = np.maximum(qp, _QPRIME_MIN)
    psi = np.maximum(np.sqrt(q * q * xl * xl + yl * yl), R_MIN)
    b = q * theta_e
    fx = qp * xl / psi
    fy = qp * yl / psi
    ax = b * (xl / psi) * _arctan_ratio(fx)
    ay = b * (yl / psi) * _arctanh_ratio(fy)
    return ax, ay, 0.5 * b / psi, psi


def sie_kappa(x, y, theta_e, q, phi, center_x=0.0, center_y=0.0):
    """Convergence of the SIE of Eq. (6) at image-plane positions ``x, y`` (arcsec)."""
    xl, yl = _rotate_in(np.asarray(x) - center_x, np.asarray(y) - center_y, phi)
    psi = np.maximum(np.sqrt(q * q * xl * xl + yl * yl), R_MIN)
    return 0.5 * q * theta_e / psi


def sie_deflection(x, y, theta_e, q, phi, center_x=0.0, center_y=0.0):
    """Deflection angle of the SIE of Eq. (6).

    Parameters
    ----------
    x, y : array_like
        Image-plane positions (arcsec).
    theta_e : float or array_like
        Einstein radius of Eq. (6) (arcsec); ``sqrt(q) * theta_e`` is lenstronomy's ``theta_E``.
    q : float or array_like
        Axis ratio of the surface density, ``0 < q <= 1``.
    phi : float or array_like
        Position angle of the major axis (radians, counter-clockwise from +x).
    center_x, center_y : float or array_like
        Lens centre (arcsec).

    Returns
    -------
    alpha_x, alpha_y : ndarray
        Deflection (arcsec).
    """
    xl, yl = _rotate_in(np.asarray(x) - center_x, np.asarray(y) - center_y, phi)
    ax, ay, _, _ = sie_local(xl, yl, theta_e, q)
    return _rotate_out(ax, ay, phi)


def sie_hessian(x, y, theta_e, q, phi, center_x=0.0, center_y=0.0):
    """Hessian of the SIE lensing potential, ``(psi_xx, psi_yy, psi_xy)``.

    Analytic: ``2 kappa t t^T`` with ``t = (-(y - yc), x - xc) / r`` the tangential unit
    vector (no finite differences).  Same parameters as :func:`sie_deflection`.
    """
    dx = np.asarray(x, dtype=float) - center_x
    dy = np.asarray(y, dtype=float) - center_y
    kappa = sie_kappa(x, y, theta_e, q, phi, center_x, center_y)
    r2 = np.maximum(dx * dx + dy * dy, R_MIN**2)
    f = 2.0 * kappa / r2
    return f * dy * dy, f * dx * dx, -f * dx * dy


def sie_potential(x, y, theta_e, q, phi, center_x=0.0, center_y=0.0):
    """Lensing potential of the SIE (arcsec^2): ``psi = x . alpha`` (isothermal, degree 1)."""
    dx = np.asarray(x, dtype=float) - center_x
    dy = np.asarray(y, dtype=float) - center_y
    ax, ay = sie_deflection(x, y, theta_e, q, phi, center_x, center_y)
    return dx * ax + dy * ay


def sis_deflection(x, y, theta_e, center_x=0.0, center_y=0.0):
    """Deflection of the singular isothermal sphere, ``theta_e * r_hat`` (arcsec)."""
    dx = np.asarray(x, dtype=float) - center_x
    dy = np.asarray(y, dtype=float) - center_y
    r = np.maximum(np.hypot(dx, dy), R_MIN)
    return theta_e * dx / r, theta_e * dy / r


def sis_hessian(x, y, theta_e, center_x=0.0, center_y=0.0):
    """Hessian ``(psi_xx, psi_yy, psi_xy)`` of the SIS: ``theta_e / r^3 (y^2, x^2, -x y)``."""
    dx = np.asarray(x, dtype=float) - center_x
    dy = np.asarray(y, dtype=float) - center_y
    r = np.maximum(np.hypot(dx, dy), R_MIN)
    f = theta_e / r**3
    return f * dy * dy, f * dx * dx, -f * dx * dy


def shear_deflection(x, y, gamma1, gamma2, center_x=0.0, center_y=0.0):
    """Deflection of an external shear ``psi = g1/2 (x^2 - y^2) + g2 x y`` (arcsec)."""
    dx = np.asarray(x, dtype=float) - center_x
    dy = np.asarray(y, dtype=float) - center_y
    return gamma1 * dx + gamma2 * dy, gamma2 * dx - gamma1 * dy


def shear_hessian(x, y, gamma1, gamma2):
    """Hessian ``(psi_xx, psi_yy, psi_xy) = (g1, -g1, g2)`` of an external shear."""
    ones = np.ones_like(np.asarray(x, dtype=float))
    return gamma1 * ones, -gamma1 * ones, gamma2 * ones
