"""Source-plane chi^2 of Chan et al. (2015), Eqs. (7)-(10), as residual vectors.

Two definitions are available:

``"paper"`` (default, Eqs. 7-8)
    ``chi2_src = sum_k |beta_k - beta_model|^2 |mu_k| / sigma_image^2`` with
    ``beta_model = sum_k sqrt|mu_k| beta_k / sum_k sqrt|mu_k|``.
``"tensor"`` (Oguri 2010, appendix 2)
    ``chi2_src = sum_k |A_k^-1 (beta_k - beta_model)|^2 / sigma_image^2`` with the
    magnification tensor ``A_k^-1`` and ``beta_model`` the exact minimiser.

plus the lens-centre prior of Eq. (9), ``chi2_c = |x_model - x_c|^2 / sigma_c^2``.

Residuals are returned with their analytic Jacobian so that a Gauss-Newton /
Levenberg-Marquardt solver can minimise ``chi2 = sum(residual^2)`` directly.
"""

from __future__ import annotations

import numpy as np

__all__ = ["CHI2_KINDS", "MU_MAX", "residuals"]

CHI2_KINDS = ("paper", "tensor")
#: |mu| is capped at this value (|det A| floored at its inverse) so that an image that
#: falls on a critical curve cannot make the chi^2 infinite.
MU_MAX = 1e4


def _floor_det(det):
    floor = 1.0 / MU_MAX
    ad = np.abs(det)
    clipped = ad < floor
    return np.copysign(np.maximum(ad, floor), det), clipped


def _paper(ev, sigma):
    det, clipped = _floor_det(ev.det)
    s = 1.0 / np.sqrt(np.abs(det))  # sqrt(|mu|)
    ds = ((-0.5 * s / det) * ~clipped)[..., None] * ev.ddet
    ssum = s.sum(axis=1)
    beta = ev.beta
    bmodel = (s[..., None] * beta).sum(axis=1) / ssum[:, None]
    dev = beta - bmodel[:, None, :]
    sdb = s[..., None, None] * ev.dbeta
    dsdev = ds[:, :, None, :] * dev[..., None]
    dbmodel = (dsdev + sdb).sum(axis=1) / ssum[:, None, None]
    w = s / sigma
    res = w[..., None] * dev
    jac = (dsdev + sdb - s[..., None, None] * dbmodel[:, None]) / sigma[..., None, None]
    mu = np.sign(det) * s * s
    return res, jac, bmodel, mu


def _sym(h):
    """(…, 3) triples -> (…, 2, 2) symmetric matrices."""
    out = np.empty((*h.shape[:-1], 2, 2))
    out[..., 0, 0] = h[..., 0]
    out[..., 1, 1] = h[..., 1]
    out[..., 0, 1] = out[..., 1, 0] = h[..., 2]
    return out


def _tensor(ev, sigma):
    a11, a22, a12 = 1.0 - ev.hess[..., 0], 1.0 - ev.hess[..., 1], -ev.hess[..., 2]
    det, _ = _floor_det(a11 * a22 - a12 * a12)
    minv = np.empty((*det.shape, 2, 2))
    minv[..., 0, 0] = a22 / det
    minv[..., 1, 1] = a11 / det
    minv[..., 0, 1] = minv[..., 1, 0] = -a12 / det
    dh = _sym(np.moveaxis(ev.dhess, -1, -2))  # (S, K, n, 2, 2)
    m = minv[:, :, None]
    dm = m @ dh @ m  # d(A^-1) = A^-1 dH A^-1
    w = minv @ minv
    dw = dm @ m + m @ dm
    winv = np.linalg.inv(w.sum(axis=1))
    beta = ev.beta
    bmodel = np.einsum("sab,sb->sa", winv, np.einsum("skab,skb->sa", w, beta))
    dev = beta - bmodel[:, None, :]
    rhs = np.einsum("skpab,skb->sap", dw, dev) + np.einsum("skab,skbp->sap", w, ev.dbeta)
    dbmodel = np.einsum("sab,sbp->sap", winv, rhs)
    res = np.einsum("skab,skb->ska", minv, dev) / sigma[..., None]
    jac = (np.einsum("skpab,skb->skap", dm, dev)
           + np.einsum("skab,skbp->skap", minv, ev.dbeta - dbmodel[:, None])) \
        / sigma[..., None, None]
    mu = 1.0 / det
    return res, jac, bmodel, mu


def residuals(ev, center_param, light_center, sigma_image, sigma_c, kind="paper"):
    """Residual vector and Jacobian of Eq. (10) for a batch of lens models.

    Parameters
    ----------
    ev : chitah.lensmodel.batch.Evaluation
        The lens mapping of K images for S parameter sets (with the Hessian for
        ``kind="tensor"``).
    center_param : ndarray, (S, 2)
        The model's lens centre for each parameter set (arcsec).
    light_center : ndarray, (S, 2) or (2,)
        The lens-light centroid ``x_c`` of Eq. (9) (arcsec).
    sigma_image : ndarray, (S, K) or (K,)
        Image-position uncertainty (arcsec).
    sigma_c : ndarray, (S,) or float
        Lens-centre uncertainty of Eq. (9) (arcsec).
    kind : {"paper", "tensor"}
        Source-plane chi^2 definition.

    Returns
    -------
    res : ndarray, (S, 2K + 2)
        Residuals; ``chi2 = sum(res^2, axis=1)``, the last two are the centre prior.
    jac_src : ndarray, (S, 2K, n)
        Jacobian of the source-plane residuals (the centre rows are trivial and added by
        the caller).
    source : ndarray, (S, 2)
        Model source position ``beta_model`` (arcsec).
    mu : ndarray, (S, K)
        Signed magnification at each image (|mu| capped at :data:`MU_MAX`).
    """
    sigma_image = np.broadcast_to(sigma_image, ev.det.shape)
    if kind == "paper":
        res, jac, bmodel, mu = _paper(ev, sigma_image)
    elif kind == "tensor":
        res, jac, bmodel, mu = _tensor(ev, sigma_image)
    else:
        msg = f"chi2 kind must be one of {CHI2_KINDS}, got {kind!r}"
        raise ValueError(msg)
    S, K = mu.shape
    rc = (center_param - light_center) / np.reshape(sigma_c, (-1, 1))
    return np.concatenate([res.reshape(S, 2 * K), rc], axis=1), jac.reshape(S, 2 * K, -1), \
        bmodel, mu
