"""Diagnostic figures, contact sheets, exports (rendered headless with Agg)."""

import numpy as np
import pytest
from matplotlib.path import Path as MPath
from PIL import Image
from synth import make_system

from chitah.columns import FLAGS
from chitah.evaluation.figures import candidate_figure, chi2_figure, contact_sheet, separated_images
from chitah.method.classify import classify_object, replay_image_stage
from chitah.method.settings import Settings


def test_candidate_figure_draws_the_catalogue_numbers(tmp_path):
    s = make_system("quad", theta_e=1.3, seed=4)
    row = classify_object(s.g, s.z, s.psf_g, s.psf_z, 0.186)
    out = tmp_path / "c.png"
    drawn = candidate_figure(out, s.g, s.z, row, pixel_scale=0.186, psf_g=s.psf_g,
                             psf_z=s.psf_z, dpi=100)
    with Image.open(out) as im:
        assert im.format == "PNG" and im.size == (2000, 380)  # 20 x 3.8 inches at 100 dpi
    assert np.array_equal(drawn["images"][0], row["img_x"])
    assert np.array_equal(drawn["images"][1], row["img_y"])
    assert drawn["center"] == (row["light_x"], row["light_y"])
    cx, cy = drawn["critical"]
    assert cx[0] == cx[-1] and cy[0] == cy[-1]
    assert MPath(np.column_stack([cx, cy])).contains_point((row["mass_x"], row["mass_y"]))
    # the four mapped sources coincide for a lens (chi2 ~ 0)
    bx, by = drawn["sources"]
    assert np.hypot(bx - bx.mean(), by - by.mean()).max() < 0.1
    # the point sources take the quasar's light: little is left at the images
    res = drawn["residual"]
    assert res.shape == s.z.shape
    ij = np.round(np.column_stack([row["img_y"], row["img_x"]]) / 0.186 + 21).astype(int)
    q_img = separated_images(s.g, s.z, s.psf_g, s.psf_z, row["case"])[0]
    assert np.all(np.abs(res[ij[:, 0], ij[:, 1]]) < 0.1 * q_img[ij[:, 0], ij[:, 1]])
    ff = drawn["fifth"][2]  # no fifth source: noise, well below the faintest image
    assert ff / np.min(row["img_flux"]) == pytest.approx(row["fifth_frac"], abs=0.1)
    assert row["fifth_frac"] < 0.3


def test_figure_of_a_failed_object_and_sheets(tmp_path):
    s = make_system("quad", seed=1)
    row = {"id": "x", "kind": "none", "case": 0, "status": "no_peak"}
    d = candidate_figure(tmp_path / "f.png", s.g, s.z, row, pixel_scale=0.186, psf_g=s.psf_g,
                         psf_z=s.psf_z)
    assert d["images"] is None and d["critical"] is None
    contact_sheet(tmp_path / "sheet.png", [(s.g, s.z)] * 3, ["a", "b", "c"], ncol=3)
    chi2_figure(tmp_path / "chi2.png", [0.5, 2.0, 9.0, 0.2], ["quad", "quad", "double", "double"])
    for name in ("sheet.png", "chi2.png"):
        with Image.open(tmp_path / name) as im:
            assert im.format == "PNG" and im.size[0] > 200


def test_the_figure_replays_the_image_stage_the_row_was_classified_with():
    s = make_system("quad", theta_e=1.3, seed=4)
    no_refit = Settings(refit_below=0.0)  # (its sources are the refit's: not replayed)
    row = classify_object(s.g, s.z, s.psf_g, s.psf_z, 0.186, settings=no_refit)
    assert row["case"] in (1, 2) and not row["flags"] & FLAGS["refit_at_model"]
    a = replay_image_stage(s.g, s.z, s.psf_g, s.psf_z, 0.186, row, settings=no_refit)
    assert a.case == row["case"] and a.kind == row["kind"]
    np.testing.assert_array_equal(a.x, row["img_x"])  # the very sources classified
    np.testing.assert_array_equal(a.flux, row["img_flux"])
    # an attempt accepted with the other case of its hypothesis (flag other_case) was
    # separated with that case: the replay forces the row's case, not the one D1 picks
    q_own = separated_images(s.g, s.z, s.psf_g, s.psf_z, row["case"])[0]
    q_other = separated_images(s.g, s.z, s.psf_g, s.psf_z, 3 - row["case"])[0]
    np.testing.assert_array_equal(q_own, a.separated[0])
    assert np.nanmax(np.abs(q_other - q_own)) > 0.01 * np.nanmax(q_own)
    # a row accepted with the lens-residual templates: they are fitted again and taken
    # out of the residual the figure shows, as the checks saw it
    plain = replay_image_stage(s.g, s.z, s.psf_g, s.psf_z, 0.186, {**row, "flags": 0})
    tpl = replay_image_stage(s.g, s.z, s.psf_g, s.psf_z, 0.186,
                             {**row, "flags": FLAGS["templates"]})
    np.testing.assert_array_equal(plain.phot.points_only(), plain.phot.q)
    assert np.nanmax(np.abs(tpl.phot.points_only() - tpl.phot.q)) > 0
    assert replay_image_stage(s.g, s.z, s.psf_g, s.psf_z, 0.186, {"case": 0, "flags": 0}) \
        is None
