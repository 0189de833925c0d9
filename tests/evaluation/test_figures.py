"""Diagnostic figures, contact sheets, exports (rendered headless with Agg)."""

import numpy as np
import pytest
from matplotlib.path import Path as MPath
from PIL import Image
from synth import make_system

from chitah.columns import FLAGS
from chitah.evaluation.figures import (
    FLAG_NOTES,
    candidate_figure,
    chi2_figure,
    contact_sheet,
    flag_names,
    format_chi2,
    separated_images,
    true_colour,
    truth_words,
)
from chitah.method.classify import classify_object, replay_image_stage
from chitah.method.settings import Settings


def test_candidate_figure_draws_the_catalogue_numbers(tmp_path):
    s = make_system("quad", theta_e=1.3, seed=4)
    row = classify_object(s.g, s.z, s.psf_g, s.psf_z, 0.186)
    out = tmp_path / "c.png"
    drawn = candidate_figure(out, s.g, s.z, row, pixel_scale=0.186, psf_g=s.psf_g,
                             psf_z=s.psf_z, dpi=100)
    with Image.open(out) as im:
        assert im.format == "PNG" and im.size == (1400, 820)  # 14 x 8.2 inches at 100 dpi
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
    assert ff / np.min(row["img_flux"]) < 0.3
    # the model's images of its source fall on the fitted ones
    mx, my = drawn["model_images"]
    ix, iy = np.asarray(row["img_x"]), np.asarray(row["img_y"])
    d = np.hypot(mx[:, None] - ix[None], my[:, None] - iy[None])
    assert len(mx) >= 4 and np.all(d.min(axis=0) < 0.1)
    # every marker drawn has its legend entry
    assert set(drawn["legend"]) >= {
        "lens-light centroid", "fitted point sources (area ~ flux)", "critical curve",
        "caustic (source plane)", "mass centre", "images mapped to the source plane",
        "model images of its source", "point sources (on the residual)",
        "brightest point source left"}
    assert drawn["heading"][1].startswith("quad lens candidate")
    assert format_chi2(row["chi2"]) in drawn["heading"][1]


def test_the_heading_says_what_a_candidate_is_and_what_puts_it_in_doubt(tmp_path):
    s = make_system("double", seed=2)
    row = dict(classify_object(s.g, s.z, s.psf_g, s.psf_z, 0.186))
    row.update(id="d1", kind="double", is_lens=True, chi2=5.24e-8,
               flags=FLAGS["theta_e_beyond"] | FLAGS["templates"])
    d = candidate_figure(tmp_path / "d.png", s.g, s.z, row, pixel_scale=0.186, psf_g=s.psf_g,
                         psf_z=s.psf_z, truth={"type": "dud", "id": "inj7"})
    title, verdict, truth, *warnings = d["heading"]
    assert title == "d1" and "5.24e-08" in verdict and "0.00" not in verdict
    assert truth == "false candidate: an injected look-alike (inj7)"
    # the flag that puts the fit in doubt is a warning line; the one of how it was fitted
    # (templates) is not
    assert warnings == ["WARNING theta_e_beyond: " + FLAG_NOTES["theta_e_beyond"][1]]
    assert truth_words({"type": "quad", "id": "inj1"})[0] == "injected quad lens (inj1)"
    assert truth_words({"type": "", "id": ""})[0] == "false candidate: no injected lens here"
    assert truth_words(None) is None


def test_a_figure_drawn_on_the_reused_frame_is_the_figure_drawn_afresh(tmp_path):
    """The frame of the candidate figure is made once per layout and process and only
    what belongs to a candidate is drawn again: whatever came before (a heading of more
    lines, a failed object without separated images), a candidate's figure has the
    pixels of its figure on a new frame; another dpi draws all of it."""
    from chitah.evaluation import canvas

    q, d = make_system("quad", theta_e=1.3, seed=4), make_system("double", seed=2)
    rq = classify_object(q.g, q.z, q.psf_g, q.psf_z, 0.186)
    rd = dict(classify_object(d.g, d.z, d.psf_g, d.psf_z, 0.186))
    rd.update(flags=FLAGS["theta_e_beyond"] | FLAGS["at_bound"])  # two warning lines
    failed = dict(rd, case=0, kind="none", status="no_peak", is_lens=False, flags=0)
    cases = {"q": (q, rq, {}), "d": (d, rd, {"truth": {"type": "dud", "id": "i"}}),
             "f": (d, failed, {})}

    def draw(name, path, **more):
        s, row, kw = cases[name]
        candidate_figure(tmp_path / path, s.g, s.z, row, pixel_scale=0.186, psf_g=s.psf_g,
                         psf_z=s.psf_z, **kw, **more)
        with Image.open(tmp_path / path) as im:
            return np.asarray(im.convert("RGBA"))

    fresh = {}
    for name in cases:
        canvas._FRAMES.clear()
        fresh[name] = draw(name, f"{name}_fresh.png")
    canvas._FRAMES.clear()
    for k, name in enumerate(("f", "d", "q", "f", "q", "d")):
        assert np.array_equal(draw(name, f"{name}{k}.png"), fresh[name]), (k, name)
    assert len(canvas._FRAMES) == 1
    assert not np.array_equal(fresh["q"], fresh["d"])
    # and the frame's pixels with the candidate's over them are the figure drawn whole
    frame = next(iter(canvas._FRAMES.values()))
    frame.fig.canvas.draw()
    assert np.array_equal(np.asarray(frame.fig.canvas.buffer_rgba())[..., :3],
                          fresh["d"][..., :3])
    small = draw("q", "q_dpi.png", dpi=50)
    assert small.shape == (410, 700, 4)
    assert np.array_equal(draw("q", "q_again.png"), fresh["q"])


def test_flags_and_chi2_in_words():
    assert set(FLAG_NOTES) == set(FLAGS)  # a new flag needs its words on the figures
    assert FLAG_NOTES["at_bound"][0] and FLAG_NOTES["theta_e_beyond"][0]
    assert not FLAG_NOTES["templates"][0]
    assert flag_names(FLAGS["at_bound"] | FLAGS["edge"]) == ["edge", "at_bound"]
    assert [format_chi2(v) for v in (5.24e-8, 0.0012, 0.36, 12.345, 1234.5)] == \
        ["5.24e-08", "0.0012", "0.36", "12.3", "1.23e+03"]


def test_true_colour_shows_g_minus_z_on_one_stretch():
    rng = np.random.default_rng(0)
    yy, xx = np.mgrid[:43, :43]
    blob = np.exp(-((xx - 21) ** 2 + (yy - 21) ** 2) / 8.0)

    def colour(flux_g, flux_z, noise):
        g = flux_g * blob + rng.normal(0, noise, blob.shape)
        z = flux_z * blob + rng.normal(0, noise, blob.shape)
        rgb = true_colour(g, z)
        assert rgb.shape == (43, 43, 3) and rgb.min() >= 0 and rgb.max() <= 1
        r, _, b = rgb[19:24, 19:24].reshape(-1, 3).mean(axis=0)
        return r / b

    red = colour(100.0, 600.0, 1.0)  # g - z ~ 1.9: a red galaxy
    grey = colour(300.0, 300.0, 1.0)  # g - z = 0
    assert red > 3 and grey == pytest.approx(1, abs=0.1)
    # the colour is the object's, not each band's signal-to-noise: the same object at
    # another brightness has the same colour
    assert colour(1000.0, 6000.0, 1.0) == pytest.approx(red, rel=0.1)
    # zeropoints put the bands on one scale: g counts at zeropoint 31 are 2.5x those at 30
    g, z = 250.0 * blob, 100.0 * blob
    r, _, b = true_colour(g, z, (31.0, 30.0))[21, 21]
    assert r == pytest.approx(b, rel=0.05)


def test_contact_sheet_frames_and_the_chi2_figure(tmp_path):
    s = make_system("quad", seed=1)
    contact_sheet(tmp_path / "sheet.png", [(s.g, s.z)] * 3,
                  ["a\n\u03c7\u00b2 = 0.36\ninjected quad", "b\nfalse", "c\nWARNING at_bound"],
                  frames=["green", "red", None], legend=[("green", "injected lens")], ncol=3)
    chi2_figure(tmp_path / "chi2.png", [0.5, 2.0, 9.0, 0.2], ["quad", "quad", "double", "double"],
                is_lens=[True, False, False, True])
    for name in ("sheet.png", "chi2.png"):
        with Image.open(tmp_path / name) as im:
            assert im.format == "PNG" and im.size[0] > 500
    with Image.open(tmp_path / "sheet.png") as im:  # the frames are drawn in their colours
        px = np.asarray(im.convert("RGB")).reshape(-1, 3).astype(int)
    assert np.sum((px[:, 1] > 100) & (px[:, 0] < 50) & (px[:, 2] < 50)) > 500  # green
    assert np.sum((px[:, 0] > 200) & (px[:, 1] < 50) & (px[:, 2] < 50)) > 500  # red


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


def test_funnel_figure_with_and_without_the_fates(tmp_path):
    from chitah.evaluation.plots import funnel_figure

    funnel = {"detected": 1168, "after magnitude": 515, "cut out": 330, "candidates": 36}
    fates = [{"type": "quad", "stage": "candidate"}, {"type": "dud", "stage": "rejected"}]
    funnel_figure(tmp_path / "f1.png", funnel, fates, title="loss funnel of release r")
    funnel_figure(tmp_path / "f2.png", funnel)
    with Image.open(tmp_path / "f1.png") as a, Image.open(tmp_path / "f2.png") as b:
        assert a.size[0] > b.size[0] > 300  # the fates panel beside the counts
