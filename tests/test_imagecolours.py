"""Colours of a candidate's images (chitah.imagecolours)."""

import numpy as np
import pytest
from synth import C, SCALE, psfs

from chitah.imagecolours import colour_difference, image_colours
from chitah.matching import convolve_stack, match_psfs
from chitah.pointsources import ShiftedPSF
from chitah.render import mag_to_flux, point_sources, sersic


def _scene(gz_images, lens_gz=1.8, seed=0):
    pg, pz = psfs("moffat")
    x = np.array([C + 8.0, C - 7.5])
    y = np.array([C + 1.0, C - 2.0])
    fz = mag_to_flux(np.array([20.0, 20.8]))
    fg = fz * 10 ** (-0.4 * np.asarray(gz_images))
    shape = (43, 43)
    rng = np.random.default_rng(seed)
    g = point_sources(shape, x, y, fg, pg) + sersic(
        shape, C, C, mag_to_flux(19.5 + lens_gz), 0.7 / SCALE, 4.0, 0.8, 0.3, psf=pg)
    z = point_sources(shape, x, y, fz, pz) + sersic(
        shape, C, C, mag_to_flux(19.5), 0.7 / SCALE, 4.0, 0.8, 0.3, psf=pz)
    g, z = g + rng.normal(0, 2, shape), z + rng.normal(0, 5, shape)
    m = match_psfs(pg, pz)
    mz = convolve_stack(z, m.kernel) if m.narrow == 1 else z
    mg = convolve_stack(g, m.kernel) if m.narrow == 0 else g
    var_z = np.full(shape, 25.0) * (np.sum(m.kernel**2) if m.narrow == 1 else 1.0)
    var_g = np.full(shape, 4.0) * (np.sum(m.kernel**2) if m.narrow == 0 else 1.0)
    shifted = ShiftedPSF(m.psf / m.psf.sum())
    return image_colours(mg, mz, var_g, var_z, np.zeros(shape, bool), shifted, x, y, C, C,
                         max(m.fwhm))


def test_one_quasar_one_colour_under_the_lens_light():
    colours, errors = _scene([0.3, 0.3])
    assert colours == pytest.approx([0.3, 0.3], abs=0.05)
    d, sig = colour_difference(colours, errors)
    assert d < 0.08


def test_a_red_star_beside_a_blue_point_is_told_apart():
    colours, errors = _scene([0.3, 2.0])
    assert colours[1] - colours[0] == pytest.approx(1.7, abs=0.15)
    d, sig = colour_difference(colours, errors)
    assert d > 1.5 and sig > 10


def test_too_few_colours():
    assert np.isnan(colour_difference([0.3, np.nan], [0.1, np.nan])[0])
