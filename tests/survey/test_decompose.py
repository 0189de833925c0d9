"""The preselection's two-colour decomposition and its extendedness (chitah.survey.decompose)."""

import numpy as np
import pytest
from synth import SCALE, C, make_system, psfs

from chitah.method.matching import match_psfs
from chitah.sim.render import mag_to_flux, point_sources, sersic
from chitah.survey.decompose import _OTHER_COLOUR_SNR, colour_residual, decompose, spread_model


def _stack(*images):
    return np.array(images, dtype=float)


def test_spread_model_is_zero_for_stars_at_any_brightness_and_positive_for_galaxies():
    _, pz = psfs("moffat")
    rng = np.random.default_rng(1)
    sigma = 3.0
    imgs, xs = [], []
    for mag, dx in ((17.0, 0.3), (21.0, -0.2), (22.5, 0.1)):
        imgs.append(point_sources((43, 43), [C + dx], [C - dx], [mag_to_flux(mag)], pz))
        xs.append(C + dx)
    imgs.append(sersic((43, 43), C, C, mag_to_flux(20.0), 0.5 / SCALE, 4.0, psf=pz))
    xs.append(C)
    img = _stack(*imgs) + rng.normal(0, sigma, (4, 43, 43))
    var = np.full(img.shape, sigma**2)
    x = np.array(xs)
    y = np.array([C - 0.3, C + 0.2, C - 0.1, C])
    spread, err = spread_model(img, var, pz, x, y)
    assert np.all(np.abs(spread[:3]) < np.maximum(4 * err[:3], 3e-4))
    assert spread[3] > 0.0012 and spread[3] > 10 * err[3]


def _decompose(system, var=True):
    m = match_psfs(system.psf_g, system.psf_z)
    return decompose(system.g[None], system.z[None], system.var_g[None] if var else None,
                     system.var_z[None] if var else None, system.psf_g, system.psf_z, m,
                     radius=3.0 / SCALE, centre_radius=1.0 / SCALE, aperture=1.0 / SCALE)


def test_a_quasar_dominated_lens_is_a_composite_with_the_galaxy_colour_and_centre():
    # bright images (faintest z = 19.5) around a z = 20 galaxy: the blend is blue
    s = make_system("quad", theta_e=1.4, qso_z=19.5, lens_z=20.0, psf="moffat", seed=2)
    blend = -2.5 * np.log10(s.g.sum() / s.z.sum())
    assert blend < 0.8  # a cut on the blend's colour throws this lens away
    d = _decompose(s)
    assert d["composite"][0]
    colour = -2.5 * np.log10(d["ratio_gal"][0])
    assert colour == pytest.approx(1.8, abs=0.35)  # synth.LENS_GZ
    assert np.hypot(d["x"][0] - C, d["y"][0] - C) * SCALE < 0.25
    point = -2.5 * np.log10(d["ratio_point"][0])
    assert point == pytest.approx(0.2, abs=0.15)  # synth.QSO_BLUE_GZ
    assert d["spread"][0] > 0.001


def test_a_galaxy_alone_keeps_its_colour_and_centre():
    s = make_system("none", positions=([], []), lens_z=19.5, psf="moffat", seed=3)
    d = _decompose(s)
    colour = -2.5 * np.log10(d["ratio_gal"][0])
    assert colour == pytest.approx(1.8, abs=0.1)
    assert np.hypot(d["x"][0] - C, d["y"][0] - C) < 1.0
    assert d["spread"][0] > 0.002


def test_a_blue_star_is_not_red_and_not_extended():
    pg, pz = psfs("moffat")
    rng = np.random.default_rng(4)
    f = mag_to_flux(19.0)
    g = point_sources((43, 43), [C], [C], [f * 10 ** (-0.4 * 0.5)], pg) + rng.normal(0, 1, (43, 43))
    z = point_sources((43, 43), [C], [C], [f], pz) + rng.normal(0, 3, (43, 43))
    m = match_psfs(pg, pz)
    d = decompose(g[None], z[None], np.ones((1, 43, 43)), np.full((1, 43, 43), 9.0), pg, pz, m)
    assert -2.5 * np.log10(d["ratio_gal"][0]) == pytest.approx(0.5, abs=0.1)
    assert abs(d["spread"][0]) < 5e-4


def test_masked_pixels_and_missing_variances():
    s = make_system("quad", qso_z=19.5, lens_z=20.0, psf="moffat", seed=5)
    s.z[:, :10] = np.nan  # off a tile edge
    d = _decompose(s, var=False)  # variances estimated from the stamp's border
    assert np.isfinite(d["x"][0]) and not d["masked"][0]
    s.z[19:24, 19:24] = np.nan
    d = _decompose(s)
    assert d["masked"][0] or np.hypot(d["x"][0] - C, d["y"][0] - C) > 2


def test_a_red_quasars_lens_is_centred_on_its_galaxy_not_on_a_red_image():
    from synth import QSO_RED_GZ

    s = make_system("quad", theta_e=1.4, qso_z=20.0, lens_z=19.5, qso_gz=QSO_RED_GZ,
                    lens_gz=1.5, psf="moffat", seed=6)
    d = _decompose(s)
    assert not d["composite"][0]  # the bluest light is the (extended) galaxy
    assert np.hypot(d["x"][0] - C, d["y"][0] - C) * SCALE < 0.3
    assert -2.5 * np.log10(d["ratio_gal"][0]) > 1.2


def test_faint_blue_images_beside_a_bright_galaxy_are_light_of_a_second_colour():
    # Case 1: images 4 mag fainter than their galaxy, one blended peak in both flux maps:
    # no light redder than the bluest peak, but the blue band keeps what the red band's
    # light does not explain
    for seed in range(3):
        s = make_system("quad", theta_e=1.2, qso_z=22.5, lens_z=18.3, psf="moffat", seed=seed)
        d = _decompose(s)
        assert d["snr_red"][0] < 5.0  # the peaks alone call it one colour
        assert d["snr_colour"][0] > 2 * _OTHER_COLOUR_SNR  # bluer light: positive
        assert d["two_colour"][0] and d["red_point"][0]


@pytest.mark.parametrize("lens_z", [17.5, 19.0, 20.5])
def test_a_galaxy_with_a_colour_gradient_is_of_one_colour(lens_z):
    # bluer outside (the g profile 25% wider, as the most graded of the demo's field
    # galaxies): a smooth gradient, absorbed by the smoothed red bands of the model
    pg, pz = psfs("moffat")
    rng = np.random.default_rng(int(lens_z * 10))
    f = mag_to_flux(lens_z)
    z = sersic((43, 43), C, C, f, 0.8 / SCALE, 4.0, 0.75, 0.3, psf=pz)
    g = sersic((43, 43), C, C, f * 10 ** (-0.4 * 1.8), 1.0 / SCALE, 4.0, 0.75, 0.3, psf=pg)
    g, z = g + rng.normal(0, 1.0, g.shape), z + rng.normal(0, 3.0, z.shape)
    d = decompose(g[None], z[None], np.ones((1, 43, 43)), np.full((1, 43, 43), 9.0), pg, pz,
                  match_psfs(pg, pz), radius=3.0 / SCALE, centre_radius=1.0 / SCALE,
                  galaxy_radius=2.0 / SCALE, aperture=1.0 / SCALE)
    assert abs(d["snr_colour"][0]) < _OTHER_COLOUR_SNR
    assert not d["two_colour"][0]


def test_colour_residual_is_signed_and_nan_without_pixels():
    pg, pz = psfs("moffat")
    m = match_psfs(pg, pz)
    psf = m.psf / m.psf.sum()
    z = sersic((43, 43), C, C, mag_to_flux(19.0), 0.8 / SCALE, 4.0, psf=psf)
    red = point_sources((43, 43), [C + 7], [C], [mag_to_flux(20.0)], psf)
    g = 0.2 * z
    stack_g, stack_z = np.array([g, g, g]), np.array([z, z + red, z])
    var = np.ones_like(stack_g)
    fit = np.ones(stack_g.shape, bool)
    fit[2] = False
    snr = colour_residual(stack_g, stack_z, var, var, psf, fit, fit)
    assert abs(snr[0]) < 1e-6  # exactly one colour
    assert abs(snr[1]) > 2 * _OTHER_COLOUR_SNR  # a red point beside the galaxy
    assert np.isnan(snr[2])


def test_a_compact_blue_quasar_lens_has_its_galaxy_colour_measured_without_the_points():
    # a quad of theta_e 1.3" with images as bright as its galaxy: the red light is too
    # near the images to look extended, the galaxy is the red peak and its colour there
    # the blend's (0.59); fitted with the blue point sources beside it, it is red enough
    # for the preselection's colour cut (synth.LENS_GZ is 1.8)
    s = make_system("quad", theta_e=1.3, qso_z=20.5, lens_z=20.0, psf="moffat", seed=1)
    d = _decompose(s)
    assert d["red_point"][0] and not d["composite"][0]
    assert -2.5 * np.log10(s.g.sum() / s.z.sum()) < 0.8
    assert -2.5 * np.log10(d["ratio_gal"][0]) > 0.8
