"""The colour separation's two scale factors fitted, not read off one pixel each.

The paper reads ``alpha`` (Eq. 3) at the brightest z pixel and ``beta`` (Eq. 4) at the
extreme of ``D1``.  For a lens brighter in z than its quasar (cases 1 and 3) the first
should be the lens's own colour ratio ``c_L = g_L / z_L`` and the second
``1 / (c_Q - c_L)``; but at ground-based seeing the quasar's images add their light to
the lens's brightest pixel and the lens adds its light to the images' brightest pixel.
With a quasar bluer than the lens, ``alpha`` comes out too large, so ``D1 = g - alpha z``
keeps a negative copy of the lens under the images and the fitted images move outwards
(COSMOS 5921+0638 at 0.8" seeing: 0.05-0.2" out, ``theta_e`` 0.88" for 0.71"); ``beta``
comes out too large, so ``L`` loses a copy of the images and the lens centroid moves away
from them.

For PSF-matched bands both factors follow from the images themselves once the point
sources are known (:func:`fitted_separation`):

* ``g = c_L z + (c_Q - c_L) Q_z`` exactly, and ``(c_Q - c_L) Q_z`` is point sources: a
  linear fit of ``g`` to ``z`` and PSFs at the fitted images gives ``c_L``;
* ``z = L + k D1`` with ``k = 1 / (c_Q - c_L)`` and ``D1`` the point sources: a linear
  fit of ``z`` to ``k`` times the fitted point-source model plus a smooth galaxy (rings
  about the centroid, each with its own level and dipole and quadrupole terms: any
  profile, a little off-centre and elliptical) gives ``k``.

Both fits are made within the images' radius plus one FWHM of the lens centroid, the
first jointly with the sources' positions.  Cases 2 and 4 (the quasar brighter in z)
keep the paper's factors.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from .pointsources import fit_point_sources, psf_basis

__all__ = ["fitted_separation"]


def _solve(columns, data, weights):
    """Weighted linear least squares; None when the normal matrix is singular."""
    a = columns * weights
    normal = a @ columns.T
    try:
        return np.linalg.solve(normal, a @ data)
    except np.linalg.LinAlgError:
        return None


def _rings(xx, yy, centre, width):
    """Columns of a smooth galaxy about ``centre``: per ring of ``width`` pixels, its
    indicator and the indicator times cos phi, sin phi, cos 2phi and sin 2phi (any
    radial profile, off-centred by a little and elliptically distorted; a point source,
    which is not, stays outside it)."""
    dx, dy = xx - centre[0], yy - centre[1]
    r = np.hypot(dx, dy)
    phi = np.arctan2(dy, dx)
    ring = np.floor(r / width).astype(int)
    cols = []
    for j in range(int(ring.max()) + 1):
        ind = (ring == j).astype(float)
        cols += [ind, ind * np.cos(phi), ind * np.sin(phi), ind * np.cos(2 * phi),
                 ind * np.sin(2 * phi)] if j else [ind]
    return np.vstack(cols)


def fitted_separation(g, z, sep, sources, psf, centre, fwhm, *, var_g=None, var_z=None,
                      mask=None):
    """The separation ``sep`` of a case 1 or 3 object with its factors fitted.

    Parameters
    ----------
    g, z : ndarray, (ny, nx)
        The PSF-matched cutouts the separation was made from.
    sep : chitah.method.separation.Separation
        The paper's separation.
    sources : chitah.method.pointsources.PointSources
        Point sources fitted to ``sep.q`` (pixels).
    psf : chitah.method.pointsources.ShiftedPSF
        The matched PSF.
    centre : (float, float)
        The lens-light centroid (pixels: x, y).
    fwhm : float
        The matched PSF's FWHM (pixels).
    var_g, var_z : ndarray, optional
        Pixel variances (propagated to the new ``q`` and ``l``).
    mask : ndarray of bool, optional
        Pixels to ignore.

    Returns
    -------
    (Separation, PointSources) or None
        The separation with the fitted ``alpha`` (``c_L``) and ``beta`` (``k``), and the
        point sources of the joint fit (a start for the fit to its ``q``); None for cases
        2 and 4, without sources of positive flux, or where a fit is singular or gives a
        factor of the wrong sign (the paper's separation then stands).
    """
    if sep.case not in (1, 3):
        return None
    if not np.any(np.abs(sources.flux) > 0):
        return None
    good = np.isfinite(g) & np.isfinite(z) if mask is None else \
        np.isfinite(g) & np.isfinite(z) & ~mask
    g0, z0 = np.where(good, g, 0.0), np.where(good, z, 0.0)
    yy, xx = np.indices(g.shape, dtype=float)
    r = np.hypot(xx - centre[0], yy - centre[1])
    rad = float(np.max(np.hypot(sources.x - centre[0], sources.y - centre[1]))) + fwhm
    disc = good & (r <= rad)
    n_disc = int(np.count_nonzero(disc))
    if n_disc < 4 * (sources.x.size + 2):
        return None
    wg = np.where(disc, 1.0 if var_g is None else 1.0 / np.where(var_g > 0, var_g, np.inf), 0.0)
    # g = c_L z + point sources: the sources' positions fitted with alpha and a constant
    tpl = np.stack([z0, np.ones_like(z0)])
    joint = fit_point_sources(np.where(disc, g0 - sep.alpha * z0, np.nan), psf,
                              sources.x.size, weights=wg, init=(sources.x, sources.y),
                              templates=tpl)
    basis = psf_basis(psf, joint.x, joint.y, g.shape, False)
    sol = _solve(np.vstack([z0[disc], np.ones(n_disc), basis[:, disc]]), g0[disc], wg[disc])
    if sol is None or not np.all(np.isfinite(sol)) or not sol[0] > 0:
        return None
    alpha, amp = float(sol[0]), sol[2:]
    # z = L + k D1, the point sources of D1 against a smooth galaxy about the centre
    model = np.tensordot(amp, basis, axes=1)
    use = disc
    cols = np.vstack([model[use], _rings(xx[use], yy[use], centre, 1.0)])
    wz = 1.0 if var_z is None else 1.0 / np.where(var_z > 0, var_z, np.inf)[use]
    sol = _solve(cols, z[use], wz * np.ones(int(np.count_nonzero(use))))
    if sol is None or not np.isfinite(sol[0]):
        return None
    k = float(sol[0])
    # case 1: D1 = (c_Q - c_L) Q_z > 0, k > 0; case 3: D1 < 0 at the images, k < 0 with
    # c_Q < c_L; either way k * D1 is the quasar's z light, positive
    if not k * float(np.sum(amp)) > 0:
        return None
    d1 = g - alpha * z
    lens = z - k * d1
    q = d1 if sep.case == 1 else -d1
    var_q = var_l = None
    if var_g is not None and var_z is not None:
        var_q = var_g + alpha**2 * var_z
        var_l = (1 + alpha * k) ** 2 * var_z + k**2 * var_g
    out = replace(sep, q=q, l=lens, var_q=var_q, var_l=var_l, alpha=alpha, beta=k)
    return out, joint
