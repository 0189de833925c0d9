"""Colour separation (Section 2.1 b-d, Table 1) on synthetic lenses of all four cases."""

import numpy as np
import pytest
from synth import LENS_GZ, QSO_BLUE_GZ, QSO_RED_GZ, make_system

from chitah.method.matching import convolve_stack, match_psfs
from chitah.method.separation import separate

#: (case, quasar g-z, faintest-image z mag, hypothesis)
CASES = [
    (1, QSO_BLUE_GZ, 21.5, "bluer"),   # quasar bluer, lens brighter in z
    (2, QSO_BLUE_GZ, 19.0, "bluer"),   # quasar bluer, quasar brighter in z
    (3, QSO_RED_GZ, 21.5, "redder"),   # quasar redder, lens brighter in z
    (4, QSO_RED_GZ, 19.0, "redder"),   # quasar redder, quasar brighter in z
]


def _matched(system, image_g, image_z):
    m = match_psfs(system.psf_g, system.psf_z)
    assert m.narrow == 1  # z is the narrower band here
    return image_g, convolve_stack(image_z, m.kernel)


def _decompose(image, templates):
    a = np.stack([t.ravel() for t in templates], axis=1)
    coef, *_ = np.linalg.lstsq(a, image.ravel(), rcond=None)
    return coef


@pytest.mark.parametrize(("case", "gz", "mag", "hypothesis"), CASES)
@pytest.mark.parametrize(("theta_e", "max_q", "max_l"), [(1.2, 0.07, 0.09), (2.0, 0.005, 0.03)])
def test_each_case_separates_and_is_recognised(case, gz, mag, hypothesis, theta_e, max_q, max_l):
    """Noise-free quads with FWHM 0.8": the right case, and the other component suppressed.

    Measured: the leftover peak of the other component is 5.4% of the quasar peak in Q
    and 7.5% of the lens peak in L for theta_e = 1.2" (0.03% and 1.9% for 2.0"), in all
    four cases.  The leak is the quasar light at the brightest lens pixel (and vice
    versa), which biases the single-pixel scale factors alpha and beta of the method.
    """
    s = make_system("quad", qso_gz=gz, qso_z=mag, theta_e=theta_e, noise=(0, 0))
    g, z = _matched(s, s.g, s.z)
    sep = separate(g, z, hypothesis)
    assert sep.case == case
    tq, tl = s.qso_g, s.lens_g  # the matched PSF is g's: g components are the templates
    a_q, a_l = _decompose(sep.q, [tq, tl])
    b_q, b_l = _decompose(sep.l, [tq, tl])
    assert a_q > 0 and b_l > 0  # Q and L are the components with the right sign
    leak_q = abs(a_l) * tl.max() / (a_q * tq.max())  # lens peak left in Q / quasar peak
    leak_l = abs(b_q) * tq.max() / (b_l * tl.max())  # quasar peak left in L / lens peak
    assert leak_q < max_q, leak_q
    assert leak_l < max_l, leak_l


def test_the_wrong_hypothesis_gives_the_other_cases():
    s = make_system("quad", qso_gz=QSO_RED_GZ, qso_z=21.5, noise=(0, 0))
    g, z = _matched(s, s.g, s.z)
    assert separate(g, z, "bluer").case == 2  # a redder quasar read as bluer: Case 2 map
    assert separate(g, z, "redder").case == 3


def test_scale_factors_are_the_component_colours():
    s = make_system("quad", qso_z=22.5, noise=(0, 0))
    g, z = _matched(s, s.g, s.z)
    sep = separate(g, z, "bluer")
    # alpha at the lens peak ~ the lens g/z flux ratio
    assert abs(sep.alpha / 10 ** (-0.4 * LENS_GZ) - 1) < 0.05


def test_variances_propagate_and_bad_input():
    s = make_system("quad")
    g, z = _matched(s, s.g, s.z)
    sep = separate(g, z, "bluer", var_g=s.var_g, var_z=s.var_z)
    assert np.allclose(sep.var_q, s.var_g + sep.alpha**2 * s.var_z)
    with pytest.raises(ValueError, match="hypothesis"):
        separate(g, z, "greener")
    with pytest.raises(ValueError, match="same shape"):
        separate(g, z[:-1], "bluer")
    with pytest.raises(ValueError, match="not positive"):
        separate(g, -np.abs(z), "bluer")
    with pytest.raises(ValueError, match="same colour"):
        separate(2 * z, z, "bluer")


def test_a_forced_case_swaps_the_table_1_assignment_and_ambiguity_is_reported():
    s = make_system("quad", qso_z=21.5, noise=(0, 0))
    g, z = _matched(s, s.g, s.z)
    auto = separate(g, z, "bluer")
    assert auto.case == 1 and 0 <= auto.ambiguity < 0.2  # a clear Case 1
    forced = separate(g, z, "bluer", case=2)
    assert forced.case == 2 and forced.alpha == auto.alpha and forced.beta == auto.beta
    # Case 1: Q = D1, L = D2; Case 2: Q = D2, L = -D1
    assert np.allclose(forced.q, auto.l) and np.allclose(forced.l, -auto.q)
    assert np.allclose(separate(g, z, "redder", case=4).q, auto.l)
    with pytest.raises(ValueError, match="does not belong"):
        separate(g, z, "bluer", case=3)
