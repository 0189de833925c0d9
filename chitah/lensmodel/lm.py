"""A batched Levenberg-Marquardt least-squares solver.

Every row of the parameter array is an independent problem (one start of a multi-start
search); all rows are stepped together with stacked linear algebra, so that the cost of
a multi-start fit is that of a few dozen vectorised model evaluations.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["LMResult", "levenberg_marquardt"]


@dataclass(frozen=True)
class LMResult:
    """Outcome of :func:`levenberg_marquardt` for S problems.

    Attributes
    ----------
    params : ndarray, (S, n)
    chi2 : ndarray, (S,)
        ``sum(residual^2)`` at ``params``.
    converged : ndarray of bool, (S,)
    n_iter : int
        Iterations of the batch (model evaluations = n_iter + 1).
    """

    params: np.ndarray
    chi2: np.ndarray
    converged: np.ndarray
    n_iter: int


def levenberg_marquardt(fun, p0, *, max_iter=100, ftol=1e-6, atol=1e-14,
                        lam0=1e-3, groups=None, prune=None):
    """Minimise ``sum(fun(p)[0]**2)`` independently for every row of ``p0``.

    Parameters
    ----------
    fun : callable
        ``fun(p, rows) -> (res, jac)`` with ``p`` of shape (R, n) holding the current
        parameters of problems ``rows`` (indices into ``p0``), ``res`` (R, m) and ``jac``
        (R, m, n).
    p0 : ndarray, (S, n)
        Starting points.
    max_iter : int
        Maximum number of iterations.
    ftol : float
        A problem has converged when an accepted step lowers chi^2 by less than
        ``ftol * chi2 + atol``.
    atol : float
        Absolute chi^2 tolerance (also: chi^2 below it is converged).
    lam0 : float
        Initial Marquardt damping (updated as in Nielsen 1999).
    groups : ndarray of int, (S,), optional
        Problem groups (the starts of one configuration).
    prune : float, optional
        With ``groups``: stop a problem once another of its group has converged to a
        chi^2 lower than ``(chi2 - prune) / (1 + prune)`` of this one: a start that far
        behind is taken to lie in a worse basin.

    Returns
    -------
    LMResult
    """
    p = np.array(p0, dtype=float)
    S, n = p.shape
    res, jac = fun(p, np.arange(S))
    f = np.sum(res * res, axis=1)
    lam = np.full(S, lam0)
    nu = np.full(S, 2.0)
    done = ~np.isfinite(f) | (f < atol)
    eye = np.eye(n)
    it = 0
    for it in range(1, max_iter + 1):  # noqa: B007 - reported below
        act = np.flatnonzero(~done)
        if act.size == 0:
            break
        ja, ra = jac[act], res[act]
        jt = ja.transpose(0, 2, 1)
        a = jt @ ja
        g = (jt @ ra[..., None])[..., 0]
        d = a.diagonal(axis1=1, axis2=2)
        d = np.maximum(d, 1e-12 * np.maximum(d.max(axis=1, keepdims=True), 1e-300))
        lam_d = lam[act, None] * d
        lhs = a + lam_d[:, :, None] * eye
        step = np.linalg.solve(lhs, -g[..., None])[..., 0]
        # predicted decrease of sum(res^2) by the linear model (Nielsen 1999)
        js = (ja @ step[..., None])[..., 0]
        pred = np.sum(js * js, axis=1) + 2.0 * np.sum(lam_d * step * step, axis=1)
        trial = p[act] + step
        rn, jn = fun(trial, act)
        fn = np.sum(rn * rn, axis=1)
        better = np.isfinite(fn) & (fn < f[act])
        good = act[better]
        gain = f[good] - fn[better]
        rho = gain / np.maximum(pred[better], 1e-300)
        p[good], res[good], jac[good] = trial[better], rn[better], jn[better]
        small = gain <= ftol * fn[better] + atol
        f[good] = fn[better]
        lam[good] = np.maximum(lam[good] * np.maximum(1 / 3, 1 - (2 * rho - 1) ** 3), 1e-12)
        nu[good] = 2.0
        bad = act[~better]
        lam[bad] *= nu[bad]
        nu[bad] *= 2.0
        done[good[small | (f[good] < atol)]] = True
        done[bad[lam[bad] > 1e10]] = True
        if prune is not None and groups is not None:
            conv = done & np.isfinite(f)
            best = np.full(groups.max() + 1, np.inf)
            np.minimum.at(best, groups[conv], f[conv])
            done |= f > best[groups] * (1 + prune) + prune
    return LMResult(p, f, done & np.isfinite(f), it)
