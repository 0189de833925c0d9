"""The lensed quasar host (chitah.sim.host): flux, magnification, rings, frames, lenstronomy."""

import numpy as np
import pytest
from numpy.testing import assert_allclose

from chitah.lensmodel.solve import solve_lens_equation
from chitah.method.psf import gaussian_psf
from chitah.sim.host import lensed_host
from chitah.sim.render import sersic

S = 0.186  # arcsec per pixel
DELTA = np.pad([[1.0]], 1)  # 3 x 3 delta-function PSF
NO_LENS = (1e-6, 1.0, 0.0, (0.0, 0.0), 0.0, 0.0)  # theta_e, q, phi, mass_offset, g1, g2


@pytest.mark.parametrize("n", [1.0, 2.5, 4.0])
@pytest.mark.parametrize("r_eff", [0.1, 0.3])
def test_unlensed_total_is_the_flux(n, r_eff):
    """No lens: the image holds ``flux`` (the stamp misses < 3e-4 of an n=4 profile)."""
    img = lensed_host((201, 201), 100.3, 99.8, S, *NO_LENS, 0.21, -0.13, 250.0, r_eff, n,
                      0.55, 0.7, None)
    assert img.sum() == pytest.approx(250.0, rel=0.01)


def test_unlensed_image_is_render_sersic():
    """Pixel by pixel: same centre (light centre + source offset), pa, r_eff and PSF."""
    cx, cy, bx, by, pa = 21.3, 20.6, 0.4, -0.25, 0.5
    psf = gaussian_psf(15, 1.2 / S)
    img = lensed_host((43, 43), cx, cy, S, *NO_LENS, bx, by, 100.0, 0.3, 1.0, 0.4, pa, psf)
    ref = sersic((43, 43), cx + bx / S, cy + by / S, 100.0, 0.3 / S, 1.0, 0.4, pa, psf=psf,
                 oversample=15)
    assert np.abs(img - ref).max() < 0.005 * ref.max()
    # the comparison sees the orientation: the mirrored source does not match
    mirrored = sersic((43, 43), cx + bx / S, cy + by / S, 100.0, 0.3 / S, 1.0, 0.4, -pa,
                      psf=psf, oversample=15)
    assert np.abs(img - mirrored).max() > 0.05 * ref.max()


@pytest.mark.parametrize("angle", [0.0, 2.2])
def test_small_source_has_the_point_source_magnification_of_an_sis(angle):
    """SIS, beta = theta_e / 2: |mu+| + |mu-| = 2 theta_e / beta = 4."""
    te, flux = 1.2, 10.0
    bx, by = 0.5 * te * np.cos(angle), 0.5 * te * np.sin(angle)
    img = lensed_host((51, 51), 25.2, 24.9, S, te, 1.0, 0.0, (0.0, 0.0), 0.0, 0.0, bx, by,
                      flux, 0.05, 1.0, 1.0, 0.0, DELTA)
    assert img.sum() / flux == pytest.approx(4.0, rel=0.02)


def test_centred_source_makes_an_einstein_ring():
    """Source behind the mass centre, no PSF: the flux-weighted ring radius is theta_e."""
    te, off = 1.3, (0.12, -0.07)
    cx, cy = 21.4, 20.8
    img = lensed_host((43, 43), cx, cy, S, te, 1.0, 0.0, off, 0.0, 0.0, *off, 5.0, 0.1, 1.0,
                      1.0, 0.0, DELTA)
    yy, xx = np.indices(img.shape)
    r = np.hypot((xx - cx) * S - off[0], (yy - cy) * S - off[1])
    radius = np.sum(r * img) / img.sum()
    assert abs(radius - te) < 0.1 * S
    # a ring: the light is spread evenly in azimuth about the mass centre
    az = np.arctan2((yy - cy) * S - off[1], (xx - cx) * S - off[0])
    quarters = [img[(az >= a) & (az < a + np.pi / 2)].sum() for a in (-np.pi, -np.pi / 2, 0, 1.5)]
    assert_allclose(quarters, img.sum() / 4, rtol=0.05)


def test_images_of_the_source_centre_are_where_the_lens_equation_puts_them():
    """Frames: light-centre origin, mass offset, shear, source offset, x = column."""
    te, q, phi, off, g = 1.1, 0.7, 0.4, (0.1, -0.06), (0.04, -0.03)
    b = (off[0] + 0.35, off[1] + 0.2)
    cx, cy = 21.3, 20.7
    im = solve_lens_equation(*b, te, q, phi, off, *g)
    assert len(im) == 2
    img = lensed_host((43, 43), cx, cy, S, te, q, phi, off, *g, *b, 1.0, 0.05, 1.0, 1.0, 0.0,
                      DELTA)
    for x, y in zip(cx + im.x / S, cy + im.y / S, strict=True):
        i, j = round(y), round(x)
        box = img[i - 3:i + 4, j - 3:j + 4]
        k, m = np.unravel_index(np.argmax(box), box.shape)
        assert abs(k - 3) <= 1 and abs(m - 3) <= 1


# --- independent reference: lenstronomy -----------------------------------------------------


@pytest.mark.parametrize(("n", "r_eff", "supersampling"), [(1.0, 0.2, 9), (2.0, 0.3, 9),
                                                          (4.0, 0.1, 45)])
def test_matches_lenstronomy(n, r_eff, supersampling):
    """Same lens, source and grid; lenstronomy's uniform supersampling needs 45 per pixel
    side to resolve the cusp of a compact n = 4 source (at 9 it is 13% of the peak off)."""
    pytest.importorskip("lenstronomy", reason="lenstronomy is a test-only cross-check")
    from lenstronomy.Data.imaging_data import ImageData
    from lenstronomy.Data.psf import PSF
    from lenstronomy.ImSim.image_model import ImageModel
    from lenstronomy.LensModel.lens_model import LensModel
    from lenstronomy.LightModel.light_model import LightModel

    shape, cx, cy = (43, 43), 21.3, 20.6
    te, q, phi, off, g1, g2 = 1.1, 0.65, 0.7, (0.08, -0.05), 0.05, -0.03
    bx, by, flux, q_src, pa_src = 0.15, 0.1, 40.0, 0.6, 2.0
    img = lensed_host(shape, cx, cy, S, te, q, phi, off, g1, g2, bx, by, flux, r_eff, n,
                      q_src, pa_src, None)
    # lenstronomy: pixel (col, row) at ((col - cx) S, (row - cy) S); theta_E = sqrt(q) theta_e,
    # R_sersic = sqrt(q_src) r_eff (product average), amp = surface brightness at R_sersic
    data = ImageData(image_data=np.zeros(shape), transform_pix2angle=S * np.eye(2),
                     ra_at_xy_0=-cx * S, dec_at_xy_0=-cy * S)

    def e12(axis_ratio, angle):
        e = (1 - axis_ratio) / (1 + axis_ratio)
        return e * np.cos(2 * angle), e * np.sin(2 * angle)

    e1, e2 = e12(q, phi)
    kw_lens = [{"theta_E": np.sqrt(q) * te, "e1": e1, "e2": e2, "center_x": off[0],
                "center_y": off[1]},
               {"gamma1": g1, "gamma2": g2, "ra_0": off[0], "dec_0": off[1]}]
    light = LightModel(["SERSIC_ELLIPSE"])
    s1, s2 = e12(q_src, pa_src)
    kw_src = {"amp": 1.0, "R_sersic": np.sqrt(q_src) * r_eff, "n_sersic": n, "e1": s1,
              "e2": s2, "center_x": bx, "center_y": by}
    kw_src["amp"] = flux / light.total_flux([kw_src])[0]
    model = ImageModel(data, PSF(psf_type="NONE"), lens_model_class=LensModel(["SIE", "SHEAR"]),
                       source_model_class=light,
                       kwargs_numerics={"supersampling_factor": supersampling})
    ref = model.image(kwargs_lens=kw_lens, kwargs_source=[kw_src])
    assert img.sum() == pytest.approx(ref.sum(), rel=0.01)
    assert np.abs(img - ref).max() < 0.03 * ref.max()
