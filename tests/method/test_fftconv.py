"""chitah.method.fftconv.fftconvolve is scipy.signal.fftconvolve, bit for bit, without
importing it."""

import subprocess
import sys

import numpy as np
import pytest
from scipy.signal import fftconvolve as scipy_fftconvolve

from chitah.method.fftconv import fftconvolve


@pytest.mark.parametrize(("s1", "s2", "mode", "axes"), [
    ((41, 41), (31, 31), "same", None), ((31, 31), (31, 31), "full", None),
    ((43, 43), (8, 8), "same", None), ((20, 21), (6, 7), "full", None),
    ((5, 43, 43), (1, 9, 9), "same", (-2, -1)), ((3, 21, 21), (1, 5, 5), "same", (1, 2)),
    ((13,), (4,), "same", None)])
def test_the_same_values_as_scipy_signal(s1, s2, mode, axes):
    rng = np.random.default_rng(len(s1) + s2[-1])
    a, b = rng.normal(size=s1), rng.normal(size=s2)
    np.testing.assert_array_equal(fftconvolve(a, b, mode=mode, axes=axes),
                                  scipy_fftconvolve(a, b, mode=mode, axes=axes))
    ints = np.arange(np.prod(s2)).reshape(s2)
    np.testing.assert_array_equal(fftconvolve(a, ints, mode=mode, axes=axes),
                                  scipy_fftconvolve(a, ints, mode=mode, axes=axes))


def test_bad_mode_and_complex_input_are_refused():
    with pytest.raises(ValueError, match="mode"):
        fftconvolve(np.ones(5), np.ones(3), mode="valid")
    with pytest.raises(ValueError, match="real"):
        fftconvolve(np.ones(5) * 1j, np.ones(3))


def test_the_classification_step_does_not_import_scipy_signal():
    code = "import sys, chitah.steps.classify; print('scipy.signal' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout.strip()
    assert out == "False"
