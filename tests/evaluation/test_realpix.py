"""Space-based images of known lenses degraded to survey images (chitah.evaluation.realpix)."""

import numpy as np
import pytest
from scipy.ndimage import gaussian_filter

from chitah.evaluation.realpix import degrade_real_lens, split_quasar_light
from chitah.io.lenses import RealLensImage, read_real_lenses
from chitah.method.classify import classify_object
from chitah.sim.render import mag_to_flux
from chitah.sim.simulate import SurveyConfig


def _gauss(shape, x, y, fwhm, flux):
    yy, xx = np.mgrid[:shape[0], :shape[1]]
    s = fwhm / 2.3548
    return flux * np.exp(-0.5 * ((xx - x) ** 2 + (yy - y) ** 2) / s**2) / (2 * np.pi * s**2)


GALAXY = 600.0


def _fake(scale=0.05, n=161):
    """Four point sources of FWHM 0.15" on a broad 'galaxy', as an HST F160W image."""
    c = (n - 1) / 2
    xy = np.array([[c + 20, c + 3], [c - 18, c - 6], [c + 2, c + 22], [c - 4, c - 19]])
    flux = np.array([400.0, 300.0, 200.0, 100.0])
    img = _gauss((n, n), c, c, 0.8 / scale, GALAXY)
    for (x, y), f in zip(xy, flux, strict=True):
        img += _gauss((n, n), x, y, 0.15 / scale, f)
    return RealLensImage("fake_HST-WFC3IR_F160W.fits", "fake", "quad", img, scale, (c, c),
                         xy.astype(float)), flux


def test_the_quasar_light_is_split_from_the_lens_light():
    lens, flux = _fake()
    quasar, fitted = split_quasar_light(lens.image, lens.images_xy, 0.15 / lens.pixel_scale)
    np.testing.assert_allclose(fitted, flux, rtol=0.02)  # the galaxy under them: a constant
    assert quasar.sum() == pytest.approx(flux.sum(), rel=0.02)


def test_degraded_images_keep_flux_positions_and_colours():
    lens, flux = _fake()
    survey = SurveyConfig()
    r = degrade_real_lens(lens, survey=survey, qso_z=19.0, seed=3)
    n, s = survey.size, survey.pixel_scale
    assert r["z"].shape == r["g"].shape == (n, n) and r["pixel_scale"] == s
    np.testing.assert_allclose(r["x"], (lens.images_xy[:, 0] - lens.lens_xy[0]) * 0.05)
    # the brightest image is where it was, at the survey's seeing
    c = (n - 1) / 2
    smooth = gaussian_filter(r["z"], 1.5)
    iy, ix = np.unravel_index(np.argmax(smooth), smooth.shape)
    assert np.hypot((ix - c) * s - r["x"][0], (iy - c) * s - r["y"][0]) < 0.2
    # the quasar's flux is qso_z, the lens's in proportion (within 5 sigma of the noise);
    # the blue copy is fainter (the lens is redder than the quasar)
    total_qso = mag_to_flux(19.0, survey.zeropoint)
    expected = total_qso * (1 + GALAXY / flux.sum())
    assert abs(r["z"].sum() - expected) < 5 * np.sqrt(r["var_z"].sum())
    assert r["g"].sum() < r["z"].sum()
    with pytest.raises(ValueError, match="no PSF FWHM known"):
        degrade_real_lens(RealLensImage("x_KECK.fits", "x", "quad", lens.image, 0.05,
                                        lens.lens_xy, lens.images_xy))


def test_the_real_lenses_are_read_with_their_images(shared_data):
    lenses = read_real_lenses(shared_data / "real_lenses")
    assert len(lenses) == 12
    assert sum(lens.kind == "quad" for lens in lenses) == 8
    for lens in lenses:
        assert 0.03 < lens.pixel_scale < 0.14
        ny, nx = lens.image.shape
        assert np.all((lens.images_xy >= 0) & (lens.images_xy < [nx, ny]))


def test_a_resolved_real_quad_degraded_to_ground_seeing_is_found(shared_data):
    """J0607-2152 on HST WFC3/IR (images 0.7-0.9" from the lens, separation 1.6"),
    degraded to 0.7" seeing: a quad lens.  Its images come out 0.1-0.36" from HST's:
    the lens, as bright as the images and blended with them at this seeing, pulls them
    (issue 18 item 6, a joint fit of lens light and point sources, would not)."""
    lens = next(x for x in read_real_lenses(shared_data / "real_lenses")
                if x.file.startswith("J0607-2152_HST"))
    r = degrade_real_lens(lens, seed=0)
    row = classify_object(r["g"], r["z"], r["psf_g"], r["psf_z"], r["pixel_scale"],
                          var_g=r["var_g"], var_z=r["var_z"])
    assert row["is_lens"] and row["kind"] == "quad"
    d = np.hypot(r["x"][:, None] - np.asarray(row["img_x"])[None],
                 r["y"][:, None] - np.asarray(row["img_y"])[None]).min(axis=1)
    assert np.all(d < 0.4) and np.median(d) < 0.25, d


@pytest.mark.parametrize("name", ["MG0414+0534_JWST"])
def test_a_real_quad_whose_lens_centroid_an_image_pulls_is_found_when_recentred(shared_data,
                                                                               name):
    """MG0414+0534 (JWST MIRI) degraded to ground seeing: its lens-light image keeps the
    quasar images' residuals (the images' colours differ), which pull the centroid off
    the lens (0.6-1.1" off).  With the centroid measured again with the images masked
    (``recentre_fwhm``) it is a quad lens, the centre within 0.2" of the lens; without it
    its chi2 is 36.  (RXJ0911+0551 on HST F547M was found so too, through the other
    case of Table 1, until that retry was removed: docs/validation.md.)"""
    from chitah.method.settings import Settings

    lenses = read_real_lenses(shared_data / "real_lenses")
    i = next(k for k, x in enumerate(lenses) if x.file.startswith(name))
    r = degrade_real_lens(lenses[i], seed=i)  # the seed chitah validate uses
    rows = {}
    for key, settings in (("off", Settings().with_(recentre_fwhm=0.0)), ("on", Settings())):
        rows[key] = classify_object(r["g"], r["z"], r["psf_g"], r["psf_z"], r["pixel_scale"],
                                    var_g=r["var_g"], var_z=r["var_z"], settings=settings)
    assert rows["on"]["is_lens"] and rows["on"]["kind"] == "quad", rows["on"]["flags"]
    assert not rows["off"]["is_lens"] and rows["off"]["chi2"] > 10 * rows["on"]["chi2"]
    # the recentred centroid is nearer the lens
    lens_off = np.hypot(rows["off"]["light_x"], rows["off"]["light_y"])
    assert np.hypot(rows["on"]["light_x"], rows["on"]["light_y"]) < lens_off
