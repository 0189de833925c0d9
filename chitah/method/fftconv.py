"""FFT convolution without ``scipy.signal``.

:func:`fftconvolve` is ``scipy.signal.fftconvolve`` for real arrays and the modes
"full" and "same", by the same ``scipy.fft`` calls (so with the same values, bit for
bit), without importing ``scipy.signal``: that import (which pulls in ``scipy.stats``)
costs one to two seconds of start-up in every workflow job.
"""

from __future__ import annotations

import numpy as np
from scipy import fft as sp_fft

__all__ = ["fftconvolve", "fftconvolve_kept"]


def fftconvolve(in1, in2, mode="full", axes=None):
    """Convolve two real N-dimensional arrays with FFTs.

    Parameters
    ----------
    in1, in2 : array_like
        Real arrays of the same dimensionality; along the axes not convolved their
        sizes must be equal or 1 (broadcast).
    mode : {"full", "same"}
        "full": the whole linear convolution; "same": the central part of the size of
        ``in1``.
    axes : int or sequence of int, optional
        Axes to convolve over (default all).

    Returns
    -------
    ndarray
    """
    in1, in2 = np.asarray(in1), np.asarray(in2)
    if mode not in ("full", "same"):
        raise ValueError(f"fftconvolve: mode must be 'full' or 'same', got {mode!r}")
    if np.iscomplexobj(in1) or np.iscomplexobj(in2):
        raise ValueError("fftconvolve: real arrays only")
    if in1.ndim != in2.ndim:
        raise ValueError("in1 and in2 should have the same dimensionality")
    if in1.size == 0 or in2.size == 0:
        return np.asarray([])
    nd = in1.ndim
    axes = list(range(nd)) if axes is None else [int(a) % nd for a in np.atleast_1d(axes)]
    s1, s2 = in1.shape, in2.shape
    axes = [a for a in axes if s1[a] != 1 and s2[a] != 1]
    shape = [max(s1[i], s2[i]) if i not in axes else s1[i] + s2[i] - 1 for i in range(nd)]
    if not axes:
        ret = in1 * in2
    else:
        if in1.dtype.kind in "iub":
            in1 = in1.astype(np.float64)
        if in2.dtype.kind in "iub":
            in2 = in2.astype(np.float64)
        fshape = [sp_fft.next_fast_len(shape[a], True) for a in axes]
        ret = sp_fft.irfftn(sp_fft.rfftn(in1, fshape, axes=axes)
                            * sp_fft.rfftn(in2, fshape, axes=axes), fshape, axes=axes)
        ret = ret[tuple(slice(n) for n in shape)]
    if mode == "full":
        return ret.copy()
    start = [(c - n) // 2 for c, n in zip(ret.shape, s1, strict=True)]
    return ret[tuple(slice(b, b + n) for b, n in zip(start, s1, strict=True))].copy()


def fftconvolve_kept(in1, in2, spectra, key=None, mode="same"):
    """:func:`fftconvolve` of 2-D float arrays (all axes), with the spectrum of ``in2``
    kept in the dict ``spectra`` (by ``key`` and transform shape) for the next call with
    the same ``in2``: the same operations on the same values, so the same result, bit for
    bit.  Other arrays go to :func:`fftconvolve`."""
    in1, in2 = np.asarray(in1), np.asarray(in2)
    if in1.ndim != 2 or in2.ndim != 2 or in1.dtype != np.float64 \
            or in2.dtype != np.float64 or min(in1.shape) < 2 or min(in2.shape) < 2 \
            or mode not in ("full", "same"):
        return fftconvolve(in1, in2, mode=mode)
    axes = [0, 1]
    s1, s2 = in1.shape, in2.shape
    shape = [s1[i] + s2[i] - 1 for i in range(2)]
    fshape = [sp_fft.next_fast_len(shape[a], True) for a in axes]
    k = (key, *fshape)
    spectrum = spectra.get(k)
    if spectrum is None:
        spectrum = spectra[k] = sp_fft.rfftn(in2, fshape, axes=axes)
    ret = sp_fft.irfftn(sp_fft.rfftn(in1, fshape, axes=axes) * spectrum, fshape, axes=axes)
    ret = ret[tuple(slice(n) for n in shape)]
    if mode == "full":
        return ret.copy()
    start = [(c - n) // 2 for c, n in zip(ret.shape, s1, strict=True)]
    return ret[tuple(slice(b, b + n) for b, n in zip(start, s1, strict=True))].copy()
