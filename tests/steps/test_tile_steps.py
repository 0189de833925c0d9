"""The per-tile steps (chitah.steps.tile) on real and broken input."""

import json
import os

import numpy as np

from chitah.io.tiles import read_image
from chitah.method.psf import psf_fwhm
from chitah.steps.tile import _is_psfex, psf_step


def test_real_legacy_survey_psfex_files_as_psf_files(shared_data, tmp_path):
    """BASS/MzLS merged PSFEx files name their columns in lower case (``psf_mask``) and
    keep the polynomial keywords as columns: read as PSFEx, evaluated at the tile."""
    src = shared_data / "real_imaging"
    for band, name, scale in (("g", "bass_g", 0.454), ("z", "mzls_z", 0.26)):
        ccd = "ccd4" if band == "g" else "ccd3"
        for suffix, new in (("_image", ""), ("_invvar", "_invvar"), ("_dq", "_dq")):
            os.symlink(src / f"{name}_{ccd}{suffix}.fits", tmp_path / f"field_{band}{new}.fits")
        user = src / f"{name}_psfex.fits"
        assert _is_psfex(user)
        out = tmp_path / f"psf_{band}.fits"
        info = psf_step(tmp_path, "field", band, None, out, tmp_path / f"psf_{band}.json",
                        user_psf=str(user))
        assert info["method"] == "psfex"
        assert json.loads((tmp_path / f"psf_{band}.json").read_text())["method"] == "psfex"
        psf = read_image(out)[0]
        assert psf.ndim == 2 and psf.shape[0] % 2 == 1 and abs(psf.sum() - 1) < 1e-5
        assert 0.7 < psf_fwhm(psf) * scale < 2.5
        assert np.isclose(info["fwhm_arcsec"], psf_fwhm(psf) * scale, rtol=1e-2)
