"""The SIE and SIS fits' objective in one pass: residuals and Jacobian of Eq. (10) in
solver space.

:class:`chitah.lensmodel.fit.SourcePlaneProblem` composes three steps for every solver
iteration: the bounded reparametrisation (``u -> p`` and its Jacobian ``dp/du``), the lens
model with its parameter derivatives (:mod:`chitah.lensmodel.batch`) and the source-plane
chi^2 (:mod:`chitah.lensmodel.chi2`).  For the arrays of a single-configuration fit (40
starts x 4 images) every numpy call costs more in overhead than in arithmetic, so the
composition, with its stacked intermediates and the final ``jac @ dp``, spends most of
its time outside the mathematics.

:func:`sie_paper` computes the same residual vector and Jacobian for the SIE with the
paper's chi^2 (Eqs. 7-9; and the ellipticity prior of ``fit_sie_double_batch``) with fewer
and cheaper numpy calls: the chain rule through ``(q, phi)`` and the reparametrisation is
applied to per-row scalars before it touches the images, row quantities are repeated over
the images once (same-shape operations are cheaper than broadcasting ones), the three
vectors to rotate are rotated together, derivatives are built with the parameter axis
leading, and the constant rows of the centre prior are precomputed.  Sums over the images
are reductions along the last axis, not products with a vector of ones: BLAS's
matrix-vector product rounds differently with the number of rows, and a row's result
must not depend on which other objects share its batch (``--jobs``, ``--chunk-size``).
It is about 1.5-1.8x faster than the composition for 1-40 rows.  :func:`sis_paper` does
the same for the SIS of doubles (~1.5x).  The formulas are those of the three modules
(see them for the derivations); the rounding differs (~1e-15 relative) and the tests
check the two paths against each other.
:class:`~chitah.lensmodel.fit.SourcePlaneProblem` uses them for ``"sie"`` and ``"sis"``
(without a prior) with ``chi2="paper"``; every other model and chi^2 (the SIE + shear, the
tensor chi^2) takes the composition.
"""

from __future__ import annotations

import numpy as np

from .batch import clamp_ellipticity
from .chi2 import MU_MAX
from .profiles import R_MIN

__all__ = ["sie_paper", "sis_paper"]

_DET_FLOOR = 1.0 / MU_MAX
#: Coefficients of the series of (fn(t) - t) / t^3 = sign/3 + t^2/5 + sign t^4/7 + t^6/9
#: for fn = arctan (sign -1, first component) and arctanh (+1, second)
_SERIES3 = np.array([-1.0 / 3.0, 1.0 / 3.0])[:, None, None]
_SERIES7 = np.array([-1.0 / 7.0, 1.0 / 7.0])[:, None, None]


def sie_paper(u, x, y, light, sigma, sigma_c, log_c, log_h, m_e, const_jac, sigma_e=None):
    """Residuals and Jacobian (in solver coordinates) of the SIE fit with the paper's chi^2.

    Parameters
    ----------
    u : ndarray, (R, 5)
        Solver coordinates (see :class:`chitah.lensmodel.fit.SourcePlaneProblem`).
    x, y : ndarray, (R, K)
        Image positions of each row (arcsec).
    light : ndarray, (R, 2)
        Lens-light centroids (arcsec).
    sigma : ndarray, (R, K)
        Image-position uncertainties (arcsec).
    sigma_c : ndarray, (R,)
        Lens-centre uncertainties (arcsec).
    log_c : ndarray, (R,)
        Centre of the ``log theta_e`` range; ``log_h`` its half-width.
    m_e : float
        Largest ellipticity modulus.
    const_jac : ndarray, (R, 2, 5)
        The centre prior's Jacobian rows (``1 / sigma_c`` on the centre columns).
    sigma_e : float, optional
        Width of the ellipticity prior (two more residuals).

    Returns
    -------
    res : ndarray, (R, 2K + 2) or (R, 2K + 4)
        The source-plane residuals (x, y of each image), the centre prior's and the
        ellipticity prior's; ``chi2 = sum(res^2, axis=1)``.
    jac : ndarray, (R, len(res), 5)
        ``d res / d u``.
    """
    R, K = x.shape
    u0, u1, u2, xc, yc = u.T
    # --- reparametrisation (SourcePlaneProblem.to_physical) ----------------------------
    t0 = np.tanh((u0 - log_c) / log_h)
    th = np.exp(log_c + log_h * t0)
    w0 = 1.0 - t0 * t0  # d log theta_e / d u0
    rho = np.hypot(u1, u2)
    small = rho < 1e-4
    any_small = small.any()
    rho = np.minimum(rho, 1e6)
    rs = np.where(small, 1.0, rho) if any_small else rho
    tr = np.tanh(rs)
    f = tr / rs
    g = (1.0 - tr * tr - f) / (rs * rs)
    if any_small:
        f[small] = 1.0 - rho[small] ** 2 / 3.0
        g[small] = -2.0 / 3.0 + 0.8 * rho[small] ** 2
    mf, mg = m_e * f, m_e * g
    e1 = pe1 = mf * u1
    e2 = pe2 = mf * u2
    j11, j22, j12 = mf + mg * u1 * u1, mf + mg * u2 * u2, mg * u1 * u2  # d e / d u
    # --- the SIE, per row (batch._sie_parts) --------------------------------------------
    e1, e2, e = clamp_ellipticity(e1, e2)
    q = (1.0 - e) / (1.0 + e)
    phi = 0.5 * np.arctan2(e2, e1)
    cs, sn = np.cos(phi), np.sin(phi)
    qq = q * q
    qp = np.maximum(np.sqrt(1.0 - qq), 1e-8)
    b = q * th
    # the chain rule (q, phi) -> (e1, e2) -> (u1, u2) is applied to these row scalars
    dq_de = -2.0 / (1.0 + e) ** 2
    c1, c2 = e1 / e, e2 / e
    q1, q2 = dq_de * c1, dq_de * c2
    p1, p2 = -0.5 * c2 / e, 0.5 * c1 / e
    # every row quantity repeated over the images: same-shape operations cost less than
    # broadcasting ones
    rk = np.repeat(np.array([cs, sn, q, qp, b / qp, th, w0, q1 * j11 + q2 * j12,
                             q1 * j12 + q2 * j22, p1 * j11 + p2 * j12, p1 * j12 + p2 * j22,
                             0.5 * b, qq, 1.0 - qq, qp**3, xc, yc])[:, :, None], K, axis=2)
    cs, sn, q, qp, bq, th, w0, qu1, qu2, pu1, pu2, hb, qq, omq, qp3, xc, yc = rk
    # --- the SIE, per image -------------------------------------------------------------
    dx = x - xc
    dy = y - yc
    lf = np.array([cs * dx + sn * dy, cs * dy - sn * dx])  # the lens frame, (2, R, K)
    xl, yl = lf
    psi = np.maximum(np.sqrt(qq * xl * xl + yl * yl), R_MIN)
    ul = lf / psi
    fl = qp * ul
    at = np.empty_like(fl)  # (arctan fx, arctanh fy)
    np.arctan(fl[0], out=at[0])
    np.arctanh(fl[1], out=at[1])
    kappa = hb / psi
    k2 = kappa + kappa
    ir2 = k2 / np.maximum(dx * dx + dy * dy, R_MIN**2)  # 2 kappa / r^2
    # d alpha / d q in the lens frame is th (ux + ux^3 C(fx), uy^3 C_h(fy)) with the cubic
    # remainders C(t) = (arctan(t) - t) / t^3, C_h(t) = (arctanh(t) - t) / t^3, and
    # ux^3 / fx^3 = 1 / qp^3; their series below |t| = 0.05 (profiles.arctan_cubic)
    rem = (at - fl) / qp3
    small_t = np.abs(fl) < 0.05
    if small_t.any():
        t2 = fl * fl
        rem = np.where(small_t, ul**3 * (_SERIES3 + t2 * (0.2 + t2 * (_SERIES7 + t2 / 9.0))),
                       rem)
    rem[0] += ul[0]
    kp = kappa / (psi * psi)
    # lens-frame vectors (alpha, d alpha / d q, -grad kappa), rotated to the sky together
    vx = np.array([bq * at[0], th * rem[0], kp * qq * xl])
    vy = np.array([bq * at[1], th * rem[1], kp * yl])
    gx = cs * vx - sn * vy
    gy = sn * vx + cs * vy
    ax, ay = gx[0], gy[0]
    # rotating the lens is rotating the frame: d alpha / d phi = J alpha - 2 kappa r t
    dphi_x, dphi_y = k2 * dy - ay, ax - k2 * dx
    dk_dq = kp * yl * yl / q
    dk_dphi = kp * xl * yl * omq
    # the Hessian's columns: H e_x = hx (dy, -dx), H e_y = hy (-dy, dx)
    hx, hy = ir2 * dy, ir2 * dx
    # d / dq and d / dphi of (alpha_x, alpha_y, kappa), (3, R, K) each
    vq = np.array([gx[1], gy[1], dk_dq])
    vp = np.array([dphi_x, dphi_y, dk_dphi])
    # the derivatives of (alpha_x, alpha_y, kappa) with respect to u, (5, 3, R, K)
    d = np.array([w0 * np.array([ax, ay, kappa]), qu1 * vq + pu1 * vp, qu2 * vq + pu2 * vp,
                  np.array([-hx * dy, hx * dx, gx[2]]), np.array([hy * dy, -hy * dx, gy[2]])])
    rb, jb = _paper(u[:, 3:5], x, y, ax, ay, k2, d, light, sigma, sigma_c, const_jac,
                    1 if sigma_e is None else 2)
    if sigma_e is not None:
        rb[:, K + 1, 0] = pe1 / sigma_e
        rb[:, K + 1, 1] = pe2 / sigma_e
        jb[:, K + 1] = 0.0
        jb[:, K + 1, 0, 1], jb[:, K + 1, 0, 2] = j11 / sigma_e, j12 / sigma_e
        jb[:, K + 1, 1, 1], jb[:, K + 1, 1, 2] = j12 / sigma_e, j22 / sigma_e
    return rb.reshape(R, -1), jb.reshape(R, rb.shape[1] * 2, 5)


def sis_paper(u, x, y, light, sigma, sigma_c, log_c, log_h, const_jac):
    """Residuals and Jacobian (in solver coordinates) of the SIS fit with the paper's chi^2.

    Parameters as in :func:`sie_paper`, with ``u`` of shape (R, 3) (``theta_e``'s solver
    coordinate and the centre) and ``const_jac`` of shape (R, 2, 3).
    """
    R, K = x.shape
    t0 = np.tanh((u[:, 0] - log_c) / log_h)
    th = np.exp(log_c + log_h * t0)
    rk = np.repeat(np.array([th, 1.0 - t0 * t0, u[:, 1], u[:, 2]])[:, :, None], K, axis=2)
    th, w0, xc, yc = rk
    # --- the SIS (batch._eval_sis): alpha = theta_e n, 2 kappa = theta_e / r ----------------
    dx = x - xc
    dy = y - yc
    ir2 = 1.0 / np.maximum(dx * dx + dy * dy, R_MIN**2)
    ir = np.sqrt(ir2)
    n1, n2 = dx * ir, dy * ir
    k2 = th * ir
    fi = k2 * ir2
    h11, h22, h12 = fi * (dy * dy), fi * (dx * dx), fi * -(dx * dy)
    ax, ay = th * n1, th * n2
    kr = 0.5 * k2 * ir  # d kappa / d center = kappa n / r
    d = np.array([w0 * np.array([ax, ay, 0.5 * k2]), np.array([-h11, -h12, kr * n1]),
                  np.array([-h12, -h22, kr * n2])])
    rb, jb = _paper(u[:, 1:3], x, y, ax, ay, k2, d, light, sigma, sigma_c, const_jac, 1)
    return rb.reshape(R, -1), jb.reshape(R, rb.shape[1] * 2, 3)


def _paper(center, x, y, ax, ay, k2, d, light, sigma, sigma_c, const_jac, n_pairs):
    """The paper's chi^2 (chi2._paper) and the centre prior, as residual and Jacobian pairs.

    ``d`` holds the derivatives of (alpha_x, alpha_y, kappa) with respect to the n solver
    coordinates, (n, 3, R, K); ``k2 = 2 kappa``.  Returns buffers of shapes (R, K + n_pairs,
    2) and (R, K + n_pairs, 2, n): the images' (x, y) residuals, the centre prior's, and
    ``n_pairs - 1`` pairs left for the caller.
    """
    R, K = x.shape
    n = d.shape[0]
    det = 1.0 - k2
    ad = np.abs(det)
    keep = ad >= _DET_FLOOR
    adf = np.maximum(ad, _DET_FLOOR)
    s = 1.0 / np.sqrt(adf)
    ds = ((s / np.copysign(adf, det)) * keep) * d[:, 2]  # d sqrt|mu| / d u, (n, R, K)
    ssum = np.repeat(s.sum(axis=-1)[:, None], K, axis=1)
    beta = np.array([x - ax, y - ay])
    sb = s * beta
    dev = beta - np.repeat(sb.sum(axis=-1)[..., None], K, axis=2) / ssum
    # d (s dev) / d u before the model source's own derivative, (n, 2, R, K)
    tt = ds[:, None] * dev - s * d[:, :2]
    jsrc = (tt - s * (tt.sum(axis=-1)[..., None] / ssum)) / sigma
    rb = np.empty((R, K + n_pairs, 2))
    rb[:, :K] = ((s / sigma) * dev).transpose(1, 2, 0)
    rb[:, K] = (center - light) / sigma_c[:, None]
    jb = np.empty((R, K + n_pairs, 2, n))
    jb[:, :K] = jsrc.transpose(2, 3, 1, 0)
    jb[:, K] = const_jac
    return rb, jb
