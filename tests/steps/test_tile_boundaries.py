"""What the per-tile steps read from a user: a tile's WCS, a user's PSF file, the noise
maps of the two bands; bad input named (file, tile, band)."""

import numpy as np
import pytest
from astropy.io import fits
from astropy.wcs import WCS

from chitah.io.tiles import TileError, open_tile
from chitah.method.psf import gaussian_psf


def _tile(path, scale=0.2, noise=False, n=64):
    w = WCS(naxis=2)
    w.wcs.ctype = ["RA---TAN", "DEC--TAN"]
    w.wcs.crval = [150.0, 2.0]
    w.wcs.crpix = [n / 2, n / 2]
    w.wcs.cd = np.array([[-scale, 0], [0, scale]]) / 3600.0
    hdus = [fits.PrimaryHDU(np.zeros((n, n), np.float32), header=w.to_header())]
    if noise:
        hdus.append(fits.ImageHDU(np.ones((n, n), np.float32), header=w.to_header(),
                                  name="VARIANCE"))
    fits.HDUList(hdus).writeto(path)
    return path


def test_a_tile_whose_wcs_gives_an_absurd_pixel_scale_is_named(tmp_path):
    _tile(tmp_path / "t0_z.fits", scale=1e6)
    with pytest.raises(TileError, match=r"t0_z\.fits: the WCS gives 1e\+06 arcsec per pixel, "
                                        r"outside 0\.01-5\.0"):
        open_tile(tmp_path, "t0", "z")


def test_a_user_psf_with_negative_lobes_is_named_with_its_tile_and_band(tmp_path):
    from chitah.steps.tile import psf_step

    _tile(tmp_path / "t0_z.fits")
    psf = 1.6 * gaussian_psf(21, 3.0) - 0.6 * gaussian_psf(21, 6.0)  # sums to 1
    user = tmp_path / "user_psf.fits"
    fits.PrimaryHDU(psf).writeto(user)
    with pytest.raises(ValueError, match=r"user_psf\.fits: unusable PSF file for tile 't0' "
                                         r"band 'z' \(.*PSF stamp has negative lobes"):
        psf_step(tmp_path, "t0", "z", None, tmp_path / "psf.fits", tmp_path / "psf.json",
                 user_psf=str(user))
    assert not (tmp_path / "psf.fits").exists()


def test_noise_of_one_band_only_warns_naming_both_files(tmp_path):
    from chitah.survey.cutouts import make_cutouts

    _tile(tmp_path / "t0_g.fits", noise=True)
    _tile(tmp_path / "t0_z.fits")
    with open_tile(tmp_path, "t0", "g") as tb, open_tile(tmp_path, "t0", "z") as tr:
        with pytest.warns(UserWarning, match=r"t0_g\.fits has a noise map but .*t0_z\.fits "
                                             r"has none: .*weights pixels uniformly"):
            c = make_cutouts(tb, tr, [150.0], [2.0], 11)
    assert c["var_blue"] is None and c["var_red"] is None
    assert np.all(np.isfinite(c["red"]))
