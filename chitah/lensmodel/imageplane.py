"""Image-plane refinement of a source-plane fit (beyond the paper).

The source-plane chi^2 of Eqs. (7)-(8) is a linearisation around the images.  It fails
for configurations near an Einstein ring: points anywhere on a circle of radius theta_e
map to nearly one source, so four blobs on a residual ring "fit".  The image-plane
chi^2 asks the real question: does the model, with one source, put images where they
are observed?  ``refine_image_plane`` minimises

    chi2_img = sum_k |theta_hat_k - theta_k|^2 / sigma_image^2 + chi2_c,

where ``theta_hat_k`` is the model image of the source found by Newton's method from the
observed image ``theta_k``, over the lens parameters and the source position, starting
from the source-plane solution.  Its Jacobian is exact: from ``beta(theta_hat; p) =
beta_s``, ``d theta_hat = A^-1 (d beta_s - d beta / d p dp)``.  Two observed images that
lead to the same model image, or an image Newton cannot reach, make the fit fail (inf).
Finally the full lens equation is solved once to count the model's images.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .batch import MODELS, ellipticity_to_q_phi
from .fit import SourcePlaneProblem
from .lm import levenberg_marquardt
from .solve import solve_lens_equation, solve_lens_equations

__all__ = ["ImagePlaneFit", "refine_image_plane"]

_NEWTON = 12
_NEWTON_TOL = 1e-9
_MAX_JUMP = 0.5  # arcsec: a model image farther than this from its observed one is lost


@dataclass(frozen=True)
class ImagePlaneFit:
    """Image-plane fits of N configurations (arrays over configurations)."""

    chi2: np.ndarray          # chi2_img + chi2_c (+ a prior; inf where the fit failed)
    chi2_image: np.ndarray
    chi2_c: np.ndarray
    params: np.ndarray        # (N, n) lens parameters of chitah.lensmodel.batch
    source: np.ndarray        # (N, 2)
    model_x: np.ndarray       # (N, K) predicted image positions
    model_y: np.ndarray
    n_images: np.ndarray      # number of images the model has (full solve)
    magnification: np.ndarray  # (N, K) signed magnification at the model images


def _newton(spec, p, src, x, y, n_iter, max_step):
    """Damped Newton steps towards beta(theta) = src; converged entries are frozen, so
    every row's result is independent of the rest of the batch."""
    active = np.ones(x.shape, dtype=bool)
    for _ in range(n_iter):
        # the source positions and Hessian of spec.evaluate(p, x, y, True), bit for bit
        beta, h = spec.mapping(p, x, y)
        fx = beta[..., 0] - src[:, :1]
        fy = beta[..., 1] - src[:, 1:]
        a11, a22, a12 = 1 - h[..., 0], 1 - h[..., 1], -h[..., 2]
        det = a11 * a22 - a12 * a12
        det = np.where(np.abs(det) < 1e-12, 1e-12, det)
        dx = -(a22 * fx - a12 * fy) / det
        dy = -(-a12 * fx + a11 * fy) / det
        step = np.hypot(dx, dy)
        lim = np.where(active, np.minimum(1.0, max_step / np.maximum(step, 1e-300)), 0.0)
        x, y = x + lim * dx, y + lim * dy
        active &= step >= _NEWTON_TOL
        if not active.any():
            break
    return x, y


def _duplicates(x, y):
    """(S, K) mask of model images shared by two observed images."""
    k = x.shape[1]
    dup = np.zeros(x.shape, dtype=bool)
    for i in range(k):
        for j in range(i + 1, k):
            same = np.hypot(x[:, i] - x[:, j], y[:, i] - y[:, j]) < 1e-4
            dup[:, i] |= same
            dup[:, j] |= same
    return dup


def _all_images(spec, p, src, cache=None):
    """Every model image of one source (full solve); p is one parameter vector.  With
    ``cache`` (a dict) a lens and source solved before are not solved again (the fit's
    last step, its final images and their count often ask for the same)."""
    if cache is not None:
        key = (p.tobytes(), np.asarray(src).tobytes())
        if key not in cache:
            cache[key] = _all_images(spec, p, src)
        return cache[key]
    if spec.name == "sis":
        te, c = p[0], p[1:3]
        d = src - c
        r = np.hypot(*d)
        u = d / r if r > 0 else np.array([1.0, 0.0])
        pts = [c + (r + te) * u] + ([c + (r - te) * u] if r < te else [])
        return np.array([q[0] for q in pts]), np.array([q[1] for q in pts])
    q, phi = ellipticity_to_q_phi(p[1], p[2])
    g = p[5:7] if spec.name == "sie_shear" else (0.0, 0.0)
    im = solve_lens_equation(src[0], src[1], p[0], q, phi, p[3:5], *g)
    return im.x, im.y


def _all_images_rows(spec, p, src, cache=None):
    """:func:`_all_images` of every row of ``p`` and ``src`` (a list), with the lenses and
    sources not in ``cache`` solved together (:func:`chitah.lensmodel.solve.
    solve_lens_equations`: the same images, bit for bit, as one by one)."""
    keys = [(p[i].tobytes(), np.asarray(src[i]).tobytes()) for i in range(p.shape[0])]
    known = {} if cache is None else cache
    if spec.name == "sis":
        return [_all_images(spec, p[i], src[i], cache) for i in range(p.shape[0])]
    todo = {}
    for i, key in enumerate(keys):
        if key not in known and key not in todo:
            todo[key] = i
    if todo:
        rows = list(todo.values())
        qphi = [ellipticity_to_q_phi(p[i][1], p[i][2]) for i in rows]
        shear = spec.name == "sie_shear"
        ims = solve_lens_equations(
            [src[i][0] for i in rows], [src[i][1] for i in rows], [p[i][0] for i in rows],
            [v[0] for v in qphi], [v[1] for v in qphi], [p[i][3] for i in rows],
            [p[i][4] for i in rows], [p[i][5] for i in rows] if shear else None,
            [p[i][6] for i in rows] if shear else None)
        solved = {key: (im.x, im.y) for key, im in zip(todo, ims, strict=True)}
        if cache is not None:
            cache.update(solved)
    else:
        solved = {}
    return [known[key] if key in known else solved[key] for key in keys]


def _images(spec, p, src, x0, y0, start=None, cache=None):
    """The model images of ``src`` that belong to the observed images ``x0, y0``.

    Newton's method from ``start`` (the model images of the last evaluation, else the
    observed positions) finds each one.  Where two observed images reach the same model
    image (a fold pair near the critical curve), all model images are found by the full
    solver and assigned to the observed ones by least total distance.
    """
    sx, sy = (x0, y0) if start is None else start
    x, y = _newton(spec, p, src, sx.copy(), sy.copy(), _NEWTON, 0.2)
    dup = _duplicates(x, y)
    shared = np.flatnonzero(dup.any(axis=1))
    for i, (ax, ay) in zip(shared, _all_images_rows(spec, p[shared], src[shared], cache),
                           strict=True):
        if ax.size >= x.shape[1]:
            cost = (x0[i][:, None] - ax[None]) ** 2 + (y0[i][:, None] - ay[None]) ** 2
            from scipy.optimize import linear_sum_assignment  # 0.4 s of start-up

            rows, cols = linear_sum_assignment(cost)
            x[i, rows], y[i, rows] = ax[cols], ay[cols]
    ev = spec.evaluate(p, x, y, True)
    res = np.hypot(ev.beta[..., 0] - src[:, :1], ev.beta[..., 1] - src[:, 1:])
    ok = (res < 1e-6) & (np.hypot(x - x0, y - y0) < _MAX_JUMP) & ~_duplicates(x, y)
    return x, y, ok, ev


class _ImagePlaneProblem:
    """Residuals of the image-plane chi^2; lens parameters in the bounded coordinates of
    the source-plane fitter, the source position as it is."""

    def __init__(self, spec, x, y, center, sigma, sigma_c, q_min, gamma_max, sigma_e=None):
        self.spec, self.x, self.y, self.c = spec, x, y, center
        self.sigma, self.sigma_c, self.sigma_e = sigma, sigma_c, sigma_e
        self.n = spec.n_params
        self.mapping = SourcePlaneProblem(spec, x, y, center, sigma, sigma_c, "paper", q_min,
                                          gamma_max)
        # model images of the last good evaluation of every row: Newton starts there
        self.track_x, self.track_y = x.copy(), y.copy()
        self.solved = {}  # full solves of the lens equation (_all_images)

    def physical(self, u, rows=slice(None)):
        return self.mapping.to_physical(u[:, : self.n], rows=rows), u[:, self.n:]

    def __call__(self, u, rows):
        p, dp = self.mapping.to_physical(u[:, : self.n], with_jac=True, rows=rows)
        src = u[:, self.n:]
        x0, y0 = self.x[rows], self.y[rows]
        x, y, ok, ev = _images(self.spec, p, src, x0, y0,
                               (self.track_x[rows], self.track_y[rows]), self.solved)
        good = ok.all(axis=1)
        rg = np.asarray(rows)[good]
        self.track_x[rg], self.track_y[rg] = x[good], y[good]
        sig = self.sigma[rows]
        S, K = x.shape
        rx, ry = (x - x0) / sig, (y - y0) / sig
        ic = self.spec.center_index
        rc = (p[:, ic:ic + 2] - self.c[rows]) / self.sigma_c[rows][:, None]
        parts = [np.stack([rx, ry], -1).reshape(S, 2 * K), rc]
        if self.sigma_e is not None:
            parts.append(p[:, 1:3] / self.sigma_e)
        res = np.concatenate(parts, axis=1)
        res[~np.repeat(ok, 2, axis=1).all(axis=1)] = np.inf
        h = ev.hess
        a11, a22, a12 = 1 - h[..., 0], 1 - h[..., 1], -h[..., 2]
        det = a11 * a22 - a12 * a12
        minv = np.stack([np.stack([a22, -a12], -1), np.stack([-a12, a11], -1)], -2) / \
            det[..., None, None]
        # d theta = A^-1 (d beta_s - d beta/dp dp)
        rhs = np.concatenate([-ev.dbeta, np.broadcast_to(np.eye(2), (S, K, 2, 2))], axis=-1)
        dth = minv @ rhs / sig[..., None, None]
        jac = np.zeros((S, res.shape[1], u.shape[1]))
        jac[:, : 2 * K] = dth.reshape(S, 2 * K, -1)
        jac[:, 2 * K, ic] = jac[:, 2 * K + 1, ic + 1] = 1.0 / self.sigma_c[rows]
        if self.sigma_e is not None:
            jac[:, 2 * K + 2, 1] = jac[:, 2 * K + 3, 2] = 1.0 / self.sigma_e
        jac[:, :, : self.n] = jac[:, :, : self.n] @ dp
        return np.where(np.isfinite(res), res, 1e150), jac


def refine_image_plane(model, x, y, center, params, source, sigma_image=0.2, sigma_center=0.2,
                       *, q_min=0.2, gamma_max=0.3, max_iter=30, sigma_e=None,
                       max_images=None):
    """Refine source-plane fits in the image plane.

    Parameters
    ----------
    model : {"sis", "sie", "sie_shear"}
    x, y : ndarray, (N, K)
        Observed image positions (arcsec).
    center : ndarray, (N, 2)
        Lens-light centroids.
    params : ndarray, (N, n)
        Starting lens parameters (the source-plane fit's ``params``).
    source : ndarray, (N, 2)
        Starting source positions.
    sigma_image, sigma_center : float or ndarray
    q_min, gamma_max : float
        Bounds, as in the source-plane fit.
    max_iter : int
    sigma_e : float, optional
        Width of a Gaussian prior on each ellipticity component (the SIE of
        :func:`chitah.lensmodel.fit.fit_sie_double_batch`); its term is part of ``chi2``.
    max_images : int, optional
        A model with more images than this fails (inf): an SIE double whose source lies
        inside the caustic would be a quad.

    Returns
    -------
    ImagePlaneFit
    """
    spec = MODELS[model]
    x, y = np.atleast_2d(x).astype(float), np.atleast_2d(y).astype(float)
    n = x.shape[0]
    center = np.reshape(np.asarray(center, dtype=float), (n, 2))
    sig = np.broadcast_to(np.asarray(sigma_image, dtype=float), x.shape).copy()
    sigc = np.broadcast_to(np.asarray(sigma_center, dtype=float), (n,)).copy()
    # starts: the source-plane solution, and its source pulled half-way and fully onto
    # the lens centre (near a fold the source-plane source can sit just outside the
    # caustic, where two observed images would share one model image)
    params = np.reshape(np.asarray(params, dtype=float), (n, -1))
    source = np.reshape(np.asarray(source, dtype=float), (n, 2))
    ic = spec.center_index
    mass = params[:, ic:ic + 2]
    starts = [source, mass + 0.5 * (source - mass), mass + 0.1 * (source - mass)]
    m = len(starts)
    x4, y4, c4, s4, sc4, p4 = (np.repeat(a, m, axis=0) for a in (x, y, center, sig, sigc, params))
    prob = _ImagePlaneProblem(spec, x4, y4, c4, s4, sc4, q_min, gamma_max, sigma_e)
    u0 = np.column_stack([prob.mapping.to_internal(p4),
                          np.stack(starts, axis=1).reshape(n * m, 2)])
    out = levenberg_marquardt(prob, u0, max_iter=max_iter, ftol=1e-8)
    p_all, src_all = prob.physical(out.params)
    f_all = np.where(np.isfinite(out.chi2) & (out.chi2 < 1e100), out.chi2, np.inf)
    best = np.argmin(f_all.reshape(n, m), axis=1) + m * np.arange(n)
    p, src = p_all[best], src_all[best]
    mx, my, ok, ev = _images(spec, p, src, x, y, cache=prob.solved)
    mu = 1.0 / np.where(np.abs(ev.det) > 1e-12, ev.det, 1e-12)
    chi2_c = np.sum(((p[:, ic:ic + 2] - center) / sigc[:, None]) ** 2, axis=1)
    chi2_img = np.sum(((mx - x) ** 2 + (my - y) ** 2) / sig**2, axis=1)
    good = ok.all(axis=1) & np.isfinite(f_all[best])
    n_img = np.zeros(n, dtype=int)
    counted = np.flatnonzero(good)
    for i, (ax, _) in zip(counted, _all_images_rows(spec, p[counted], src[counted], prob.solved),
                          strict=True):
        n_img[i] = ax.size
    good &= n_img >= x.shape[1]  # the model must have an image for every observed one
    if max_images is not None:
        good &= n_img <= max_images
    chi2_img = np.where(good, chi2_img, np.inf)
    chi2_prior = 0.0 if sigma_e is None else np.sum((p[:, 1:3] / sigma_e) ** 2, axis=1)
    return ImagePlaneFit(chi2_img + chi2_c + chi2_prior, chi2_img, chi2_c, p, src, mx, my,
                         n_img, mu)
