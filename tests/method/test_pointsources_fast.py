"""The point-source fit's shortcuts give the values of the plain computation, bit for bit.

The reference functions here are the fit as it was written before them (each stamp
shifted by ``scipy.fft.irfft2``, placed, the flux solve, the LM loop): every result of the
fit itself must be the same, to the last bit.
"""

import numpy as np
import pytest
from scipy import fft as sfft
from synth import make_system

from chitah.method import pointsources as P
from chitah.method.pointsources import PointSources, ShiftedPSF, psf_basis
from chitah.method.psf import gaussian_psf, moffat_psf


def _ref_render(psf, dx, dy, derivatives=False):
    dx = np.asarray(dx, dtype=float)[:, None, None] + psf.half
    dy = np.asarray(dy, dtype=float)[:, None, None] + psf.half
    ex, ey = np.exp(-2j * np.pi * psf.kx * dx), np.exp(-2j * np.pi * psf.ky * dy)
    phase = psf.fhat * (ex * ey)
    if derivatives:
        phase = np.concatenate([phase, -2j * np.pi * psf.kx * phase,
                                -2j * np.pi * psf.ky * phase])
    out = sfft.irfft2(phase, s=(psf.size, psf.size))
    if not derivatives:
        return out
    n = out.shape[0] // 3
    return out[:n], out[n:2 * n], out[2 * n:]


def _ref_place(stamps, iy, ix, shape, half):
    n = stamps.shape[0]
    ny, nx = shape
    out = np.zeros((n, ny, nx))
    size = stamps.shape[-1]
    for k in range(n):
        y0, x0 = iy[k] - half, ix[k] - half
        ya, xa = max(y0, 0), max(x0, 0)
        yb, xb = min(y0 + size, ny), min(x0 + size, nx)
        if ya < yb and xa < xb:
            out[k, ya:yb, xa:xb] = stamps[k, ya - y0:yb - y0, xa - x0:xb - x0]
    return out


def _ref_basis(psf, x, y, shape, derivatives):
    ix, iy = np.rint(x).astype(int), np.rint(y).astype(int)
    if not derivatives:
        return _ref_place(_ref_render(psf, x - ix, y - iy), iy, ix, shape, psf.half)
    return tuple(_ref_place(s, iy, ix, shape, psf.half)
                 for s in _ref_render(psf, x - ix, y - iy, True))


def _ref_fluxes(basis, data, w):
    b = basis.reshape(basis.shape[0], -1)
    bw = b * w
    a = bw @ b.T
    rhs = bw @ data
    return np.linalg.solve(a + 1e-12 * np.trace(a) * np.eye(a.shape[0]), rhs)


def _ref_fit(data, w, psf, x, y, max_iter, ftol):
    ny, nx = data.shape
    wf, df = w.ravel(), data.ravel()
    n_good = max(int(np.count_nonzero(wf)), 1)
    n = x.size

    def evaluate(x, y, derivatives):
        parts = _ref_basis(psf, x, y, data.shape, derivatives)
        basis = parts[0] if derivatives else parts
        amp = _ref_fluxes(basis, df, wf)
        model = np.tensordot(amp, basis, axes=1)
        r = (data - model).ravel()
        return amp[:n], model, r, float(np.sum(wf * r * r)), parts

    flux, model, r, chi2, parts = evaluate(x, y, True)
    lam, converged, it = 1e-3, False, 0
    for it in range(1, max_iter + 1):
        _, dvx, dvy = parts
        jac = np.concatenate([flux[:, None, None] * dvx, flux[:, None, None] * dvy]).reshape(
            2 * n, -1)
        jw = jac * wf
        a = jw @ jac.T
        g = jw @ r
        d = np.maximum(np.diag(a), 1e-12 * max(np.max(np.diag(a)), 1e-300))
        while True:
            step = np.linalg.solve(a + lam * np.diag(d), g)
            xn = np.clip(x + step[:n], 0.0, nx - 1.0)
            yn = np.clip(y + step[n:], 0.0, ny - 1.0)
            trial = evaluate(xn, yn, False)
            cn = trial[3]
            if cn < chi2:
                break
            lam *= 8.0
            if lam > 1e10:
                break
        if not cn < chi2:
            converged = True
            break
        small = chi2 - cn <= max(ftol * chi2, 0.1 * chi2 / n_good)
        x, y = xn, yn
        flux, model, r, chi2, values = trial
        lam = max(lam * 0.2, 1e-9)
        if small:
            converged = True
            break
        if it < max_iter:
            parts = (values, *_ref_basis(psf, x, y, data.shape, True)[1:])
    return PointSources(x, y, flux, chi2, model, it, converged)


@pytest.mark.parametrize(("m", "k"), [(1, 9), (4, 45), (12, 45), (7, 33)])
def test_irfft2_is_scipy_irfft2(m, k):
    rng = np.random.default_rng(k + m)
    half = rng.normal(size=(m, k, k // 2 + 1)) + 1j * rng.normal(size=(m, k, k // 2 + 1))
    assert np.array_equal(P._irfft2(half, (k, k)), sfft.irfft2(half, s=(k, k)))


@pytest.mark.parametrize("stamp", [gaussian_psf(31, 4.3), moffat_psf(25, 3.0, 3.2)])
def test_render_and_basis_are_the_plain_computation(stamp):
    psf = ShiftedPSF(stamp)
    rng = np.random.default_rng(3)
    dx, dy = rng.uniform(-0.5, 0.5, 5), rng.uniform(-0.5, 0.5, 5)
    assert np.array_equal(psf.render(dx, dy), _ref_render(psf, dx, dy))
    for u, v in zip(psf.render(dx, dy, True), _ref_render(psf, dx, dy, True), strict=True):
        assert np.array_equal(u, v)
    for u, v in zip(psf.render_derivatives(dx, dy), _ref_render(psf, dx, dy, True)[1:],
                    strict=True):
        assert np.array_equal(u, v)
    x, y = rng.uniform(-3, 45, 6), rng.uniform(-3, 45, 6)  # some off the image
    for derivatives in (False, True):
        got, ref = psf_basis(psf, x, y, (43, 41), derivatives), _ref_basis(psf, x, y, (43, 41),
                                                                             derivatives)
        for u, v in zip(*((got, ref) if derivatives else ((got,), (ref,))), strict=True):
            assert np.array_equal(u, v)


def test_remembered_basis_is_read_only_and_per_psf():
    a, b = ShiftedPSF(gaussian_psf(31, 4.3)), ShiftedPSF(gaussian_psf(31, 3.1))
    x, y = np.array([20.2, 10.7]), np.array([19.6, 30.1])
    first = psf_basis(a, x, y, (43, 43), False)
    again = psf_basis(a, x.copy(), y.copy(), (43, 43), False)
    assert again is first and not first.flags.writeable
    other = psf_basis(b, x, y, (43, 43), False)
    assert np.array_equal(other, _ref_basis(b, x, y, (43, 43), False))
    assert not np.array_equal(other, first)
    assert np.array_equal(psf_basis(a, x, y, (43, 41), False), _ref_basis(a, x, y, (43, 41),
                                                                           False))


@pytest.mark.parametrize("kind", ["quad", "double", "none"])
@pytest.mark.parametrize("psf_kind", ["gaussian", "moffat"])
def test_fit_is_the_plain_fit_bit_for_bit(kind, psf_kind):
    for seed in range(3):
        s = make_system(kind, psf=psf_kind, seed=seed, qso_z=21.5,
                        positions=((14.0, 27.5, 30.2), (20.0, 12.3, 31.0)) if kind == "none"
                        else None)
        psf = ShiftedPSF(s.psf_g)
        rng = np.random.default_rng(seed)
        w = np.where(rng.uniform(size=s.g.shape) < 0.02, 0.0, 1.0)
        data = np.where(w > 0, s.g, 0.0)
        x, y = P.clean_peaks(data, psf, 4, weights=w)
        got = P._fit(data, w, psf, x.copy(), y.copy(), 15, 1e-5)
        ref = _ref_fit(data, w, psf, x.copy(), y.copy(), 15, 1e-5)
        for name in ("x", "y", "flux", "chi2", "model", "n_iter", "converged"):
            assert np.array_equal(getattr(got, name), getattr(ref, name)), name


def test_matched_filter_is_fftconvolve_bit_for_bit():
    from chitah.method.fftconv import fftconvolve, fftconvolve_kept

    psf = ShiftedPSF(moffat_psf(31, 3.0, 3.2))
    rng = np.random.default_rng(2)
    for shape in ((43, 43), (43, 43), (40, 52)):  # twice: the kept spectrum
        image = rng.normal(size=shape)
        assert np.array_equal(psf.matched(image), fftconvolve(image, psf.flip, mode="same"))
        assert np.array_equal(psf.matched(image, squared=True),
                              fftconvolve(image, psf.flip**2, mode="same"))
    spectra, b = {}, rng.normal(size=(5, 3))
    for mode in ("full", "same", "full"):
        a = rng.normal(size=(9, 12))
        assert np.array_equal(fftconvolve_kept(a, b, spectra, "b", mode=mode),
                              fftconvolve(a, b, mode))
    ints = np.arange(12).reshape(3, 4)  # not float: fftconvolve itself
    assert np.array_equal(fftconvolve_kept(ints, ints, {}), fftconvolve(ints, ints, "same"))
