"""Fits of SIE / SIS (/ SIE + shear) lens models to image configurations (Section 2.4).

The objective is Eq. (10) of Chan et al. (2015), ``chi2 = chi2_src + chi2_c``, minimised
over the lens parameters by a batched Levenberg-Marquardt search.  Every start of the
multi-start search, for every configuration of a batch, is one row of one vectorised
problem: ``fit_sie_batch`` fits thousands of configurations for a fraction of the cost
of one ``fit_sie`` call each.  ``fit_sie`` is that batch with one configuration (its 40
starts are the rows); at so few rows the cost is numpy's overhead per call, which the
one-pass objective of :mod:`chitah.lensmodel.fused` and the solver's whole-array steps
keep down.  Everything is deterministic.

Search strategy (SIE): 40 starts seeded by the geometry (see :func:`sie_starts`) are
iterated briefly; the best distinct few per configuration are then converged.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .batch import MODELS, ellipticity_to_q_phi, q_phi_to_ellipticity
from .chi2 import CHI2_KINDS, residuals
from .fused import sie_paper, sis_paper
from .lm import levenberg_marquardt

__all__ = ["LensFit", "LensFitBatch", "fit_sie", "fit_sie_batch", "fit_sie_double_batch",
           "fit_sis", "fit_sis_batch"]

#: Two images (or an image and the lens centre) closer than this (arcsec) are rejected.
COINCIDENT_TOL = 1e-6
#: Relative chi^2 tolerance of the solver.
FTOL = 1e-6
#: Starts of a configuration that trail its best converged start by this much are stopped.
PRUNE = 0.5


@dataclass(frozen=True)
class LensFit:
    """Best-fitting lens model of one image configuration.

    Attributes
    ----------
    model : str
        ``"sie"``, ``"sis"`` or ``"sie_shear"``.
    chi2, chi2_src, chi2_c : float
        Eq. (10), Eq. (7) and Eq. (9) at the best fit (``chi2`` includes ``chi2_prior``).
    theta_e : float
        Einstein radius of Eq. (6) (arcsec): the semi-major axis of the iso-density
        ellipse with mean convergence one inside.  ``theta_e_circ = sqrt(q) * theta_e`` is
        the circularised (equal-area) radius, which is lenstronomy's ``theta_E``.
    q : float
        Axis ratio of the mass (1 for the SIS).
    pa : float
        Position angle of the mass major axis (deg, counter-clockwise from +x, in [0, 180)).
    center : ndarray, (2,)
        Lens mass centre (arcsec, the frame of the input positions).
    source : ndarray, (2,)
        Model source position ``r_model`` (Eq. 8 for ``chi2_kind="paper"``) (arcsec).
    source_positions : ndarray, (K, 2)
        The images mapped to the source plane, ``r_k`` (arcsec).
    magnification : ndarray, (K,)
        Signed magnification at each image.
    gamma1, gamma2 : float
        External shear components (0 without shear).
    chi2_kind : str
        ``"paper"`` or ``"tensor"``.
    converged : bool
        Whether the best start met the convergence criterion.
    n_starts, n_iter : int
        Number of starts and of batched iterations.
    params : ndarray
        The raw parameter vector of :mod:`chitah.lensmodel.batch`.
    """

    model: str
    chi2: float
    chi2_src: float
    chi2_c: float
    theta_e: float
    q: float
    pa: float
    center: np.ndarray
    source: np.ndarray
    source_positions: np.ndarray
    magnification: np.ndarray
    gamma1: float = 0.0
    gamma2: float = 0.0
    chi2_kind: str = "paper"
    converged: bool = True
    n_starts: int = 1
    n_iter: int = 0
    params: np.ndarray = field(default=None, repr=False)
    chi2_prior: float = 0.0

    @property
    def theta_e_circ(self):
        """Circularised Einstein radius ``sqrt(q) * theta_e`` (arcsec)."""
        return float(np.sqrt(self.q) * self.theta_e)

    @property
    def gamma(self):
        """External shear modulus."""
        return float(np.hypot(self.gamma1, self.gamma2))


@dataclass(frozen=True)
class LensFitBatch:
    """Best fits of N configurations, as arrays (the fields of :class:`LensFit`).

    ``error[i]`` is ``""`` for a fitted configuration and the reason otherwise (then the
    numbers are NaN); only with ``errors="mask"``.  ``chi2_prior`` is the ellipticity
    prior of :func:`fit_sie_double_batch` (zeros for the other fits).
    """

    model: str
    chi2_kind: str
    chi2: np.ndarray
    chi2_src: np.ndarray
    chi2_c: np.ndarray
    theta_e: np.ndarray
    q: np.ndarray
    pa: np.ndarray
    center: np.ndarray
    source: np.ndarray
    source_positions: np.ndarray
    magnification: np.ndarray
    gamma1: np.ndarray
    gamma2: np.ndarray
    converged: np.ndarray
    params: np.ndarray
    error: np.ndarray
    n_starts: int
    n_iter: int
    chi2_prior: np.ndarray | None = None

    def __len__(self):
        return self.chi2.size

    def __getitem__(self, i):
        return LensFit(
            model=self.model, chi2=float(self.chi2[i]), chi2_src=float(self.chi2_src[i]),
            chi2_c=float(self.chi2_c[i]), theta_e=float(self.theta_e[i]), q=float(self.q[i]),
            pa=float(self.pa[i]), center=self.center[i].copy(), source=self.source[i].copy(),
            source_positions=self.source_positions[i].copy(),
            magnification=self.magnification[i].copy(), gamma1=float(self.gamma1[i]),
            gamma2=float(self.gamma2[i]), chi2_kind=self.chi2_kind,
            converged=bool(self.converged[i]), n_starts=self.n_starts, n_iter=self.n_iter,
            params=self.params[i].copy(),
            chi2_prior=0.0 if self.chi2_prior is None else float(self.chi2_prior[i]),
        )


# --- input checks ----------------------------------------------------------------------


def _check_config(x, y, center, sig):
    """Reason why one configuration cannot be fitted, or ``""``."""
    bad = ~(np.isfinite(x) & np.isfinite(y))
    if bad.any():
        return f"image position(s) {np.flatnonzero(bad).tolist()} are not finite"
    if not np.all(np.isfinite(center)):
        return f"center must be two finite numbers (arcsec), got {center.tolist()}"
    if not np.all(np.isfinite(sig) & (sig > 0)):
        return f"sigma_image must be positive and finite, got {sig.tolist()}"
    i, j = np.triu_indices(x.size, k=1)
    dist = np.hypot(x[i] - x[j], y[i] - y[j])
    close = dist < COINCIDENT_TOL
    if close.any():
        k = np.flatnonzero(close)[0]
        return f"images {i[k]} and {j[k]} coincide (separation {dist[k]:.2e} arcsec)"
    rc = np.hypot(x - center[0], y - center[1])
    if (rc < COINCIDENT_TOL).any():
        return f"image {int(np.argmin(rc))} lies on the lens centre"
    return ""


def _prepare(x, y, center, sigma_image, sigma_center, n_images, what, errors):
    """Validate and broadcast a batch; returns arrays and per-configuration errors."""
    if errors not in ("raise", "mask"):
        msg = f"{what}: errors must be 'raise' or 'mask', got {errors!r}"
        raise ValueError(msg)
    x = np.atleast_2d(np.asarray(x, dtype=float))
    y = np.atleast_2d(np.asarray(y, dtype=float))
    if y.shape != x.shape or x.ndim != 2:
        msg = f"{what}: x and y must have equal shapes (N, {n_images}), got {x.shape}, {y.shape}"
        raise ValueError(msg)
    if x.shape[1] != n_images:
        msg = f"{what} needs exactly {n_images} image positions, got {x.shape[1]}"
        raise ValueError(msg)
    n = x.shape[0]
    center = np.asarray(center, dtype=float)
    if center.size != 2 * n:
        msg = f"{what}: center must hold two numbers (arcsec) per configuration, got {center.shape}"
        raise ValueError(msg)
    center = center.reshape(n, 2)
    sig = np.broadcast_to(np.asarray(sigma_image, dtype=float), x.shape).copy()
    sigc = np.broadcast_to(np.asarray(sigma_center, dtype=float), (n,)).copy()
    if not np.all(np.isfinite(sigc) & (sigc > 0)):
        msg = f"{what}: sigma_center must be positive and finite, got {sigma_center!r}"
        raise ValueError(msg)
    err = np.array([_check_config(x[i], y[i], center[i], sig[i]) for i in range(n)],
                   dtype=object)
    bad = err != ""
    if bad.any() and errors == "raise":
        i = int(np.flatnonzero(bad)[0])
        where = f" (configuration {i})" if n > 1 else ""
        msg = f"{what}{where}: {err[i]}"
        raise ValueError(msg)
    # placeholders for masked configurations, so the vectorised fit stays finite
    x[bad] = np.cos(np.linspace(0, 2 * np.pi, n_images, endpoint=False))
    y[bad] = np.sin(np.linspace(0, 2 * np.pi, n_images, endpoint=False))
    center[bad] = 0.0
    sig[bad] = 0.2
    return x, y, center, sig, sigc, err


# --- starts ------------------------------------------------------------------------------


def _median_distance(x, y, center):
    """Median image distance from the light centre of every row (``np.median``'s value).

    By sorting: ``np.median`` costs ~10x more for these few images per row.  The
    positions are finite (checked by :func:`_prepare`).
    """
    r = np.sort(np.hypot(x - center[:, :1], y - center[:, 1:]), axis=1)
    k = r.shape[1]
    return r[:, k // 2] if k % 2 else (r[:, k // 2 - 1] + r[:, k // 2]) / 2.0


def _config_pa_q(x, y, center):
    """Orientation (radians) and axis ratio of the configurations' second moments."""
    dx, dy = x - center[:, :1], y - center[:, 1:]
    mxx, myy, mxy = (dx * dx).mean(1), (dy * dy).mean(1), (dx * dy).mean(1)
    phi = 0.5 * np.arctan2(2 * mxy, mxx - myy)
    root = np.sqrt(0.25 * (mxx - myy) ** 2 + mxy**2)
    lam1 = 0.5 * (mxx + myy) + root
    lam2 = np.maximum(0.5 * (mxx + myy) - root, 1e-12 * lam1)
    return phi, np.sqrt(lam2 / lam1)


def sie_starts(x, y, center, q_min=0.2):
    """Starting points ``(theta_e, e1, e2, xc, yc)`` of the SIE search, shape (N, 40, 5).

    A nearly circular start, one aligned with the second moments of the configuration,
    and q in {0.75, 0.5, q_min + 0.05} at six position angles (every 30 deg), each at two
    Einstein radii (the median image distance from the lens light, and 1.7 times it);
    all centred on the lens light.
    """
    x, y, center = np.atleast_2d(x), np.atleast_2d(y), np.atleast_2d(center)
    n = x.shape[0]
    r0 = _median_distance(x, y, center)
    phi_c, q_c = _config_pa_q(x, y, center)
    grid_q = np.repeat([max(v, q_min + 0.02) for v in (0.75, 0.5, q_min + 0.05)], 6)
    grid_phi = np.tile(np.deg2rad(np.arange(0, 180, 30)), 3)
    qs = np.column_stack([np.full(n, 0.999), np.clip(q_c, q_min + 0.02, 0.95),
                          np.broadcast_to(grid_q, (n, grid_q.size))])
    phis = np.column_stack([np.zeros(n), phi_c, np.broadcast_to(grid_phi, (n, grid_phi.size))])
    e1, e2 = q_phi_to_ellipticity(qs, phis)
    m = qs.shape[1]
    one = np.stack([np.repeat(r0[:, None], m, 1), e1, e2, np.repeat(center[:, :1], m, 1),
                    np.repeat(center[:, 1:], m, 1)], axis=-1)
    two = one.copy()
    two[..., 0] *= 1.7
    return np.concatenate([one, two], axis=1)


def sis_starts(x, y, center):
    """Starting points ``(theta_e, xc, yc)`` of the SIS fit of doubles, shape (N, 3, 3).

    The lens light with the mean image distance; and half the image separation at the
    point of the A-B segment nearest the lens light, and at its midpoint.
    """
    x, y, center = np.atleast_2d(x), np.atleast_2d(y), np.atleast_2d(center)
    a = np.stack([x[:, 0], y[:, 0]], -1)
    ab = np.stack([x[:, 1] - x[:, 0], y[:, 1] - y[:, 0]], -1)
    t = np.clip(np.sum((center - a) * ab, -1) / np.sum(ab * ab, -1), 0.05, 0.95)
    foot, mid = a + t[:, None] * ab, a + 0.5 * ab
    half = 0.5 * np.hypot(ab[:, 0], ab[:, 1])
    rmean = np.mean(np.hypot(x - center[:, :1], y - center[:, 1:]), axis=1)
    return np.stack([np.column_stack([rmean, center]), np.column_stack([half, foot]),
                     np.column_stack([half, mid])], axis=1)


# --- the problem -------------------------------------------------------------------------


class SourcePlaneProblem:
    """Residual function of many (start, configuration) rows for the batched solver.

    The solver works in unbounded coordinates ``u``:
    ``log theta_e = c + h tanh((u0 - c) / h)`` with ``c`` the log of the median image
    distance from the light centre and ``h = log 30`` (theta_e within a factor 30 of it),
    the ellipticity (and the shear) ``= m tanh(|u|) u / |u|`` with ``m`` the largest allowed
    modulus, the centre unchanged.  Bounds hold by construction.  With ``sigma_e`` the
    ellipticity has a Gaussian prior of that width per component (two residual rows after
    the centre's).

    ``prob(u, rows)`` returns the residuals and ``d res / d u`` of the rows ``rows`` (an
    index array or a slice) at ``u``.  For the SIE and the SIS with the paper's chi^2
    (``fused``) they come from the one-pass :mod:`chitah.lensmodel.fused`; otherwise, and always
    from :meth:`generic`, from the model, the chi^2 and the chain rule composed.  The two
    agree to rounding.
    """

    def __init__(self, spec, x, y, center, sigma, sigma_c, kind, q_min, gamma_max,
                 sigma_e=None):
        self.spec, self.x, self.y = spec, x, y
        r0 = _median_distance(x, y, center)
        self.log_c, self.log_h = np.log(np.maximum(r0, 1e-6)), np.log(30.0)
        self.center, self.sigma, self.sigma_c, self.kind = center, sigma, sigma_c, kind
        self.sigma_e = sigma_e
        self.ic = spec.center_index
        self.pairs = [(1, 2, (1.0 - q_min) / (1.0 + q_min))] if spec.name != "sis" else []
        if spec.name == "sie_shear":
            self.pairs.append((5, 6, gamma_max))
        # the SIE and the SIS with the paper's chi^2 have one-pass evaluations
        # (chitah.lensmodel.fused)
        self.fused = kind == "paper" and (spec.name == "sie"
                                          or (spec.name == "sis" and sigma_e is None))
        if self.fused:
            self.const_jac = np.zeros((x.shape[0], 2, spec.n_params))
            self.const_jac[:, 0, self.ic] = self.const_jac[:, 1, self.ic + 1] = 1.0 / sigma_c
            self._all = np.arange(x.shape[0])

    def to_physical(self, u, with_jac=False, rows=slice(None)):
        p = u.copy()
        c, h = self.log_c[rows], self.log_h
        t0 = np.tanh((u[:, 0] - c) / h)
        p[:, 0] = np.exp(c + h * t0)
        S, n = u.shape
        dp = None
        if with_jac:
            dp = np.zeros((S, n, n))
            dp[:, np.arange(n), np.arange(n)] = 1.0
            dp[:, 0, 0] = p[:, 0] * (1.0 - t0 * t0)
        for i, j, m in self.pairs:
            rho = np.hypot(u[:, i], u[:, j])
            small = rho < 1e-4
            rho = np.minimum(rho, 1e6)  # tanh is 1 there; keeps rho^2 finite
            rs = np.where(small, 1.0, rho) if small.any() else rho
            th = np.tanh(rs)
            f = th / rs
            if small.any():
                f[small] = 1.0 - rho[small] ** 2 / 3.0
            p[:, i], p[:, j] = m * f * u[:, i], m * f * u[:, j]
            if with_jac:
                # (d f / d rho) / rho, stable for small rho
                g = (1.0 - th * th - f) / (rs * rs)
                if small.any():
                    g[small] = -2.0 / 3.0 + 0.8 * rho[small] ** 2
                mf, mg = m * f, m * g
                ui, uj = u[:, i], u[:, j]
                dp[:, i, i] = mf + mg * ui * ui
                dp[:, j, j] = mf + mg * uj * uj
                dp[:, i, j] = dp[:, j, i] = mg * ui * uj
        return (p, dp) if with_jac else p

    def to_internal(self, p):
        u = np.array(p, dtype=float, copy=True)
        frac = np.clip((np.log(p[:, 0]) - self.log_c) / self.log_h, -1 + 1e-9, 1 - 1e-9)
        u[:, 0] = self.log_c + self.log_h * np.arctanh(frac)
        for i, j, m in self.pairs:
            mod = np.hypot(p[:, i], p[:, j])
            rho = np.arctanh(np.clip(mod / m, 0.0, 1.0 - 1e-9))
            f = np.where(mod > 0, rho / np.maximum(mod, 1e-300), 1.0 / m)
            u[:, i], u[:, j] = f * p[:, i], f * p[:, j]
        return u

    def evaluate(self, p, rows):
        ev = self.spec.evaluate(p, self.x[rows], self.y[rows], self.kind == "tensor")
        res, jsrc, src, mu = residuals(ev, p[:, self.ic:self.ic + 2], self.center[rows],
                                       self.sigma[rows], self.sigma_c[rows], self.kind)
        if self.sigma_e is not None:
            res = np.concatenate([res, p[:, 1:3] / self.sigma_e], axis=1)
        return ev, (res, jsrc, src, mu)

    def __call__(self, u, rows):
        if self.fused:
            if isinstance(rows, np.ndarray) and rows.size == self._all.size \
                    and (rows == self._all).all():
                rows = slice(None)  # every row, in order: views instead of copies
            if self.spec.name == "sis":
                return sis_paper(u, self.x[rows], self.y[rows], self.center[rows],
                                 self.sigma[rows], self.sigma_c[rows], self.log_c[rows],
                                 self.log_h, self.const_jac[rows])
            return sie_paper(u, self.x[rows], self.y[rows], self.center[rows], self.sigma[rows],
                             self.sigma_c[rows], self.log_c[rows], self.log_h,
                             self.pairs[0][2], self.const_jac[rows], self.sigma_e)
        return self.generic(u, rows)

    def generic(self, u, rows):
        """Residuals and ``d res / d u``: the model, the chi^2 and the chain rule composed."""
        p, dp = self.to_physical(u, with_jac=True, rows=rows)
        _, (res, jsrc, _, _) = self.evaluate(p, rows)
        S, n = p.shape
        m = jsrc.shape[1]
        jac = np.zeros((S, res.shape[1], n))
        jac[:, :m] = jsrc @ dp
        isc = 1.0 / self.sigma_c[rows]
        jac[:, m, :] = isc[:, None] * dp[:, self.ic, :]
        jac[:, m + 1, :] = isc[:, None] * dp[:, self.ic + 1, :]
        if self.sigma_e is not None:
            jac[:, m + 2:m + 4] = dp[:, 1:3, :] / self.sigma_e
        return res, jac


def _run(prob, starts, max_iter, groups=None, prune=None):
    """LM from ``starts`` (R, n) physical; returns physical params, chi2, converged, iters."""
    out = levenberg_marquardt(prob, prob.to_internal(starts), max_iter=max_iter, ftol=FTOL,
                              groups=groups, prune=prune)
    return prob.to_physical(out.params), out.chi2, out.converged, out.n_iter


def _best_distinct(params, chi2, n_cfg, per, n_keep):
    """Row indices of the best ``n_keep`` distinct starts of every configuration.

    Greedy, best first: a start is kept if every parameter differs by more than 1e-3 from
    those of every start kept before it; duplicates of the best pad a configuration with
    fewer distinct starts.
    """
    chi2 = np.where(np.isfinite(chi2), chi2, np.inf).reshape(n_cfg, per)
    order = np.argsort(chi2, axis=1, kind="stable")
    p = params.reshape(n_cfg, per, -1)
    rows = np.empty((n_cfg, n_keep), dtype=int)
    for i in range(n_cfg):
        po = p[i, order[i]]
        # far[j][k]: starts j and k (in order of chi2) are distinct
        far = (np.abs(po[:, None] - po[None]).max(axis=2) > 1e-3).tolist()
        keep = [0]
        for j in range(1, per):
            if len(keep) == n_keep:
                break
            fj = far[j]
            if all(fj[k] for k in keep):
                keep.append(j)
        keep += [0] * (n_keep - len(keep))  # pad with duplicates: a rectangular batch
        rows[i] = i * per + order[i, keep]
    return rows


def _search(spec, x, y, center, sig, sigc, kind, starts, q_min, gamma_max, max_iter,
            n_keep=6, n_explore=8, sigma_e=None):
    """Multi-start search for N configurations; returns (N, n) best params and more."""
    if kind not in CHI2_KINDS:
        msg = f"chi2 must be one of {CHI2_KINDS}, got {kind!r}"
        raise ValueError(msg)
    n_cfg, per, _ = starts.shape
    cfg = np.repeat(np.arange(n_cfg), per)
    prob = SourcePlaneProblem(spec, x[cfg], y[cfg], center[cfg], sig[cfg], sigc[cfg], kind, q_min,
                    gamma_max, sigma_e)
    flat = starts.reshape(n_cfg * per, -1)
    n_iter = 0
    if per > n_keep:
        params, chi2, _, n_iter = _run(prob, flat, n_explore)
        rows = _best_distinct(params, chi2, n_cfg, per, n_keep)
        flat = params[rows.ravel()]
        prob = SourcePlaneProblem(spec,
                                  *(a[cfg[rows.ravel()]] for a in (x, y, center, sig, sigc)),
                                  kind, q_min, gamma_max, sigma_e)
        per = n_keep
    params, chi2, conv, it2 = _run(prob, flat, max_iter, np.repeat(np.arange(n_cfg), per),
                                   PRUNE)
    chi2 = np.where(np.isfinite(chi2), chi2, np.inf).reshape(n_cfg, per)
    order = np.argsort(chi2, axis=1, kind="stable")
    ranked = (order + per * np.arange(n_cfg)[:, None])
    return prob, params, conv, ranked, n_iter + it2


def _collect(spec, prob, params, conv, ranked, kind, err, n_starts, n_iter):
    best = ranked[:, 0]
    p = params[best]
    ev, (res, _, src, mu) = prob.evaluate(p, best)
    m = 2 * prob.x.shape[1]
    chi2_src = np.sum(res[:, :m] ** 2, axis=1)
    chi2_c = np.sum(res[:, m:m + 2] ** 2, axis=1)
    chi2_prior = np.sum(res[:, m + 2:] ** 2, axis=1)
    n = p.shape[0]
    if spec.name == "sis":
        theta_e, q, phi, center = p[:, 0], np.ones(n), np.zeros(n), p[:, 1:3]
        g1 = g2 = np.zeros(n)
    else:
        theta_e, center = p[:, 0], p[:, 3:5]
        q, phi = ellipticity_to_q_phi(p[:, 1], p[:, 2])
        g1, g2 = (p[:, 5], p[:, 6]) if spec.name == "sie_shear" else (np.zeros(n), np.zeros(n))
    bad = err != ""

    def masked(a):
        a = np.array(a, dtype=float)
        a[bad] = np.nan
        return a

    return LensFitBatch(
        model=spec.name, chi2_kind=kind, chi2=masked(chi2_src + chi2_c + chi2_prior),
        chi2_src=masked(chi2_src), chi2_c=masked(chi2_c), theta_e=masked(theta_e),
        q=masked(q), pa=masked(np.rad2deg(phi) % 180.0), center=masked(center),
        source=masked(src), source_positions=masked(ev.beta), magnification=masked(mu),
        gamma1=masked(g1), gamma2=masked(g2), converged=conv[best] & ~bad, params=masked(p),
        error=err, n_starts=n_starts, n_iter=n_iter, chi2_prior=masked(chi2_prior),
    )


# --- public API --------------------------------------------------------------------------


def fit_sie_batch(x, y, center, sigma_image=0.2, sigma_center=0.2, *, chi2="paper",
                  shear=False, q_min=0.2, gamma_max=0.3, max_iter=100, errors="raise"):
    """Fit an SIE (optionally + external shear) to each of N four-image configurations.

    Parameters
    ----------
    x, y : array_like, (N, 4)
        Image positions (arcsec, any common origin per configuration, x right, y up).
    center : array_like, (N, 2)
        Lens-light centroids ``x_c`` (arcsec, same frames).
    sigma_image : float or array_like, broadcastable to (N, 4)
        Image-position uncertainty ``sigma_image`` of Eq. (7) (arcsec).
    sigma_center : float or array_like, (N,)
        Lens-centre uncertainty ``sigma_c`` of Eq. (9) (arcsec).
    chi2 : {"paper", "tensor"}
        Source-plane chi^2 of Eqs. (7)-(8) (default) or with the full magnification
        tensor (Oguri 2010, appendix 2).
    shear : bool
        Add an external shear (two more parameters, |gamma| < ``gamma_max``).
    q_min : float
        Smallest allowed axis ratio of the mass.
    gamma_max : float
        Largest allowed external shear.
    max_iter : int
        Iteration limit of the converging stage of the solver.
    errors : {"raise", "mask"}
        On a configuration that cannot be fitted, raise ``ValueError`` or return NaNs
        and the reason in ``error``.

    Returns
    -------
    LensFitBatch
    """
    x, y, c, sig, sigc, err = _prepare(x, y, center, sigma_image, sigma_center, 4, "fit_sie",
                                       errors)
    if not 0.0 < q_min < 1.0:
        msg = f"fit_sie: q_min must be in (0, 1), got {q_min!r}"
        raise ValueError(msg)
    if shear and not gamma_max > 0.0:
        msg = f"fit_sie: gamma_max must be positive, got {gamma_max!r}"
        raise ValueError(msg)
    starts = sie_starts(x, y, c, q_min)
    spec = MODELS["sie"]
    prob, params, conv, ranked, n_iter = _search(spec, x, y, c, sig, sigc, chi2, starts,
                                                 q_min, gamma_max, max_iter)
    n_starts = starts.shape[1]
    if not shear:
        return _collect(spec, prob, params, conv, ranked, chi2, err, n_starts, n_iter)
    n = x.shape[0]
    base = params[ranked[:, :3]]  # (N, 3, 5) best SIE solutions
    ang = np.deg2rad([0.0, 45.0, 90.0, 135.0])
    g = 0.5 * gamma_max * np.column_stack([np.cos(2 * ang), np.sin(2 * ang)])
    s1 = np.concatenate([base, np.full((n, 3, 2), 1e-4)], axis=2)
    s2 = np.concatenate([np.repeat(starts[:, :1], 4, axis=1), np.broadcast_to(g, (n, 4, 2))],
                        axis=2)
    starts7 = np.concatenate([s1, s2], axis=1)
    spec7 = MODELS["sie_shear"]
    prob7, params7, conv7, ranked7, it7 = _search(spec7, x, y, c, sig, sigc, chi2, starts7,
                                                  q_min, gamma_max, max_iter, n_keep=7)
    return _collect(spec7, prob7, params7, conv7, ranked7, chi2, err,
                    n_starts + starts7.shape[1], n_iter + it7)


def fit_sis_batch(x, y, center, sigma_image=0.2, sigma_center=0.2, *, chi2="paper",
                  max_iter=100, errors="raise"):
    """Fit an SIS (theta_e and the centre) to each of N two-image configurations.

    Parameters are those of :func:`fit_sie_batch` with two images per configuration.

    Returns
    -------
    LensFitBatch
    """
    x, y, c, sig, sigc, err = _prepare(x, y, center, sigma_image, sigma_center, 2, "fit_sis",
                                       errors)
    spec = MODELS["sis"]
    starts = sis_starts(x, y, c)
    prob, params, conv, ranked, n_iter = _search(spec, x, y, c, sig, sigc, chi2, starts, 0.5,
                                                 0.1, max_iter, n_keep=starts.shape[1])
    return _collect(spec, prob, params, conv, ranked, chi2, err, starts.shape[1], n_iter)


def fit_sie_double_batch(x, y, center, sigma_image=0.2, sigma_center=0.2, *, sigma_e=0.3,
                         chi2="paper", q_min=0.2, max_iter=100, errors="raise"):
    """Fit an SIE with an ellipticity prior to each of N two-image configurations.

    Beyond the paper.  The SIS of a double puts the two images and the lens centre on one
    line; a real double is bent off it by the mass ellipticity and the environment.  An
    SIE has more parameters (five and the source) than a double has constraints (four and
    the centre prior), so its ellipticity ``(e1, e2)`` gets a Gaussian prior of width
    ``sigma_e`` per component, and ``chi2 = chi2_src + chi2_c + chi2_prior`` with
    ``chi2_prior = |e|^2 / sigma_e^2``.  At ``sigma_e -> 0`` it is the SIS fit.

    Parameters
    ----------
    x, y : array_like, (N, 2)
        Image positions (arcsec).
    center : array_like, (N, 2)
        Lens-light centroids (arcsec).
    sigma_image, sigma_center : float or array_like
        As in :func:`fit_sie_batch` (arcsec).
    sigma_e : float
        Width of the prior on each ellipticity component (dimensionless; the median
        ``e = (1 - q) / (1 + q)`` of lens galaxies, q ~ 0.7, is 0.18).
    chi2, q_min, max_iter, errors
        As in :func:`fit_sie_batch`.

    Returns
    -------
    LensFitBatch
        ``model`` is ``"sie"``; ``chi2_prior`` holds the prior term.
    """
    if not (np.isfinite(sigma_e) and sigma_e > 0):
        msg = f"fit_sie_double: sigma_e must be positive and finite, got {sigma_e!r}"
        raise ValueError(msg)
    x, y, c, sig, sigc, err = _prepare(x, y, center, sigma_image, sigma_center, 2,
                                       "fit_sie_double", errors)
    sis = sis_starts(x, y, c)  # (N, 3, 3): theta_e, xc, yc
    n, k = sis.shape[:2]
    axis = np.arctan2(y[:, 1] - y[:, 0], x[:, 1] - x[:, 0])
    # round, and e = 0.1 along and across the line of the images, from every SIS start
    e = [np.zeros((n, 2))] + [0.1 * np.column_stack([np.cos(2 * (axis + a)),
                                                     np.sin(2 * (axis + a))])
                              for a in (0.0, 0.5 * np.pi)]
    starts = np.concatenate([np.concatenate([sis[:, :, :1], np.repeat(ei[:, None], k, 1),
                                             sis[:, :, 1:]], axis=2) for ei in e], axis=1)
    spec = MODELS["sie"]
    prob, params, conv, ranked, n_iter = _search(spec, x, y, c, sig, sigc, chi2, starts, q_min,
                                                 0.1, max_iter, sigma_e=sigma_e)
    return _collect(spec, prob, params, conv, ranked, chi2, err, starts.shape[1], n_iter)


def _single(x, y, center, n, what):
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    if x.ndim != 1 or y.shape != x.shape:
        msg = f"{what}: x and y must be 1-D arrays of equal length, got shapes {x.shape}, {y.shape}"
        raise ValueError(msg)
    if x.size != n:
        msg = f"{what} needs exactly {n} image positions, got {x.size}"
        raise ValueError(msg)
    center = np.asarray(center, dtype=float).reshape(-1)
    if center.size != 2:
        msg = f"{what}: center must be two numbers (arcsec), got {center.tolist()}"
        raise ValueError(msg)
    return x[None], y[None], center[None]


def fit_sie(x, y, center, sigma_image=0.2, sigma_center=0.2, *, chi2="paper", shear=False,
            q_min=0.2, gamma_max=0.3, max_iter=100):
    """Fit an SIE (optionally with external shear) to a four-image configuration.

    Parameters
    ----------
    x, y : array_like, (4,)
        Image positions (arcsec, any common origin, x to the right, y up).
    center : array_like, (2,)
        Lens-light centroid ``x_c`` (arcsec, same frame).
    sigma_image : float or array_like
        Image-position uncertainty ``sigma_image`` of Eq. (7) (arcsec).
    sigma_center : float
        Lens-centre uncertainty ``sigma_c`` of Eq. (9) (arcsec).
    chi2 : {"paper", "tensor"}
        Source-plane chi^2 of Eqs. (7)-(8) (default) or with the full magnification
        tensor (Oguri 2010).
    shear : bool
        Add an external shear (two more parameters, |gamma| < ``gamma_max``).
    q_min, gamma_max, max_iter
        See :func:`fit_sie_batch`.

    Returns
    -------
    LensFit

    Raises
    ------
    ValueError
        For non-finite positions, a wrong number of images, coincident images or an
        image on the lens centre.

    Examples
    --------
    >>> fit = fit_sie([1.0, -1.0, 0.0, 0.0], [0.0, 0.0, 0.9, -0.9], [0.0, 0.0])
    >>> fit.chi2 < 1e-6
    True
    """
    x, y, c = _single(x, y, center, 4, "fit_sie")
    return fit_sie_batch(x, y, c, np.reshape(sigma_image, (1, -1)), sigma_center, chi2=chi2,
                         shear=shear, q_min=q_min, gamma_max=gamma_max, max_iter=max_iter)[0]


def fit_sis(x, y, center, sigma_image=0.2, sigma_center=0.2, *, chi2="paper", max_iter=100):
    """Fit an SIS to a two-image configuration (3 parameters: theta_e and the centre).

    Parameters are those of :func:`fit_sie` with two images; the SIS has q = 1.

    Returns
    -------
    LensFit
    """
    x, y, c = _single(x, y, center, 2, "fit_sis")
    return fit_sis_batch(x, y, c, np.reshape(sigma_image, (1, -1)), sigma_center, chi2=chi2,
                         max_iter=max_iter)[0]
