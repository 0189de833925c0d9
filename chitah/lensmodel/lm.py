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
        parameters of problems ``rows`` (indices into ``p0``, increasing), ``res`` (R, m)
        and ``jac`` (R, m, n).  The solver keeps the arrays it is given: ``fun`` must return
        new ones at every call.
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
    f = (res * res).sum(axis=1)  # the method: np.sum's wrapper costs as much again
    lam = np.full(S, lam0)
    nu = np.full(S, 2.0)
    done = ~np.isfinite(f) | (f < atol)
    eye = np.eye(n)
    pruning = prune is not None and groups is not None
    if pruning:
        n_groups = int(groups.max()) + 1
    it = 0
    # Rows are stepped together; while every row is active the arrays are used whole
    # (no gathers and scatters), which is most of the cost for the few rows of one fit.
    for it in range(1, max_iter + 1):  # noqa: B007 - reported below
        act = (~done).nonzero()[0]
        if act.size == 0:
            break
        full = act.size == S
        if full:
            ja, ra, pa, fa, la = jac, res, p, f, lam
        else:
            ja, ra, pa, fa, la = jac[act], res[act], p[act], f[act], lam[act]
        jt = ja.transpose(0, 2, 1)
        a = jt @ ja
        g = (jt @ ra[..., None])[..., 0]
        d = a.diagonal(axis1=1, axis2=2)
        d = np.maximum(d, 1e-12 * np.maximum(d.max(axis=1, keepdims=True), 1e-300))
        lam_d = la[:, None] * d
        lhs = a + lam_d[:, :, None] * eye
        step = np.linalg.solve(lhs, -g[..., None])[..., 0]
        # predicted decrease of sum(res^2) by the linear model (Nielsen 1999)
        js = (ja @ step[..., None])[..., 0]
        pred = (js * js).sum(axis=1) + 2.0 * (lam_d * step * step).sum(axis=1)
        trial = pa + step
        rn, jn = fun(trial, act)
        fn = (rn * rn).sum(axis=1)
        better = np.isfinite(fn) & (fn < fa)
        if better.all():  # every step accepted: no selection needed
            gain = fa - fn
            rho = gain / np.maximum(pred, 1e-300)
            small = gain <= ftol * fn + atol
            new_lam = np.maximum(la * np.maximum(1 / 3, 1 - (2 * rho - 1) ** 3), 1e-12)
            if full:
                p, res, jac, f, lam = trial, rn, jn, fn, new_lam
                nu[:] = 2.0
            else:
                p[act], res[act], jac[act], f[act], lam[act] = trial, rn, jn, fn, new_lam
                nu[act] = 2.0
            done[act[small | (fn < atol)]] = True
        else:
            good = act[better]
            gain = fa[better] - fn[better]
            rho = gain / np.maximum(pred[better], 1e-300)
            p[good], res[good], jac[good] = trial[better], rn[better], jn[better]
            small = gain <= ftol * fn[better] + atol
            f[good] = fn[better]
            lam[good] = np.maximum(lam[good] * np.maximum(1 / 3, 1 - (2 * rho - 1) ** 3),
                                   1e-12)
            nu[good] = 2.0
            bad = act[~better]
            lam[bad] *= nu[bad]
            nu[bad] *= 2.0
            done[good[small | (f[good] < atol)]] = True
            done[bad[lam[bad] > 1e10]] = True
        if pruning:
            conv = done & np.isfinite(f)
            if n_groups == 1:
                if conv.any():
                    done |= f > f[conv].min() * (1 + prune) + prune
            else:
                best = np.full(n_groups, np.inf)
                np.minimum.at(best, groups[conv], f[conv])
                done |= f > best[groups] * (1 + prune) + prune
    return LMResult(p, f, done & np.isfinite(f), it)
