"""Critical curves and caustics of the SIE (+ external shear), analytically.

Along a ray from the lens centre at angle phi the SIE convergence is
``kappa(r, phi) = k(phi) / r`` and its Hessian ``2 kappa t t^T``, so with a constant
shear matrix ``G`` the Jacobian is ``A = (I - G) - (2 k(phi) / r) t t^T`` and ``det A = 0``
at the single radius

    r_crit(phi) = 2 k(phi) t^T adj(I - G) t / det(I - G).

The caustic is the critical curve mapped by the lens equation; the cut (the image of the
singular centre, a pseudo-caustic of the singular SIE) is ``-alpha`` of the unit
directions (alpha of an isothermal profile does not depend on r along a ray).
"""

from __future__ import annotations

import numpy as np

from .profiles import shear_deflection, sie_deflection, sie_kappa
from .solve import lens_map

__all__ = ["caustics", "critical_curve"]


def critical_curve(theta_e, q, phi, center=(0.0, 0.0), gamma1=0.0, gamma2=0.0, n=721):
    """The tangential critical curve, ``(x, y)`` arrays (arcsec), closed (first = last).

    Parameters as in :func:`chitah.lensmodel.solve.lens_map` (``phi`` in radians).
    """
    t = np.linspace(0.0, 2 * np.pi, n)
    ux, uy = np.cos(t), np.sin(t)
    k = sie_kappa(ux, uy, theta_e, q, phi)  # kappa at r = 1: k(phi)
    m11, m22, m12 = 1 - gamma1, 1 + gamma1, -gamma2
    det = m11 * m22 - m12 * m12
    tx, ty = -uy, ux  # tangential unit vector
    tadj = tx * tx * m22 + ty * ty * m11 - 2 * tx * ty * m12
    r = 2 * k * tadj / det
    x, y = center[0] + r * ux, center[1] + r * uy
    x[-1], y[-1] = x[0], y[0]  # exactly closed
    return x, y


def caustics(theta_e, q, phi, center=(0.0, 0.0), gamma1=0.0, gamma2=0.0, n=721):
    """The caustic and the cut in the source plane.

    Returns
    -------
    caustic : (ndarray, ndarray)
        Image of the critical curve.
    cut : (ndarray, ndarray)
        Image of the lens centre (the radial pseudo-caustic of the singular SIE).
    """
    cx, cy = critical_curve(theta_e, q, phi, center, gamma1, gamma2, n)
    bx, by, *_ = lens_map(cx, cy, theta_e, q, phi, center, gamma1, gamma2)
    t = np.linspace(0.0, 2 * np.pi, n)
    eps = 1e-6 * theta_e
    ux, uy = center[0] + eps * np.cos(t), center[1] + eps * np.sin(t)
    ax, ay = sie_deflection(ux, uy, theta_e, q, phi, *center)
    sx, sy = shear_deflection(ux, uy, gamma1, gamma2, *center)
    return (bx, by), (ux - ax - sx, uy - ay - sy)
