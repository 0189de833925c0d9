"""Lens models evaluated for many parameter sets at once, with analytic parameter Jacobians.

The fitters run every start of a multi-start search, for many configurations,
simultaneously: parameters come as an array ``p`` of shape ``(S, n)`` and the images as
``x, y`` of shape ``(S, K)`` (row ``s`` holds the configuration that start ``s`` fits) or
``(K,)`` (one configuration for all rows).  For each
model this module returns the mapped source positions ``beta = theta - alpha``, the
Hessian of the potential and their derivatives with respect to every parameter, all in
closed form (see :mod:`chitah.lensmodel.profiles` for the conventions).

Parameter vectors
-----------------
``sis``        ``(theta_e, xc, yc)``
``sie``        ``(theta_e, e1, e2, xc, yc)``
``sie_shear``  ``(theta_e, e1, e2, xc, yc, gamma1, gamma2)``

with ``e1, e2 = (1 - q)/(1 + q) (cos 2 phi, sin 2 phi)`` (lenstronomy's definition).
Hessians are stored as triples ``(H11, H22, H12)`` on the last-but-one axis.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .profiles import R_MIN, arctan_cubic, arctanh_cubic

__all__ = ["MODELS", "ModelSpec", "ellipticity_to_q_phi", "q_phi_to_ellipticity"]

#: Smallest ellipticity modulus used by the SIE evaluation (smaller ones are raised to it);
#: below it the (q, phi) chain rule of the Jacobian loses precision.  q = 0.999998.
E_MIN = 1e-6


def ellipticity_to_q_phi(e1, e2):
    """Axis ratio and position angle (radians) from ellipticity components."""
    e = np.hypot(e1, e2)
    return (1.0 - e) / (1.0 + e), 0.5 * np.arctan2(e2, e1)


def q_phi_to_ellipticity(q, phi):
    """Ellipticity components ``(e1, e2)`` from axis ratio and position angle (radians)."""
    e = (1.0 - q) / (1.0 + q)
    return e * np.cos(2 * phi), e * np.sin(2 * phi)


@dataclass(frozen=True)
class Evaluation:
    """Lens mapping of K images for S parameter sets.

    Attributes
    ----------
    beta : ndarray, (S, K, 2)
        Source positions mapped from the images (arcsec).
    dbeta : ndarray, (S, K, 2, n)
        Derivatives of ``beta`` with respect to the parameters.
    det : ndarray, (S, K)
        ``det A = 1 / mu`` at the images.
    ddet : ndarray, (S, K, n)
        Its parameter derivatives.
    hess : ndarray, (S, K, 3) or None
        ``(psi_xx, psi_yy, psi_xy)`` at the images (when asked for).
    dhess : ndarray, (S, K, 3, n) or None
        Derivatives of the Hessian.
    """

    beta: np.ndarray
    dbeta: np.ndarray
    det: np.ndarray
    ddet: np.ndarray
    hess: np.ndarray | None = None
    dhess: np.ndarray | None = None


def _det_from_hess(hess, dhess):
    a11, a22, a12 = 1.0 - hess[..., 0], 1.0 - hess[..., 1], -hess[..., 2]
    det = a11 * a22 - a12 * a12
    ddet = -dhess[..., 0, :] * a22[..., None] - a11[..., None] * dhess[..., 1, :] \
        + 2.0 * a12[..., None] * dhess[..., 2, :]
    return det, ddet


def _tt(dx, dy):
    """``t t^T`` for the tangential unit vector, and ``1 / r^2``."""
    ir2 = 1.0 / np.maximum(dx * dx + dy * dy, R_MIN**2)
    return dy * dy * ir2, dx * dx * ir2, -dx * dy * ir2, ir2


def _dtt_dc(dx, dy, ir2):
    """d(t t^T)/d(center_j) = (t_j / r)(n t^T + t n^T), as (S, K, 3, 2)."""
    t1, t2 = -dy * ir2, dx * ir2  # t_j / r
    s11, s22, s12 = -2.0 * dx * dy * ir2, 2.0 * dx * dy * ir2, (dx * dx - dy * dy) * ir2
    return np.stack([np.stack([s11 * t1, s11 * t2], -1), np.stack([s22 * t1, s22 * t2], -1),
                     np.stack([s12 * t1, s12 * t2], -1)], -2)


def clamp_ellipticity(e1, e2):
    """(e1, e2, |e|) with |e| raised to :data:`E_MIN` (keeps the (q, phi) chain rule well
    conditioned); the SIE evaluations here and in :mod:`chitah.lensmodel.fused` share it."""
    e = np.hypot(e1, e2)
    tiny = e < E_MIN
    if tiny.any():
        e1 = np.where(tiny, np.where(e > 0, e1 * E_MIN / np.maximum(e, 1e-300), E_MIN), e1)
        e2 = np.where(tiny, np.where(e > 0, e2 * E_MIN / np.maximum(e, 1e-300), 0.0), e2)
        e = np.maximum(e, E_MIN)
    return e1, e2, e


def _sie_deflection(x, y, th, e1, e2, xc, yc):
    """The SIE's deflection and the quantities its derivatives reuse (rows: lenses)."""
    e1, e2, e = clamp_ellipticity(e1, e2)
    q = ((1.0 - e) / (1.0 + e))[:, None]
    phi = 0.5 * np.arctan2(e2, e1)
    cs, sn = np.cos(phi)[:, None], np.sin(phi)[:, None]
    dx = x - xc[:, None]
    dy = y - yc[:, None]
    xl, yl = cs * dx + sn * dy, cs * dy - sn * dx
    qp = np.maximum(np.sqrt(1.0 - q * q), 1e-8)
    psi = np.maximum(np.sqrt(q * q * xl * xl + yl * yl), R_MIN)
    ux, uy = xl / psi, yl / psi
    fx, fy = qp * ux, qp * uy
    b = q * th
    axl = (b / qp) * np.arctan(fx)
    ayl = (b / qp) * np.arctanh(fy)
    ax, ay = cs * axl - sn * ayl, sn * axl + cs * ayl
    kappa = 0.5 * b / psi
    h11, h22, h12, ir2 = _tt(dx, dy)
    k2 = 2.0 * kappa
    h11, h22, h12 = k2 * h11, k2 * h22, k2 * h12
    return (e1, e2, e, q, cs, sn, dx, dy, xl, yl, psi, ux, uy, fx, fy, ax, ay, kappa, k2,
            h11, h22, h12, ir2)


def _sie_parts(x, y, theta_e, e1, e2, xc, yc, need_hess):
    """SIE: alpha, det and derivatives wrt (theta_e, e1, e2, xc, yc); Hessian if asked."""
    th = theta_e[:, None]
    (e1, e2, e, q, cs, sn, dx, dy, xl, yl, psi, ux, uy, fx, fy, ax, ay, kappa, k2,
     h11, h22, h12, ir2) = _sie_deflection(x, y, th, e1, e2, xc, yc)

    daxl_dq = th * (ux + ux**3 * arctan_cubic(fx))
    dayl_dq = th * uy**3 * arctanh_cubic(fy)
    dax_dq, day_dq = cs * daxl_dq - sn * dayl_dq, sn * daxl_dq + cs * dayl_dq
    # rotating the lens is rotating the frame: d alpha / d phi = J alpha - 2 kappa r t
    dax_dphi, day_dphi = k2 * dy - ay, ax - k2 * dx
    kp = kappa / (psi * psi)
    dk_dq = kp * yl * yl / q
    dk_dphi = kp * xl * yl * (1.0 - q * q)
    kxl, kyl = -kp * q * q * xl, -kp * yl
    kx, ky = cs * kxl - sn * kyl, sn * kxl + cs * kyl

    # chain rule (q, phi) -> (e1, e2)
    ec = e[:, None]
    dq_de = -2.0 / (1.0 + ec) ** 2
    c1, c2 = e1[:, None] / ec, e2[:, None] / ec
    q1, q2 = dq_de * c1, dq_de * c2
    p1, p2 = -0.5 * c2 / ec, 0.5 * c1 / ec
    dk_e1, dk_e2 = q1 * dk_dq + p1 * dk_dphi, q2 * dk_dq + p2 * dk_dphi

    ith = 1.0 / th
    S, K = dx.shape
    dalpha = np.stack([ax * ith, q1 * dax_dq + p1 * dax_dphi, q2 * dax_dq + p2 * dax_dphi,
                       -h11, -h12, ay * ith, q1 * day_dq + p1 * day_dphi,
                       q2 * day_dq + p2 * day_dphi, -h12, -h22], -1).reshape(S, K, 2, 5)
    dk = np.stack([kappa * ith, dk_e1, dk_e2, -kx, -ky], -1)
    out = {"dx": dx, "dy": dy, "ax": ax, "ay": ay, "dalpha": dalpha, "kappa": kappa,
           "dk": dk}
    if need_hess:
        tt = np.stack([h11, h22, h12], -1) / k2[..., None]
        hess = k2[..., None] * tt
        dhess = 2.0 * dk[..., None, :] * tt[..., None]
        dhess[..., 3:] += k2[..., None, None] * _dtt_dc(dx, dy, ir2)
        out["hess"], out["dhess"] = hess, dhess
    return out


def _sie_map(x, y, theta_e, e1, e2, xc, yc):
    """The deflection and Hessian of :func:`_sie_parts` alone (its operations for them:
    the same values, bit for bit), without the parameter derivatives."""
    (_, _, _, _, _, _, dx, dy, _, _, _, _, _, _, _, ax, ay, _, k2,
     h11, h22, h12, _) = _sie_deflection(x, y, theta_e[:, None], e1, e2, xc, yc)
    hess = k2[..., None] * (np.stack([h11, h22, h12], -1) / k2[..., None])
    return dx, dy, ax, ay, hess


def _map_sie(p, x, y):
    _, _, ax, ay, hess = _sie_map(x, y, *p.T)
    return np.stack([x - ax, y - ay], -1), hess


def _map_sie_shear(p, x, y):
    dx, dy, ax, ay, hess = _sie_map(x, y, *p[:, :5].T)
    g1, g2 = p[:, 5][:, None], p[:, 6][:, None]
    beta = np.stack([x - ax - g1 * dx - g2 * dy, y - ay - g2 * dx + g1 * dy], -1)
    return beta, hess + np.stack(np.broadcast_arrays(g1, -g1, g2), axis=-1)


def _map_sis(p, x, y):
    ev = _eval_sis(p, x, y, True)
    return ev.beta, ev.hess


def _eval_sie(p, x, y, need_hess=False):
    d = _sie_parts(x, y, *p.T, need_hess)
    beta = np.stack([x - d["ax"], y - d["ay"]], -1)
    det = 1.0 - 2.0 * d["kappa"]
    return Evaluation(beta, -d["dalpha"], det, -2.0 * d["dk"], d.get("hess"), d.get("dhess"))


def _eval_sis(p, x, y, need_hess=False):
    th = p[:, 0][:, None]
    dx = x - p[:, 1][:, None]
    dy = y - p[:, 2][:, None]
    h11, h22, h12, ir2 = _tt(dx, dy)
    ir = np.sqrt(ir2)
    n1, n2 = dx * ir, dy * ir
    f = th * ir  # 2 kappa
    h11, h22, h12 = f * h11, f * h22, f * h12
    # beta = theta - theta_e n ; d beta / d center = H
    dbeta = np.stack([np.stack([-n1, h11, h12], -1), np.stack([-n2, h12, h22], -1)], -2)
    beta = np.stack([x - th * n1, y - th * n2], -1)
    det = 1.0 - f
    ddet = np.stack([-ir, -f * ir * n1, -f * ir * n2], -1)
    hess = dhess = None
    if need_hess:
        tt = np.stack([h11, h22, h12], -1) / f[..., None]
        hess = f[..., None] * tt
        dk = np.stack([0.5 * ir, 0.5 * f * ir * n1, 0.5 * f * ir * n2], -1)
        dhess = 2.0 * dk[..., None, :] * tt[..., None]
        dhess[..., 1:] += f[..., None, None] * _dtt_dc(dx, dy, ir2)
    return Evaluation(beta, dbeta, det, ddet, hess, dhess)


def _eval_sie_shear(p, x, y, need_hess=False):
    d = _sie_parts(x, y, *p[:, :5].T, True)
    dx, dy = d["dx"], d["dy"]
    g1, g2 = p[:, 5][:, None], p[:, 6][:, None]
    S, K = dx.shape
    beta = np.stack([x - d["ax"] - g1 * dx - g2 * dy, y - d["ay"] - g2 * dx + g1 * dy], -1)
    dbeta = np.zeros((S, K, 2, 7))
    dbeta[..., :5] = -d["dalpha"]
    dbeta[..., 0, 3] += g1
    dbeta[..., 1, 3] += g2
    dbeta[..., 0, 4] += g2
    dbeta[..., 1, 4] -= g1
    dbeta[..., 0, 5], dbeta[..., 1, 5] = -dx, dy
    dbeta[..., 0, 6], dbeta[..., 1, 6] = -dy, -dx
    hess = d["hess"] + np.stack(np.broadcast_arrays(g1, -g1, g2), axis=-1)
    dhess = np.zeros((S, K, 3, 7))
    dhess[..., :5] = d["dhess"]
    dhess[..., 0, 5], dhess[..., 1, 5] = 1.0, -1.0
    dhess[..., 2, 6] = 1.0
    det, ddet = _det_from_hess(hess, dhess)
    return Evaluation(beta, dbeta, det, ddet, hess, dhess)


@dataclass(frozen=True)
class ModelSpec:
    """A lens model family usable by the batched fitters."""

    name: str
    param_names: tuple[str, ...]
    evaluate: object
    center_index: int
    #: ``mapping(p, x, y) -> (beta, hess)``: those of ``evaluate(p, x, y, True)``, bit for
    #: bit, without the parameter derivatives (Newton's method on the images needs no more)
    mapping: object = None

    @property
    def n_params(self):
        return len(self.param_names)


MODELS = {
    "sis": ModelSpec("sis", ("theta_e", "center_x", "center_y"), _eval_sis, 1, _map_sis),
    "sie": ModelSpec("sie", ("theta_e", "e1", "e2", "center_x", "center_y"), _eval_sie, 3,
                     _map_sie),
    "sie_shear": ModelSpec(
        "sie_shear",
        ("theta_e", "e1", "e2", "center_x", "center_y", "gamma1", "gamma2"),
        _eval_sie_shear,
        3,
        _map_sie_shear,
    ),
}
