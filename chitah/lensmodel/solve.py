"""Images of a point source behind an SIE + external shear (the lens equation, solved).

Used to make mock lenses and to test the fitters.  Newton-Raphson with the analytic
Jacobian ``A = I - H`` is started from a dense polar grid around the lens and the
converged, distinct roots are kept.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .profiles import R_MIN, _rotate_in, _rotate_out, sie_local

__all__ = ["Images", "lens_map", "solve_lens_equation", "solve_lens_equations"]

#: A Newton start whose step is below this (times the lens scale) has converged: further
#: steps move it by rounding only, so it is not iterated again.
STILL = 1e-13


@dataclass(frozen=True)
class Images:
    """Images of one source: positions (arcsec) and signed magnifications."""

    x: np.ndarray
    y: np.ndarray
    magnification: np.ndarray

    def __len__(self):
        return self.x.size


def lens_map(x, y, theta_e, q, phi, center=(0.0, 0.0), gamma1=0.0, gamma2=0.0):
    """Source positions and the Jacobian of the lens mapping at image positions.

    Parameters
    ----------
    x, y : array_like
        Image-plane positions (arcsec).
    theta_e, q, phi : float
        SIE of Eq. (6): Einstein radius (arcsec), axis ratio, position angle (radians).
    center : (float, float)
        Lens centre (arcsec); the shear is centred there too.
    gamma1, gamma2 : float
        External shear.

    Returns
    -------
    bx, by : ndarray
        Source positions (arcsec).
    a11, a22, a12 : ndarray
        Jacobian ``A = d beta / d theta``.
    """
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    cx, cy = center
    # sie_deflection, shear_deflection and sie_hessian, the parts they share computed once
    # (the same operations: the same values, bit for bit)
    dx, dy = x - cx, y - cy
    ax, ay, _, psi = sie_local(*_rotate_in(dx, dy, phi), theta_e, q)
    ax, ay = _rotate_out(ax, ay, phi)
    sx, sy = gamma1 * dx + gamma2 * dy, gamma2 * dx - gamma1 * dy
    kappa = 0.5 * q * theta_e / psi
    f = 2.0 * kappa / np.maximum(dx * dx + dy * dy, R_MIN**2)
    hxx, hyy, hxy = f * dy * dy, f * dx * dx, -f * dx * dy
    return x - ax - sx, y - ay - sy, 1.0 - hxx - gamma1, 1.0 - hyy + gamma1, -hxy - gamma2


def solve_lens_equation(source_x, source_y, theta_e, q, phi, center=(0.0, 0.0), gamma1=0.0,
                        gamma2=0.0, *, n_radii=16, n_angles=48, n_iter=40, tol=1e-11):
    """All images of a point source behind an SIE (+ shear).

    Parameters
    ----------
    source_x, source_y : float
        Source position (arcsec).
    theta_e, q, phi, center, gamma1, gamma2
        Lens, as in :func:`lens_map`.
    n_radii, n_angles : int
        Size of the polar grid of Newton starts.
    n_iter : int
        Newton iterations.
    tol : float
        Convergence tolerance on the source-plane position (arcsec).

    Returns
    -------
    Images
        Sorted by decreasing |magnification|.  The singular SIE centre is never returned.
    """
    cx, cy = center
    scale = max(theta_e, np.hypot(source_x - cx, source_y - cy))
    r = scale * np.geomspace(0.05, 3.0 / max(q, 0.1), n_radii)
    t = np.linspace(0.0, 2 * np.pi, n_angles, endpoint=False)
    rr, tt = np.meshgrid(r, t)
    x = cx + (rr * np.cos(tt)).ravel()
    y = cy + (rr * np.sin(tt)).ravel()
    max_step = 0.3 * scale
    active = np.arange(x.size)  # starts still moving: a converged one is left alone
    for _ in range(n_iter):
        xa, ya = x[active], y[active]
        step = _newton_step(x, y, active, xa, ya, source_x, source_y, max_step,
                            lens_map(xa, ya, theta_e, q, phi, center, gamma1, gamma2))
        active = active[step > STILL * scale]
        if active.size == 0:
            break
    bx, by, a11, a22, a12 = lens_map(x, y, theta_e, q, phi, center, gamma1, gamma2)
    ok = (np.hypot(bx - source_x, by - source_y) < tol * max(1.0, scale)) \
        & (np.hypot(x - cx, y - cy) > 1e-4 * theta_e)
    return _distinct(x[ok], y[ok], 1.0 / (a11 * a22 - a12 * a12)[ok], scale)


def _newton_step(x, y, active, xa, ya, source_x, source_y, max_step, mapped):
    """One Newton step of the starts ``active`` (at ``xa, ya``; ``mapped``: their
    :func:`lens_map`), at most ``max_step`` long, written into ``x, y``; returns the full
    steps' lengths."""
    bx, by, a11, a22, a12 = mapped
    fx, fy = bx - source_x, by - source_y
    det = a11 * a22 - a12 * a12
    det = np.where(np.abs(det) < 1e-14, 1e-14, det)
    dx = -(a22 * fx - a12 * fy) / det
    dy = -(-a12 * fx + a11 * fy) / det
    step = np.hypot(dx, dy)
    f = np.minimum(1.0, max_step / np.maximum(step, 1e-300))
    x[active], y[active] = xa + f * dx, ya + f * dy
    return step


def _distinct(x, y, mu, scale):
    """The distinct roots: many starts converge to each; snapped to a grid of 1e-6
    ``scale``, then neighbours within 10 cells merged (the most magnified kept)."""
    cell = 1e-6 * scale
    _, first = np.unique(np.round(np.column_stack([x, y]) / cell), axis=0, return_index=True)
    keep = []
    for i in first[np.argsort(-np.abs(mu[first]), kind="stable")]:
        if all(np.hypot(x[i] - x[j], y[i] - y[j]) > 10 * cell for j in keep):
            keep.append(i)
    keep = np.array(keep, dtype=int)
    return Images(x[keep], y[keep], mu[keep])


def _lens_map_rows(x, y, theta_e, q, c, s, cx, cy, gamma1, gamma2):
    """:func:`lens_map` with every lens parameter an array like ``x`` and the rotation
    given as ``c, s = cos(phi), sin(phi)``: the same operations element by element."""
    dx, dy = x - cx, y - cy
    ax, ay, _, psi = sie_local(c * dx + s * dy, -s * dx + c * dy, theta_e, q)
    ax, ay = c * ax - s * ay, s * ax + c * ay
    sx, sy = gamma1 * dx + gamma2 * dy, gamma2 * dx - gamma1 * dy
    kappa = 0.5 * q * theta_e / psi
    f = 2.0 * kappa / np.maximum(dx * dx + dy * dy, R_MIN**2)
    hxx, hyy, hxy = f * dy * dy, f * dx * dx, -f * dx * dy
    return x - ax - sx, y - ay - sy, 1.0 - hxx - gamma1, 1.0 - hyy + gamma1, -hxy - gamma2


def solve_lens_equations(source_x, source_y, theta_e, q, phi, center_x, center_y, gamma1=None,
                         gamma2=None, *, n_radii=16, n_angles=48, n_iter=40, tol=1e-11):
    """:func:`solve_lens_equation` for many lenses and sources at once (arrays of length
    m; the shear 0 when None): the Newton starts of all of them are stepped together, each
    by the same operations as there, so that every one of the m results is that of
    :func:`solve_lens_equation` bit for bit (the loop's overhead is paid once)."""
    rows = [np.atleast_1d(np.asarray(v, dtype=float)) for v in
            (source_x, source_y, theta_e, q, phi, center_x, center_y)]
    m = rows[0].size
    zero = np.zeros(m)
    g1 = zero if gamma1 is None else np.atleast_1d(np.asarray(gamma1, dtype=float))
    g2 = zero if gamma2 is None else np.atleast_1d(np.asarray(gamma2, dtype=float))
    sxs, sys_, tes, qs, phis, cxs, cys = rows
    if m == 0:
        return []
    t = np.linspace(0.0, 2 * np.pi, n_angles, endpoint=False)
    xs, ys, scales = [], [], []
    cos_t = sin_t = None
    for k in range(m):
        # the starts of solve_lens_equation, with its scalars (the same values)
        cx, cy = cxs[k], cys[k]
        scale = max(tes[k], np.hypot(sxs[k] - cx, sys_[k] - cy))
        r = scale * np.geomspace(0.05, 3.0 / max(qs[k], 0.1), n_radii)
        rr, tt = np.meshgrid(r, t)
        if cos_t is None:
            cos_t, sin_t = np.cos(tt), np.sin(tt)
        xs.append(cx + (rr * cos_t).ravel())
        ys.append(cy + (rr * sin_t).ravel())
        scales.append(scale)
    per = n_radii * n_angles
    x, y = np.concatenate(xs), np.concatenate(ys)
    scale = np.array(scales)
    cos_phi = np.array([np.cos(v) for v in phis])
    sin_phi = np.array([np.sin(v) for v in phis])
    # per start: the source, the lens, the step limit and the convergence threshold of its
    # solve (each the scalar solve_lens_equation computes, repeated)
    par = [np.repeat(v, per) for v in (sxs, sys_, tes, qs, cos_phi, sin_phi, cxs, cys, g1, g2,
                                       np.array([0.3 * v for v in scales]),
                                       np.array([STILL * v for v in scales]))]
    full = par
    active = np.arange(x.size)
    for _ in range(n_iter):
        sx, sy, te, qq, c, s, cx, cy, ga, gb, max_step, still = par
        xa, ya = x[active], y[active]
        step = _newton_step(x, y, active, xa, ya, sx, sy, max_step,
                            _lens_map_rows(xa, ya, te, qq, c, s, cx, cy, ga, gb))
        moving = step > still
        if not moving.all():
            active = active[moving]
            par = [v[moving] for v in par]
        if active.size == 0:
            break
    sx, sy, te, qq, c, s, cx, cy, ga, gb, _, _ = full
    bx, by, a11, a22, a12 = _lens_map_rows(x, y, te, qq, c, s, cx, cy, ga, gb)
    tol_row = np.repeat([tol * max(1.0, v) for v in scales], per)
    centre_row = np.repeat([1e-4 * v for v in tes], per)
    ok = (np.hypot(bx - sx, by - sy) < tol_row) & (np.hypot(x - cx, y - cy) > centre_row)
    det = a11 * a22 - a12 * a12
    out = []
    for k in range(m):
        seg = slice(k * per, (k + 1) * per)
        okk = ok[seg]
        out.append(_distinct(x[seg][okk], y[seg][okk], 1.0 / det[seg][okk], scale[k]))
    return out
