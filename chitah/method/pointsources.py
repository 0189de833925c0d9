"""Least-squares fit of N PSF-smeared point sources to an image (Section 2.2).

The model is ``sum_i f_i P(x - x_i, y - y_i)`` with ``P`` the (matched) PSF stamp shifted
by Fourier interpolation (exact for band-limited stamps, with analytic position
derivatives).  Positions are fitted by Levenberg-Marquardt; after every step the fluxes
are re-solved by linear weighted least squares, so they are always optimal for the
positions.  Starting positions come from a CLEAN-like search of the matched-filtered
residual.  Weights are inverse variances when given and uniform (the paper) otherwise;
masked pixels have zero weight.

Pixel coordinates: ``x`` is the column and ``y`` the row of a pixel centre.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import fft as sfft

from .fftconv import fftconvolve, fftconvolve_kept

__all__ = ["PointSources", "ShiftedPSF", "clean_peaks", "extended_fraction", "fifth_source",
           "fit_point_sources", "forced_fluxes", "lens_templates", "point_model",
           "refit_off_centre", "refit_with_nuisance"]


def _scipy_irfft2(phase, s):
    return sfft.irfft2(phase, s=s)


def _direct_irfft2():
    """``scipy.fft.irfft2(phase, s=s)`` of a C-contiguous complex (m, k, s[1] // 2 + 1)
    array by the pocketfft call that it makes itself, without its dispatch and argument
    checks (a third of its time on the stamps here); None unless that call exists and
    gives the same values, bit for bit, on a test array."""
    try:
        from scipy.fft._pocketfft import pypocketfft as pf
    except ImportError:  # pragma: no cover - another scipy layout
        return None

    def irfft2(phase, s):
        # the arguments of scipy.fft's c2rn: the last two axes, backward transform, norm
        # 1/n, no output array, one worker (the stamps are small)
        return pf.c2r(phase, (phase.ndim - 2, phase.ndim - 1), s[1], False, 2, None, 1)

    rng = np.random.default_rng(0)
    for m, k in ((1, 9), (3, 45), (5, 27)):
        test = rng.normal(size=(m, k, k // 2 + 1)) + 1j * rng.normal(size=(m, k, k // 2 + 1))
        try:
            if not np.array_equal(irfft2(test, (k, k)), _scipy_irfft2(test, (k, k))):
                return None
        except Exception:  # any failure: use the public function
            return None
    return irfft2


def _irfft2(phase, s):
    """Real stamps ``(m, *s)`` from their half spectra ``phase`` (``scipy.fft.irfft2``)."""
    return _scipy_irfft2(phase, s) if _IRFFT2 is None else _IRFFT2(phase, s)


def _odd_fast_size(n):
    """Smallest odd integer >= n whose prime factors are 3 and 5."""
    m = n + (n % 2 == 0)
    while True:
        k = m
        for p in (3, 5):
            while k % p == 0:
                k //= p
        if k == 1:
            return m
        m += 2


_IRFFT2 = _direct_irfft2()


class ShiftedPSF:
    """A PSF stamp that can be rendered at sub-pixel positions with its derivatives.

    Parameters
    ----------
    psf : ndarray
        Odd-sided stamp, centred.
    pad : int
        Least zero padding (pixels) around the stamp before the Fourier shift, so that
        sub-pixel shifts do not wrap the wings around; the padded side is rounded up to an
        odd size with prime factors 3 and 5 (fast transforms, no Nyquist row).
    """

    def __init__(self, psf, pad=1):
        psf = np.asarray(psf, dtype=float)
        if psf.ndim != 2 or psf.shape[0] != psf.shape[1] or psf.shape[0] % 2 == 0:
            msg = f"point-source PSF must be square with odd sides, got {psf.shape}"
            raise ValueError(msg)
        self.size = _odd_fast_size(psf.shape[0] + 2 * pad)
        off = (self.size - psf.shape[0]) // 2
        stamp = np.zeros((self.size, self.size))
        stamp[off:off + psf.shape[0], off:off + psf.shape[1]] = psf
        self.half = self.size // 2
        self.fhat = sfft.rfft2(np.fft.ifftshift(stamp))
        self.ky = np.fft.fftfreq(self.size)[:, None]
        self.kx = np.fft.rfftfreq(self.size)[None, :]
        # the factors -2 pi i k of the shift theorem and of the derivatives, computed once
        # (the same products as ``-2j * np.pi * self.kx * ...`` left to right: the same bits)
        self._ikx = -2j * np.pi * self.kx
        self._iky = -2j * np.pi * self.ky
        self._s = (self.size, self.size)
        self.stamp = psf
        # for CLEAN: the matched filter and the PSF's autocorrelation
        self.flip = psf[::-1, ::-1]
        self.auto = fftconvolve(psf, self.flip, mode="full")
        self.norm = float(np.sum(psf**2))
        self.flip2 = self.flip**2
        self._spectra = {}  # of flip and flip2, by transform shape (fftconvolve_kept)

    def matched(self, image, squared=False):
        """``fftconvolve(image, flip (or flip**2), mode="same")``, bit for bit, the
        filter's spectrum computed once per image shape."""
        kernel, key = (self.flip2, 2) if squared else (self.flip, 1)
        return fftconvolve_kept(image, kernel, self._spectra, key)

    def render(self, dx, dy, derivatives=False):
        """Stamps of the PSF shifted by sub-pixel ``(dx, dy)`` (arrays of length n).

        Returns ``(n, size, size)`` values, and with ``derivatives`` also their
        derivatives with respect to the source ``x`` and ``y``.  The PSF centre sits at
        pixel ``(half + dy, half + dx)`` of each stamp.
        """
        phase = self._phase(dx, dy)
        if derivatives:
            phase = np.concatenate([phase, self._ikx * phase, self._iky * phase])
        out = _irfft2(phase, self._s)
        if not derivatives:
            return out
        n = out.shape[0] // 3
        return out[:n], out[n:2 * n], out[2 * n:]

    def render_derivatives(self, dx, dy):
        """The derivatives of :meth:`render` with respect to the source ``x`` and ``y``
        alone: the same values, bit for bit, as ``render(dx, dy, True)[1:]`` (every stamp
        is transformed on its own), for a caller that has the stamps already."""
        return self._derivatives(self._phase(dx, dy))

    def _derivatives(self, phase):
        # the stamps' x and y derivatives from their phases (of :meth:`_phase`)
        out = _irfft2(self._derivative_phases(phase), self._s)
        n = out.shape[0] // 2
        return out[:n], out[n:]

    def _derivative_phases(self, phase):
        # np.concatenate([ikx * phase, iky * phase]), the products made in place
        n = phase.shape[0]
        out = np.empty((2 * n, *phase.shape[1:]), dtype=complex)
        np.multiply(self._ikx, phase, out=out[:n])
        np.multiply(self._iky, phase, out=out[n:])
        return out

    def _phase(self, dx, dy):
        # shift by half + (dx, dy): the stamp's centre lands on pixel (half + dy, half + dx)
        # (the transform holds the PSF centred on pixel 0); the shift theorem, separably
        dx = np.asarray(dx, dtype=float)[:, None, None] + self.half
        dy = np.asarray(dy, dtype=float)[:, None, None] + self.half
        ex, ey = np.exp(self._ikx * dx), np.exp(self._iky * dy)
        out = np.multiply(ex, ey)
        return np.multiply(self.fhat, out, out=out)  # fhat * (ex * ey), in place


def _place(stamps, iy, ix, shape, half):
    """Add stamps centred at integer pixels (iy, ix) into (n, ny, nx) frames."""
    n = stamps.shape[0]
    ny, nx = shape
    out = np.zeros((n, ny, nx))
    size = stamps.shape[-1]
    for k, (y0, x0) in enumerate(zip((iy - half).tolist(), (ix - half).tolist(), strict=True)):
        ya, xa = max(y0, 0), max(x0, 0)
        yb, xb = min(y0 + size, ny), min(x0 + size, nx)
        if ya < yb and xa < xb:
            out[k, ya:yb, xa:xb] = stamps[k, ya - y0:yb - y0, xa - x0:xb - x0]
    return out


def _combine(amp, basis):
    """``np.tensordot(amp, basis, axes=1)`` for a (m,) ``amp`` and (m, ny, nx) ``basis``:
    the product it makes (a (1, m) by (m, ny * nx) ``np.dot``), without its set-up."""
    return np.dot(amp.reshape(1, -1), basis.reshape(basis.shape[0], -1)).reshape(
        basis.shape[1:])


#: The last few unit-flux bases (psf_basis without derivatives) by PSF and positions: a
#: fit's final stamps are asked for again by its flux errors and by the checks.
_BASES = {}
_N_BASES = 8


def _remember(psf, x, y, shape, basis):
    key = (id(psf), x.tobytes(), y.tobytes(), tuple(shape))
    basis.flags.writeable = False
    _BASES[key] = (psf, basis)
    while len(_BASES) > _N_BASES:
        del _BASES[next(iter(_BASES))]


def _recall(psf, x, y, shape):
    hit = _BASES.get((id(psf), x.tobytes(), y.tobytes(), tuple(shape)))
    return hit[1] if hit is not None and hit[0] is psf else None


def psf_basis(psf, x, y, shape, derivatives):
    """Unit-flux PSF images at sources ``x, y`` (pixels) on an image of ``shape``.

    Parameters
    ----------
    psf : ShiftedPSF
    x, y : ndarray, (n,)
        Source positions (pixels: column, row).
    shape : tuple of int
        (ny, nx) of the image.
    derivatives : bool
        Also the derivatives with respect to x and y.

    Returns
    -------
    ndarray, (n, ny, nx), or a tuple of three
        The images (and their x and y derivatives, per pixel).
    """
    ix, iy = np.rint(x).astype(int), np.rint(y).astype(int)
    if not derivatives:
        x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
        basis = _recall(psf, x, y, shape)
        if basis is None:
            basis = _place(psf.render(x - ix, y - iy), iy, ix, shape, psf.half)
            _remember(psf, x, y, shape, basis)
        return basis
    v, dvx, dvy = psf.render(x - ix, y - iy, derivatives=True)
    return tuple(_place(s, iy, ix, shape, psf.half) for s in (v, dvx, dvy))


def _derivative_basis(psf, x, y, shape):
    """The x and y derivatives of :func:`psf_basis` alone (the same values)."""
    ix, iy = np.rint(x).astype(int), np.rint(y).astype(int)
    return tuple(_place(s, iy, ix, shape, psf.half)
                 for s in psf.render_derivatives(x - ix, y - iy))


def _weights(image, weights):
    """Pixel weights: ``weights`` (uniform when None), 0 where it or the image is not
    finite, never negative."""
    w = np.ones_like(image) if weights is None else np.where(np.isfinite(weights), weights, 0.0)
    return np.where(np.isfinite(image), np.clip(w, 0.0, None), 0.0)


_EYES = {}


def _fluxes(basis, data, w):
    """Weighted linear least-squares fluxes for a (n, ny, nx) basis."""
    b = basis.reshape(basis.shape[0], -1)
    bw = b * w
    a = bw @ b.T
    rhs = bw @ data
    m = a.shape[0]
    eye = _EYES.get(m)
    if eye is None:
        eye = _EYES[m] = np.eye(m)
        eye.flags.writeable = False
    try:
        return np.linalg.solve(a + 1e-12 * a.trace() * eye, rhs)
    except np.linalg.LinAlgError:
        return np.linalg.lstsq(a, rhs, rcond=None)[0]


def _add_box(target, box, iy, ix, scale):
    """``target[iy + u, ix + v] += scale * box[h + u, h + v]`` where it overlaps."""
    h = box.shape[0] // 2
    ny, nx = target.shape
    ya, yb, xa, xb = max(iy - h, 0), min(iy + h + 1, ny), max(ix - h, 0), min(ix + h + 1, nx)
    target[ya:yb, xa:xb] += scale * box[ya - iy + h:yb - iy + h, xa - ix + h:xb - ix + h]


def clean_peaks(image, psf, n, *, weights=None, min_separation=1.0):
    """Starting positions of n point sources by CLEAN on the matched-filtered image.

    The brightest peak of the PSF-matched-filtered residual is taken, a PSF with the flux
    implied by the filter peak is subtracted there (in the filtered image: the PSF's
    autocorrelation), and the search repeats.  Returns ``(x, y)`` pixel arrays of length
    n; a pixel is never picked twice (``min_separation`` pixels apart).  ``psf`` is a
    stamp or a :class:`ShiftedPSF`.
    """
    image = np.asarray(image, dtype=float)
    psf = psf if isinstance(psf, ShiftedPSF) else ShiftedPSF(psf)
    w = np.ones_like(image) if weights is None else weights
    filt = psf.matched(np.where(w > 0, image, 0.0))
    auto, norm = psf.auto, psf.norm
    taken = np.zeros(image.shape, dtype=bool)
    yy, xx = np.indices(image.shape)
    xs, ys = [], []
    for _ in range(n):
        iy, ix = np.unravel_index(int(np.argmax(np.where(taken, -np.inf, filt))), filt.shape)
        xs.append(ix)
        ys.append(iy)
        _add_box(filt, auto, iy, ix, -filt[iy, ix] / norm)
        taken |= (yy - iy) ** 2 + (xx - ix) ** 2 < min_separation**2
    return np.array(xs, dtype=float), np.array(ys, dtype=float)


@dataclass(frozen=True)
class PointSources:
    """Fitted point sources.

    Attributes
    ----------
    x, y : ndarray
        Positions (pixels: column, row).
    flux : ndarray
        Brightnesses (image units times pixels: the PSF sums to one).
    chi2 : float
        Weighted sum of squared residuals (uniform weights: in image units squared).
    model : ndarray
        The model image.
    n_iter : int
    converged : bool
    flux_err : ndarray or None
        1-sigma flux uncertainties at the fitted positions, scaled by the reduced chi^2
        of the fit (so right also with uniform weights).
    snr : ndarray
        ``flux / flux_err`` (property).
    """

    x: np.ndarray
    y: np.ndarray
    flux: np.ndarray
    chi2: float
    model: np.ndarray
    n_iter: int
    converged: bool
    flux_err: np.ndarray | None = None

    @property
    def snr(self):
        """Flux signal-to-noise ratios (0 where the error is not positive, NaN without
        errors)."""
        if self.flux_err is None:
            return np.full(np.shape(self.flux), np.nan)
        return self.flux / np.where(self.flux_err > 0, self.flux_err, np.inf)


def _with_errors(ps, psf, data, w):
    """``ps`` with ``flux_err`` from the weighted normal matrix at its positions."""
    basis = psf_basis(psf, ps.x, ps.y, data.shape, False).reshape(ps.x.size, -1)
    wf = w.ravel()
    a = (basis * wf) @ basis.T
    r = (data - ps.model).ravel()
    dof = max(int(np.count_nonzero(wf)) - 3 * ps.x.size, 1)
    s2 = float(np.sum(wf * r * r)) / dof
    try:
        err = np.sqrt(np.clip(np.diag(np.linalg.inv(a)), 0.0, None) * s2)
    except np.linalg.LinAlgError:
        err = np.full(ps.x.size, np.inf)
    return PointSources(ps.x, ps.y, ps.flux, ps.chi2, ps.model, ps.n_iter, ps.converged, err)


def fit_point_sources(image, psf, n_sources=4, *, weights=None, init=None, max_iter=15,
                      ftol=1e-5, min_separation=None, max_reseed=2, templates=None,
                      template_exclusion=None, template_rounds=1, plain=None):
    """Fit ``n_sources`` PSF-smeared point sources to an image.

    Parameters
    ----------
    image : ndarray, (ny, nx)
        The quasar image ``Q`` (non-finite pixels are masked).
    psf : ndarray or ShiftedPSF
        The PSF of the image (odd, centred, unit sum).
    n_sources : int
        Number of point sources (the paper: 4).
    weights : ndarray, optional
        Inverse variances (0 = masked); uniform when omitted (Eq. 5 of the paper).
    init : (ndarray, ndarray), optional
        Starting ``(x, y)`` (pixels); by default :func:`clean_peaks`.
    max_iter : int
        Iteration limit of one fit.
    ftol : float
        Relative chi^2 change that ends a fit.
    min_separation : float, optional
        Two sources that end closer than this (pixels) describe one image: they are
        merged and the freed source is restarted at the brightest remaining peak of the
        residual, up to ``max_reseed`` times.  None disables this.
    max_reseed : int
        Limit of merge-and-restart rounds.
    templates : ndarray, (m, ny, nx), optional
        Fixed images fitted linearly together with the point sources (with free, possibly
        negative amplitudes), e.g. the lens-light residual shapes of
        :func:`lens_templates`; they are part of ``model`` but not of ``flux``.
    template_exclusion : float, optional
        Fit the template amplitudes only on pixels farther than this (pixels) from every
        point source, then the point sources on the image minus the templates, and
        repeat ``template_rounds`` times (the first fit has no templates).  Keeps compact
        images from being absorbed by the smooth templates.  None: fit both jointly.
    template_rounds : int
    plain : PointSources, optional
        With ``template_exclusion``: the fit of the same image without templates (this
        function's result with the same arguments but ``templates``), where the caller
        has it already: the first round starts from it instead of fitting it again.

    Returns
    -------
    PointSources
    """
    image = np.asarray(image, dtype=float)
    psf = psf if isinstance(psf, ShiftedPSF) else ShiftedPSF(psf)
    good = np.isfinite(image)
    w = _weights(image, weights)
    data = np.where(good, image, 0.0)
    if not np.any(w > 0):
        msg = "fit_point_sources: every pixel is masked"
        raise ValueError(msg)
    tpl = None if templates is None else np.asarray(templates, dtype=float).reshape(
        -1, *image.shape)
    if tpl is not None and template_exclusion is not None:
        ps = _fit_excluding(image, psf, n_sources, w, data, tpl, template_exclusion,
                            template_rounds, plain, init=init, max_iter=max_iter, ftol=ftol,
                            min_separation=min_separation, max_reseed=max_reseed)
        return _with_errors(ps, psf, data, w)
    if init is None:
        start = data
        if tpl is not None and tpl.size:
            coef = _fluxes(tpl, data.ravel(), w.ravel())
            start = data - np.tensordot(coef, tpl, axes=1)
        x, y = clean_peaks(start, psf, n_sources, weights=w, min_separation=min_separation or 1.0)
    else:
        x, y = (np.asarray(a, dtype=float).copy() for a in init)
    out = _fit(data, w, psf, x, y, max_iter, ftol, tpl)
    total_iter = out.n_iter
    for _ in range(max_reseed if min_separation else 0):
        pair = _closest_pair(out.x, out.y, min_separation)
        if pair is None:
            break
        i, j = pair
        x, y = out.x.copy(), out.y.copy()
        fi, fj = abs(out.flux[i]), abs(out.flux[j])
        wsum = max(fi + fj, 1e-300)
        x[i], y[i] = (fi * x[i] + fj * x[j]) / wsum, (fi * y[i] + fj * y[j]) / wsum
        keep = np.arange(x.size) != j
        xr, yr = _residual_peak(data - out.model, w, psf, x[keep], y[keep], min_separation)
        x[j], y[j] = xr, yr
        out = _fit(data, w, psf, x, y, max_iter, ftol, tpl)
        total_iter += out.n_iter
    return _with_errors(PointSources(out.x, out.y, out.flux, out.chi2, out.model, total_iter,
                                     out.converged), psf, data, w)


def forced_fluxes(image, psf, x, y, weights=None):
    """Weighted least-squares fluxes of point sources at fixed positions.

    Parameters
    ----------
    image : ndarray, (ny, nx)
        Non-finite pixels are masked.
    psf : ndarray or ShiftedPSF
    x, y : array_like
        Positions (pixels: column, row).
    weights : ndarray, optional
        Inverse variances (0 = masked); uniform when omitted.

    Returns
    -------
    ndarray
        Fluxes (image units times pixels).
    """
    image = np.asarray(image, dtype=float)
    psf = psf if isinstance(psf, ShiftedPSF) else ShiftedPSF(psf)
    w = _weights(image, weights)
    x, y = np.atleast_1d(np.asarray(x, dtype=float)), np.atleast_1d(np.asarray(y, dtype=float))
    basis = psf_basis(psf, x, y, image.shape, False)
    return _fluxes(basis, np.where(w > 0, image, 0.0).ravel(), w.ravel())


def extended_fraction(residual, weights, x, y, flux, x0, y0, fwhm, *, n_sigma=2.0):
    """Flux the point sources leave unexplained around a lens, over their flux.

    The residual (quasar image minus the point-source fit) is summed in a disc about the
    lens centre of radius the farthest image's distance plus 1.5 PSF FWHM.  A lensed
    quasar's light is point-like; a star-forming ring, spiral arms or a colour gradient
    that the point sources took for images leave extended flux there.

    Parameters
    ----------
    residual : ndarray, (ny, nx)
        Quasar image minus the point-source model (image units).
    weights : ndarray, (ny, nx)
        Inverse variances; 0 marks a masked pixel.
    x, y, flux : array_like
        Positions (pixels: column, row) and fluxes of the images.
    x0, y0 : float
        Lens centre (pixels).
    fwhm : float
        PSF FWHM (pixels).
    n_sigma : float
        The extended flux is lowered by this many standard deviations of its noise (so
        that noise in the disc of a faint system does not count as extended light);
        needs ``weights`` that are inverse variances, use 0 with uniform weights.

    Returns
    -------
    fraction : float
        ``(E - n_sigma sigma_E) / sum(flux)`` (can be negative), ``E`` the summed residual;
        NaN without positive point-source flux.
    """
    x, y, flux = (np.atleast_1d(np.asarray(v, dtype=float)) for v in (x, y, flux))
    total = float(np.sum(flux[flux > 0]))
    if not total > 0:
        return np.nan
    w = np.asarray(weights, dtype=float)
    yy, xx = np.indices(w.shape)
    radius = np.max(np.hypot(x - x0, y - y0)) + 1.5 * fwhm
    disc = (np.hypot(xx - x0, yy - y0) < radius) & (w > 0)
    e = float(np.sum(np.asarray(residual, dtype=float)[disc]))
    sigma = float(np.sqrt(np.sum(1.0 / w[disc])))
    return (e - n_sigma * sigma) / total


def fifth_source(residual, weights, psf, x, y, x0, y0, fwhm, *, exclusion=1.0):
    """The brightest point source the fit left about a lens (a fifth image).

    A quad lens has four bright images; its fifth is at the lens centre and faint (none
    for a singular isothermal lens).  The knots of a star-forming ring or the clumps of a
    spiral arm come in any number, and the four point sources take only four of them.
    The residual (quasar image minus the point-source fit) is matched-filtered with the
    PSF, which gives at each pixel the flux of a point source there, and its maximum is
    taken in the disc about the lens centre of radius the farthest image's distance plus
    1 FWHM, outside ``exclusion`` FWHM of the lens centre and of every image.  The
    candidate figure marks it (a veto on it was removed on 2026-12-18: docs/steps.md).

    Parameters
    ----------
    residual : ndarray, (ny, nx)
        Quasar image minus the point-source model (image units); NaN is masked.
    weights : ndarray, (ny, nx)
        Inverse variances (or 1); 0 marks a masked pixel.
    psf : ShiftedPSF
        The point sources' PSF.
    x, y : array_like
        Positions of the images (pixels: column, row).
    x0, y0 : float
        Lens centre (pixels).
    fwhm : float
        PSF FWHM (pixels).
    exclusion : float
        Radius (FWHM) about the lens centre and each image left out.

    Returns
    -------
    flux : float
        Flux of the brightest residual point source (image units; NaN if the region is
        empty).
    sigma : float
        The noise of that flux, if ``weights`` are inverse variances (image units).
    position : (float, float)
        Its pixel (column, row).
    """
    w = np.where(np.isfinite(residual), np.asarray(weights, dtype=float), 0.0)
    r = np.where(w > 0, np.nan_to_num(np.asarray(residual, dtype=float)), 0.0)
    num = psf.matched(r * w)
    den = psf.matched(w, squared=True)
    x, y = np.atleast_1d(np.asarray(x, dtype=float)), np.atleast_1d(np.asarray(y, dtype=float))
    yy, xx = np.indices(r.shape)
    d0 = np.hypot(xx - x0, yy - y0)
    region = (d0 < np.max(np.hypot(x - x0, y - y0)) + fwhm) & (d0 > exclusion * fwhm) \
        & (den > 0.1 * np.max(den))
    for xi, yi in zip(x, y, strict=True):
        region &= np.hypot(xx - xi, yy - yi) > exclusion * fwhm
    if not region.any():
        return np.nan, np.nan, (np.nan, np.nan)
    flux = np.where(region, num / np.where(den > 0, den, 1.0), -np.inf)
    k = int(np.argmax(flux))
    return float(flux.flat[k]), float(1.0 / np.sqrt(den.flat[k])), \
        (float(xx.flat[k]), float(yy.flat[k]))


def point_model(psf, x, y, flux, shape):
    """The image of point sources (``flux`` at pixel positions ``x, y``)."""
    psf = psf if isinstance(psf, ShiftedPSF) else ShiftedPSF(psf)
    basis = psf_basis(psf, np.asarray(x, dtype=float), np.asarray(y, dtype=float), shape, False)
    return np.tensordot(np.asarray(flux, dtype=float), basis, axes=1)


def refit_off_centre(ps, image, psf, n_sources, x0, y0, radius, **options):
    """Refit point sources ``ps`` with none allowed to describe the lens centre.

    A quasar image of a quad cannot sit on the lens centre (an SIE has no central image;
    a real lens's is demagnified beyond detection), but the lens light a colour
    separation leaves in the quasar image peaks there (most of all in Cases 3/4, where
    the quasar image is ``D2``).  When a source of ``ps`` (the result of
    :func:`fit_point_sources` with the same ``options``) lies within ``radius`` (pixels)
    of ``(x0, y0)``, it is refitted as a nuisance (:func:`refit_with_nuisance`, started
    on the centre).

    Parameters
    ----------
    ps : PointSources
    image, psf, n_sources, **options
        As for :func:`fit_point_sources` (``init`` is not accepted).
    x0, y0 : float
        The lens-light centroid (pixels).
    radius : float
        Exclusion radius (pixels).

    Returns
    -------
    PointSources or None
        None when no source of ``ps`` is central, else the refit.
    """
    central = np.hypot(ps.x - x0, ps.y - y0) < radius
    if not central.any():
        return None
    return refit_with_nuisance(ps, image, psf, n_sources, central, x0, y0, radius, **options)


def refit_with_nuisance(ps, image, psf, n_sources, bad, x0, y0, radius, **options):
    """Refit ``ps`` with its sources ``bad`` described by nuisance sources.

    Each bad source is replaced by a nuisance source (started on ``(x0, y0)`` when it
    lies within ``radius`` pixels of it, else where it was) and by a new source started
    at the brightest residual peak away from every source; after the fit of
    ``n_sources`` plus the nuisances, the source nearest each nuisance start is dropped
    from the result (it stays in ``model``).

    Returns
    -------
    PointSources
        ``n_sources`` sources with ``flux_err`` from the joint fit.
    """
    psf = psf if isinstance(psf, ShiftedPSF) else ShiftedPSF(psf)
    image = np.asarray(image, dtype=float)
    w = _weights(image, options.get("weights"))
    near = np.hypot(ps.x - x0, ps.y - y0) < radius
    nx_ = [x0 if c else x for x, c in zip(ps.x[bad], near[bad], strict=True)]
    ny_ = [y0 if c else y for y, c in zip(ps.y[bad], near[bad], strict=True)]
    xs, ys = list(ps.x[~bad]), list(ps.y[~bad])
    resid = np.where(np.isfinite(image), image - ps.model, 0.0)
    dmin = max(options.get("min_separation") or 1.0, radius)
    for _ in range(int(bad.sum())):
        xr, yr = _residual_peak(resid, w, psf, np.array(xs + nx_), np.array(ys + ny_), dmin)
        xs.append(xr)
        ys.append(yr)
    init = (np.array(xs + nx_), np.array(ys + ny_))
    fit = fit_point_sources(image, psf, n_sources + len(nx_), init=init, **options)
    keep = np.ones(fit.x.size, dtype=bool)
    for x, y in zip(nx_, ny_, strict=True):
        d = np.where(keep, np.hypot(fit.x - x, fit.y - y), np.inf)
        keep[int(np.argmin(d))] = False
    err = None if fit.flux_err is None else fit.flux_err[keep]
    return PointSources(fit.x[keep], fit.y[keep], fit.flux[keep], fit.chi2, fit.model,
                        ps.n_iter + fit.n_iter, fit.converged, err)


def _fit_excluding(image, psf, n_sources, w, data, tpl, radius, rounds, plain, **options):
    """Alternate template amplitudes (away from the sources) and point-source fits, from
    the fit without templates (``plain``, fitted here when None)."""
    ps = plain if plain is not None else fit_point_sources(image, psf, n_sources, weights=w,
                                                           **options)
    yy, xx = np.indices(data.shape)
    total = ps.n_iter
    for _ in range(rounds):
        wt = w.copy()
        for x0, y0 in zip(ps.x, ps.y, strict=True):
            wt[(xx - x0) ** 2 + (yy - y0) ** 2 < radius**2] = 0.0
        if not np.any(wt > 0):
            break
        smooth = np.tensordot(_fluxes(tpl, data.ravel(), wt.ravel()), tpl, axes=1)
        if options.get("init") is not None:
            options["init"] = (ps.x, ps.y)
        ps = fit_point_sources(np.where(np.isfinite(image), image - smooth, np.nan), psf,
                               n_sources, weights=w, **options)
        total += ps.n_iter
        ps = PointSources(ps.x, ps.y, ps.flux, ps.chi2, ps.model + smooth, total, ps.converged)
    return ps


def _closest_pair(x, y, dmin):
    d = np.hypot(x[:, None] - x[None, :], y[:, None] - y[None, :])
    d[np.diag_indices_from(d)] = np.inf
    k = int(np.argmin(d))
    i, j = divmod(k, d.shape[1])
    return (min(i, j), max(i, j)) if d[i, j] < dmin else None


def _residual_peak(residual, w, psf, xs, ys, dmin):
    """Brightest matched-filter peak of the residual at least ``dmin`` from the sources."""
    filt = psf.matched(np.where(w > 0, residual, 0.0))
    yy, xx = np.indices(residual.shape)
    for x0, y0 in zip(xs, ys, strict=True):
        filt[(xx - x0) ** 2 + (yy - y0) ** 2 < dmin**2] = -np.inf
    iy, ix = np.unravel_index(int(np.argmax(filt)), filt.shape)
    return float(ix), float(iy)


def _fit(data, w, psf, x, y, max_iter, ftol, templates=None):
    """Levenberg-Marquardt on the positions, amplitudes re-solved linearly at every step."""
    ny, nx = data.shape
    wf, df = w.ravel(), data.ravel()
    n_good = max(int(np.count_nonzero(wf)), 1)
    n = x.size
    # the stamps of psf_basis, their phases kept for the derivatives at the same positions
    # (computed as psf_basis and _derivative_basis do: the same values, bit for bit)

    def evaluate(x, y):
        ix, iy = np.rint(x).astype(int), np.rint(y).astype(int)
        phase = psf._phase(x - ix, y - iy)
        basis = _place(_irfft2(phase, psf._s), iy, ix, data.shape, psf.half)
        full = basis
        if templates is not None and templates.size:
            full = np.concatenate([basis, templates])
        amp = _fluxes(full, df, wf)
        model = _combine(amp, full)
        r = (data - model).ravel()
        return amp[:n], model, r, float(np.sum(wf * r * r)), (basis, phase, ix, iy)

    def derivatives(state):
        # (2n, ny * nx): the x derivatives of the n stamps, then the y derivatives
        _, phase, ix, iy = state
        out = _irfft2(psf._derivative_phases(phase), psf._s)
        return _place(out, np.concatenate([iy, iy]), np.concatenate([ix, ix]), data.shape,
                      psf.half).reshape(2 * n, -1)

    flux, model, r, chi2, state = evaluate(x, y)
    dv = derivatives(state)
    lam, converged, it = 1e-3, False, 0
    for it in range(1, max_iter + 1):  # reported
        jac = np.concatenate([flux, flux])[:, None] * dv
        jw = jac * wf
        a = jw @ jac.T
        g = jw @ r
        d = np.maximum(np.diag(a), 1e-12 * max(np.max(np.diag(a)), 1e-300))
        while True:
            step = np.linalg.solve(a + lam * np.diag(d), g)
            xn = np.clip(x + step[:n], 0.0, nx - 1.0)
            yn = np.clip(y + step[n:], 0.0, ny - 1.0)
            trial = evaluate(xn, yn)
            cn = trial[3]
            if cn < chi2:
                break
            lam *= 8.0
            if lam > 1e10:
                break
        if not cn < chi2:
            converged = True
            break
        # stop when the gain is statistically insignificant: 0.1 in reduced-chi^2 units
        small = chi2 - cn <= max(ftol * chi2, 0.1 * chi2 / n_good)
        x, y = xn, yn
        # the accepted trial holds the stamps and fluxes at (x, y): only the derivatives
        # are new, and only for another iteration
        flux, model, r, chi2, state = trial
        lam = max(lam * 0.2, 1e-9)
        if small:
            converged = True
            break
        if it < max_iter:
            dv = derivatives(state)
    _remember(psf, x, y, data.shape, state[0])
    return PointSources(x, y, flux, chi2, model, it, converged)


def lens_templates(lens, x0, y0, psf):
    """Shapes of the lens light that a colour separation leaves in the quasar image.

    With a lens whose g and z profiles differ slightly (a colour gradient, an imperfect
    PSF match, a centring offset), ``D1 = g - alpha z`` keeps, to first order, the lens
    profile ``L``, its radial derivative ``r dL/dr`` (a scale change), its gradient (a
    shift) and its Laplacian (a width change).  These five images of the PSF-smoothed
    ``lens`` around ``(x0, y0)``, each scaled to unit peak, are returned as (5, ny, nx).
    """
    ls = fftconvolve(np.where(np.isfinite(lens), lens, 0.0), psf, mode="same")
    gy, gx = np.gradient(ls)
    yy, xx = np.indices(ls.shape, dtype=float)
    radial = (xx - x0) * gx + (yy - y0) * gy
    lap = np.gradient(gx, axis=1) + np.gradient(gy, axis=0)
    out = np.stack([ls, radial, gx, gy, lap])
    peak = np.abs(out).reshape(5, -1).max(axis=1)
    return out / np.where(peak > 0, peak, 1.0)[:, None, None]
