"""End-to-end classification of synthetic cutouts, the retry, and bad input."""

from pathlib import Path

import numpy as np
import pytest
from synth import QSO_RED_GZ, SCALE, make_system

from chitah.columns import FLAGS
from chitah.method.alternatives import Recentred
from chitah.method.classify import classify_batch, classify_object
from chitah.method.settings import Settings

DATA = Path(__file__).parents[1] / "data"


def _study_mock(name):
    """Images, PSFs and variances of a stored study mock, and the file's arrays."""
    m = np.load(DATA / f"{name}.npz")
    args = [m[k].astype(float) for k in ("g", "z", "psf_g", "psf_z")]
    return args, {k: m[k].astype(float) for k in ("var_g", "var_z")}, m


def _stack(systems):
    return (np.array([s.g for s in systems]), np.array([s.z for s in systems]),
            systems[0].psf_g, systems[0].psf_z)


def test_quads_doubles_and_non_lenses():
    quads = [make_system("quad", theta_e=te, seed=i) for i, te in enumerate([0.9, 1.3, 1.8])]
    doubles = [make_system("double", theta_e=te, seed=10 + i)
               for i, te in enumerate([1.0, 1.4, 1.9])]
    rng = np.random.default_rng(5)
    duds = [make_system("none", seed=20 + i,
                        positions=(21 + rng.uniform(-12, 12, k), 21 + rng.uniform(-12, 12, k)))
            for i, k in enumerate([2, 3, 4, 4, 3, 2, 4, 3])]
    g, z, pg, pz = _stack(quads + doubles + duds)
    rows = classify_batch(g, z, pg, pz, 0.186, ids=[f"o{i}" for i in range(len(g))])
    assert rows["id"].tolist() == [f"o{i}" for i in range(len(g))]
    q, d, n = rows[:3], rows[3:6], rows[6:]
    assert (q["kind"] == "quad").all() and (q["chi2"] < 4).all() and q["is_lens"].all()
    assert np.allclose(q["theta_e"], [0.9, 1.3, 1.8], rtol=0.1)
    assert (q["case"] == 1).all() and (q["attempt"] == 1).all()
    assert (d["kind"] == "double").all() and (d["chi2"] < 1).all() and d["is_lens"].all()
    # random points fitted as a quad leave the others of a crowded field behind; where no
    # model has their images the status says so (never "ok" with an infinite chi2)
    assert np.isin(n["status"], ["ok", "no_model"]).all()
    assert np.all(np.isfinite(n["chi2"][n["status"] == "ok"]))
    assert all(r["note"].startswith("no model has an image") and np.isinf(r["chi2"])
               for r in n[n["status"] == "no_model"])
    # chance alignments can fit (paper Fig. 6 e, f); the SIE of doubles, whose ellipticity
    # bends a pair off the line through the centre, accepts one more of these eight
    assert n["is_lens"].sum() <= 3
    sis = classify_batch(g[6:], z[6:], pg, pz, 0.186, settings=Settings(double_model="sis"))
    assert sis["is_lens"].sum() <= 2
    assert sis["is_lens"].sum() <= n["is_lens"].sum()
    first_lens = (n["status_1"] == "ok") & (n["chi2_1"] < np.where(n["kind_1"] == "quad", 4, 1))
    retried = ~first_lens | (n["kind_1"] == "double")  # quad_over_double retries doubles too
    assert ((n["status_2"] != "") == retried).all()


def test_case_3_lens_is_found_by_the_retry():
    s = make_system("quad", qso_gz=QSO_RED_GZ, qso_z=21.5, theta_e=1.4)
    r = classify_object(s.g, s.z, s.psf_g, s.psf_z, 0.186)
    assert r["is_lens"] and r["kind"] == "quad"
    assert r["attempt"] == 2 and r["case"] == 3 and r["case_2"] == 3
    assert not r["chi2_1"] < 4  # attempt 1 (quasar bluer) failed
    no_retry = classify_object(s.g, s.z, s.psf_g, s.psf_z, 0.186,
                               settings=Settings(retry=False))
    assert not no_retry["is_lens"] and np.isnan(no_retry["chi2_2"])


def test_a_first_stage_double_lens_loses_to_a_quad_lens_of_the_retry():
    from chitah.method.attempt import Attempt
    from chitah.method.decision import decide, needs_retry

    double = Attempt("bluer", kind="double", chi2=0.5)
    quad = Attempt("redder", kind="quad", chi2=1.0)
    assert needs_retry(True, "double", Settings())  # the retry runs for it ...
    assert decide(double, quad, Settings()) == 1  # ... and the quad lens wins
    assert not needs_retry(True, "double", Settings.paper())
    assert decide(double, quad, Settings.paper()) == 0  # the paper: the first lens wins
    failed = Attempt("redder", kind="quad", chi2=1.0, status="extended")
    assert decide(double, failed, Settings()) == 0
    poor = Attempt("bluer", kind="quad", chi2=9.0)
    assert decide(poor, Attempt("redder", kind="double", chi2=1.5), Settings()) == 1  # lower score
    assert decide(poor, Attempt("redder", kind="double", chi2=3.0), Settings()) == 0
    assert decide(poor, None, Settings()) == 0


def test_an_alternative_replaces_by_score_but_a_quad_lens_beats_a_double_either_way():
    from chitah.method.attempt import Attempt
    from chitah.method.decision import replaces

    quad_lens = Attempt("bluer", kind="quad", chi2=3.0)  # score 0.75
    good_double = Attempt("bluer", kind="double", chi2=0.1)  # score 0.1
    assert not replaces(quad_lens, good_double, Settings())  # the quad lens stays
    assert replaces(quad_lens, good_double, Settings(quad_over_double=False))  # by score
    failed_quad = Attempt("bluer", kind="quad", chi2=65.0)
    assert replaces(failed_quad, good_double, Settings())  # a failed quad gives way
    assert replaces(good_double, quad_lens, Settings())  # a quad lens over a double lens
    assert not replaces(good_double, quad_lens, Settings(quad_over_double=False))
    assert not replaces(failed_quad, Attempt("bluer", kind="quad", chi2=70.0), Settings())
    # a vetoed attempt (fitted for the record) gives way to a lens only, keeping its fit
    vetoed = Attempt("bluer", kind="double", chi2=0.01, status="flux_excess")
    assert not replaces(vetoed, failed_quad, Settings())
    assert replaces(vetoed, quad_lens, Settings())
    assert replaces(vetoed, good_double, Settings())


def test_variance_and_thresholds():
    s = make_system("quad", theta_e=1.2)
    r = classify_object(s.g, s.z, s.psf_g, s.psf_z, 0.186, var_g=s.var_g, var_z=s.var_z)
    assert r["is_lens"]
    strict = classify_object(s.g, s.z, s.psf_g, s.psf_z, 0.186,
                             settings=Settings(chi2_quad=r["chi2"] * 0.5))
    assert strict["chi2"] == pytest.approx(classify_object(s.g, s.z, s.psf_g, s.psf_z,
                                                           0.186)["chi2"])
    assert not strict["is_lens"]


def test_bad_objects_get_a_status_and_never_lose_a_row():
    good = make_system("quad")
    g, z, pg, pz = _stack([good] * 6)
    g[1, 10:30, 10:30] = np.nan         # a NaN-filled region over the object
    g[2, 3, 3] = np.inf                  # one bad pixel: still classified, flagged
    g[3], z[3] = 0.0, 0.0                # an all-zero cutout
    z[4] = -np.abs(z[4])                 # nothing bright in z
    rows = classify_batch(g, z, pg, pz, 0.186)
    assert rows.size == 6
    assert rows["status"].tolist()[:5] == ["ok", "nan_pixels", "ok", "blank", "no_peak"]
    assert rows["flags"][2] & 1 and rows["is_lens"][2]
    assert rows["kind"][1] == "none" and rows["kind"][3] == "none"


def test_per_object_psfs_and_a_bad_one():
    s = make_system("quad")
    g, z, pg, pz = _stack([s, s, s])
    psf_g = np.stack([pg, pg, pg])
    psf_z = np.stack([pz, pz * 2, pz])   # object 1: an unnormalised PSF
    rows = classify_batch(g, z, psf_g, psf_z, 0.186)
    assert rows["status"].tolist() == ["ok", "bad_psf", "ok"]
    assert "sum to 1" in rows["note"][1]
    with pytest.raises(ValueError, match="odd"):  # a bad shared PSF: nothing can run
        classify_batch(g, z, pg, np.ones((4, 4)) / 16, 0.186)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"z": np.zeros((2, 43, 41))}, "same shape|one shape"),
        ({"g": np.zeros((2, 42, 42)), "z": np.zeros((2, 42, 42))}, "odd"),
        ({"pixel_scale": -1.0}, "pixel_scale"),
        ({"var_g": np.ones((2, 43, 43))}, "both bands"),
    ],
)
def test_bad_batch_input(kwargs, match):
    s = make_system("quad")
    args = {"g": np.array([s.g, s.g]), "z": np.array([s.z, s.z]), "psf_g": s.psf_g,
            "psf_z": s.psf_z, "pixel_scale": 0.186, **kwargs}
    with pytest.raises(ValueError, match=match):
        classify_batch(args.pop("g"), args.pop("z"), args.pop("psf_g"), args.pop("psf_z"),
                       args.pop("pixel_scale"), **args)


# Image positions and lens-light centroid (arcsec) that Cases 1/2 fitted to three fold
# quads of the Gaussian study mocks (objects 1673, 836 and 810, all within 0.15" of the
# true images).  The SIE minimising the paper's source-plane chi^2 puts their images in
# another topology, from which the image-plane refinement cannot reach every observed one.
FOLDS = [
    ([-1.92, -1.697, 1.115, 0.621], [1.06, 1.435, 1.96, -1.651], [-0.036, 0.034]),
    ([0.509, 0.845, 0.482, -0.8], [-0.609, -0.32, 0.852, 0.025], [-0.158, 0.038]),
    ([-1.016, -0.745, -1.248, 0.824], [0.729, -1.171, 0.456, -0.035], [-0.05, -0.104]),
]


@pytest.mark.parametrize("x, y, c", FOLDS)
def test_tensor_restart_recovers_fold_quads_the_paper_fit_loses(x, y, c):
    from chitah.lensmodel import fit_sie_batch
    from chitah.lensmodel.imageplane import refine_image_plane
    from chitah.method.lensstage import TensorRestart

    x, y, c = np.array([x]), np.array([y]), np.array([c])
    fit = fit_sie_batch(x, y, c)
    assert fit.chi2[0] < 4  # the source plane is fooled ...
    assert np.isinf(refine_image_plane("sie", x, y, c, fit.params, fit.source).chi2[0])
    chi2, n_img, mu, _, _ = TensorRestart().refit("sie", x, y, c, Settings())
    assert chi2[0] < 0.5 and n_img[0] == 4  # ... the tensor start is not
    assert np.all(np.isfinite(mu)) and np.sum(mu[0] < 0) == 2  # two saddle images


def test_a_red_quasar_quad_with_lens_light_on_its_centre():
    """Study mock quad00688 (Gaussian mocks, seed 1; quasar redder than the lens, Case 4):
    the Case 3/4 quasar image keeps lens light on the centre, which takes a point source
    from the faintest image unless the centre is excluded."""
    from chitah.columns import FLAGS

    args, var, m = _study_mock("mock_red_quad_688")
    r = classify_object(*args, 0.186, **var)
    assert r["is_lens"] and r["kind"] == "quad" and r["case"] == 4 and r["attempt"] == 2
    assert r["flags"] & FLAGS["off_centre"]
    d = np.hypot(np.subtract.outer(m["img_x"], r["img_x"]),
                 np.subtract.outer(m["img_y"], r["img_y"])).min(axis=1)
    assert np.all(d < 0.1), d
    # the SIE absorbs the mock's external shear in q: compare circularised radii
    assert abs(r["theta_e_circ"] - float(m["theta_e"])) < 0.1 * float(m["theta_e"])
    plain = classify_object(*args, 0.186, **var, settings=Settings(centre_exclusion=0.0))
    assert not plain["is_lens"]


def test_a_quad_the_rule_calls_a_double_is_fitted_as_a_quad():
    """Study mock quad00095 (Gaussian mocks, seed 1; Case 4): its true fluxes give
    B4/B1 = 0.17 and theta12 = 134 deg, a potential double by the Section 2.3 rule.  The
    same four sources fitted as a quad make a quad lens."""
    from chitah.columns import FLAGS

    args, var, m = _study_mock("mock_quad_faint_b4_95")
    r = classify_object(*args, 0.186, **var)
    assert r["is_lens"] and r["kind"] == "quad" and r["flags"] & FLAGS["quad_of_double"]
    assert r["b4_b1"] < 0.2 and r["theta12"] > 120  # the rule's verdict: double
    d = np.hypot(np.subtract.outer(m["img_x"], r["img_x"]),
                 np.subtract.outer(m["img_y"], r["img_y"])).min(axis=1)
    assert np.sum(d < 0.05) >= 3 and np.all(d < 0.5), d  # the faint B4 sits on the lens
    plain = classify_object(*args, 0.186, **var, settings=Settings(quad_from_double=False))
    assert plain["kind"] == "double"


def test_a_narrow_miss_is_refitted_from_the_model_images():
    """Study mock quad00921 (Gaussian mocks, seed 1; Case 2): point sources restarted at
    the model's image positions fit the data better than the first fit (chi2 3.33,
    mostly the flux term; 4.24 before the flux term forgave a faint saddle) and replace
    it, with the paper's centroid start; at a threshold between the two that turns a
    narrow miss into a lens."""
    from chitah.columns import FLAGS

    args, var, m = _study_mock("mock_quad_refit_921")
    # the paper's centroid start (from the cutout centre the first fit is a lens: 3.5)
    s = Settings(centroid_start="peak", chi2_quad=3.2)
    plain = classify_object(*args, 0.186, **var, settings=s.with_(refit_below=0.0))
    assert plain["kind"] == "quad" and 3.2 <= plain["chi2"] < 8 and not plain["is_lens"]
    r = classify_object(*args, 0.186, **var, settings=s)
    assert r["is_lens"] and r["kind"] == "quad" and r["flags"] & FLAGS["refit_at_model"]
    assert r["chi2"] < plain["chi2"]
    d = np.hypot(np.subtract.outer(m["img_x"], r["img_x"]),
                 np.subtract.outer(m["img_y"], r["img_y"])).min(axis=1)
    assert np.all(d < 0.3), d


def test_flux_term_allows_one_faint_saddle_and_compares_an_unresolved_pair_by_its_sum():
    from chitah.method.lensstage import FluxTerm

    chi2 = FluxTerm.chi2
    mu = np.array([20.0, -19.0, 4.0, -2.0])  # images 2 and 4 are saddles
    x, y = np.array([1.0, 1.1, -1.2, 0.3]), np.array([0.5, 0.35, -0.4, -1.3])
    good = 3.0 * np.abs(mu)
    assert chi2(good, mu, 0.7) < 1e-20
    # a saddle 1.2 mag fainter than the model (microlensing, millilensing) is left out;
    # a minimum as faint, or a saddle as much brighter, is not
    assert chi2(good * np.array([1, 1 / 3, 1, 1]), mu, 0.7) < 1e-20
    assert chi2(good * np.array([1, 1, 1 / 3, 1]), mu, 0.7) > 1.5
    assert chi2(good * np.array([1, 3, 1, 1]), mu, 0.7) > 1.5
    assert chi2(good * np.array([1 / 5, 1, 1, 1 / 5]), mu, 0.7) > 3.9  # and only one
    # a fold pair shared 1:6 (its fluxes swapped between the two images) and a faint
    # saddle: image by image the pair is off, compared as one only the saddle (left out)
    split = good * np.array([1, 1, 1, 1 / 8])
    split[:2] = good[:2].sum() * np.array([1.0, 6.0]) / 7.0
    assert chi2(split, mu, 0.7) > 3.9
    assert chi2(split, mu, 0.7, x, y, 0.4) < 1e-20
    assert chi2(split, mu, 0.7, x, y, 0.1) == chi2(split, mu, 0.7)  # too far to be one


def test_flux_excess_agrees_with_the_sis_fit_of_a_double():
    """For an SIS double fitted to its exact images, r_in / r_out (the check's prediction,
    from the lens centre) is the fitted model's |mu_in / mu_out|: with the model's fluxes
    the excess is 0, with the fluxes swapped (a bright blob at the inner image's place,
    as a galaxy's own centre) it is the model's ratio twice over, and a real anomaly of
    1 mag reads 1 mag."""
    from chitah.lensmodel import fit_sis_batch
    from chitah.method.attempt import Attempt, ImageFit
    from chitah.method.checks import FluxExcess

    theta_e, beta = 1.2, 0.8  # inner image at 0.4", outer at 2.0": |mu| 0.5 and 2.5
    x = np.array([[theta_e + beta, -(theta_e - beta)]])
    fit = fit_sis_batch(x, np.zeros((1, 2)), np.zeros((1, 2)))[0]
    mu = np.abs(fit.magnification)
    np.testing.assert_allclose(mu, [2.5, 0.5], rtol=1e-3)

    def attempt(flux):
        a = Attempt("blue", kind="double", case=1,
                    images=ImageFit(x[0], np.zeros(2), np.asarray(flux, float)))
        a.center = np.zeros(2)
        return a

    good, flipped = attempt(3 * mu), attempt(3 * mu[::-1])
    anomalous = attempt(3 * mu * [1.0, 10**0.4])
    for a in (good, flipped, anomalous):
        FluxExcess().measure(a, Settings())
    assert abs(good.flux_excess) < 1e-3
    assert flipped.flux_excess == pytest.approx(5 * np.log10(mu[0] / mu[1]), abs=1e-3)
    assert anomalous.flux_excess == pytest.approx(1.0, abs=1e-3)


def test_a_vetoed_double_keeps_its_fit_and_redecide_takes_the_veto_back(monkeypatch):
    """Two clean doubles with their inner images made to read 7 mag too bright: each
    row keeps the double's own fit under status "flux_excess" (not a quad alternative's,
    not NaN), is no lens, and re-decided with the veto allowed is the lens it is with the
    veto off."""
    from astropy.table import Table

    from chitah.evaluation.evaluate import accepted
    from chitah.method.checks import FluxExcess

    systems = [make_system("double", theta_e=te, seed=s, qso_z=qz, lens_z=lz)
               for te, s, qz, lz in [(1.2, 1, 22.5, 18.0), (1.6, 3, 22.0, 17.5)]]
    var = {"var_g": np.array([s.var_g for s in systems]),
           "var_z": np.array([s.var_z for s in systems])}
    off = classify_batch(*_stack(systems), SCALE, **var,
                         settings=Settings(max_flux_excess=0.0))
    assert all(off["is_lens"] & (off["kind"] == "double"))
    assert all(off["case"] == 1) and np.all(np.isfinite(off["flux_excess"]))
    real = FluxExcess.excess
    monkeypatch.setattr(FluxExcess, "excess", staticmethod(lambda *a: real(*a) + 7.0))
    rows = classify_batch(*_stack(systems), SCALE, **var, settings=Settings(retry=False))
    assert not any(rows["is_lens"])
    assert list(rows["status_1"]) == ["flux_excess"] * 2
    assert list(rows["kind_1"]) == ["double"] * 2
    np.testing.assert_allclose(rows["chi2_1"], off["chi2_1"], rtol=1e-6)
    assert all("SIS allows" in n for n in rows["note"])
    kind, is_lens, _ = accepted(Table(rows), allow=("flux_excess",))
    assert list(is_lens) == list(off["is_lens"]) and list(kind) == list(off["kind"])


def test_a_star_forming_ring_is_not_taken_for_a_quad():
    """Study mock dud05073, a ring with knots (Gaussian PSF, seed 1): without the extended
    flux limit its knots make a quad lens (chi2 2.1) with 65% of the images' flux left in
    the quasar image about the lens."""
    args, var, _ = _study_mock("mock_ring_5073")
    plain = classify_object(*args, 0.186, **var,
                            settings=Settings(max_extended=0.0))
    assert plain["is_lens"] and plain["kind"] == "quad" and plain["ext_frac"] > 0.5
    r = classify_object(*args, 0.186, **var, settings=Settings(max_extended=0.2))
    assert not r["is_lens"]
    assert r["ext_frac"] < 0.2  # what is left is the template attempt, which fits worse
    assert r["chi2"] > Settings().chi2_quad


def test_centroid_start_at_the_cutout_centre_finds_a_quad():
    """Study mock quad00437.  The paper's start, the brightest pixel of ``L`` under the
    Case 3/4 attempt, sits on a quasar image's residual: the aperture settles 1.7" from
    the lens and neither attempt is a lens.  Started at the cutout centre it finds the
    lens, and the quad is a lens.  So does the paper's start with the centroid measured
    again with the images masked (``recentre_fwhm``)."""
    args, var, _ = _study_mock("mock_quad_0437")
    peak = classify_object(*args, 0.186, **var,
                           settings=Settings(centroid_start="peak", recentre_fwhm=0.0))
    assert np.hypot(peak["light_x"], peak["light_y"]) > 1.0
    assert not peak["is_lens"]
    again = classify_object(*args, 0.186, **var, settings=Settings(centroid_start="peak"))
    assert np.hypot(again["light_x"], again["light_y"]) < 0.2
    assert again["is_lens"] and again["kind"] == "quad"
    centre = classify_object(*args, 0.186, **var,
                             settings=Settings(centroid_start="centre", recentre_fwhm=0.0))
    assert np.hypot(centre["light_x"], centre["light_y"]) < 0.2  # truth: 0.04" from centre
    assert centre["is_lens"] and centre["kind"] == "quad"
    with pytest.raises(ValueError, match="centroid_start"):
        Settings(centroid_start="middle")


def test_the_recentred_centroid_must_move_back_towards_the_galaxy():
    """Survey tile object demo01-00338 (bench_survey seed 202): a field galaxy with blue
    clumps.  Masking the clumps fitted as images carries the centroid 1" away from the
    cutout centre (the galaxy the preselection found): the recentred attempt is then a
    false quad (chi2 1.3 against 4).  Only a move back towards the cutout centre is tried."""
    m = np.load(DATA / "survey_clump_quad_202.npz")
    args = [m[k].astype(float)[None] for k in ("g", "z")] + [
        m[k].astype(float) for k in ("psf_g", "psf_z")]
    kw = dict(var_g=m["var_g"].astype(float)[None], var_z=m["var_z"].astype(float)[None],
              hypotheses=np.array([[bool(m["two_colour"])] * 2]),
              red_point=np.array([bool(m["red_point"])]),
              mag=np.array([float(m["mag"])]))
    row = classify_batch(*args, float(m["pixel_scale"]), **kw)[0]
    assert not row["is_lens"]
    assert not row["flags"] & FLAGS["recentred"]
    rec = Recentred()
    fwhm = 4.0
    assert rec.towards_centre((21.0, 21.0), (25.0, 21.0), (21.0, 21.0), fwhm)  # back home
    assert not rec.towards_centre((27.0, 21.0), (23.0, 21.0), (21.0, 21.0), fwhm)  # away
    assert not rec.towards_centre((22.0, 21.0), (21.5, 21.0), (21.0, 21.0), fwhm)  # too small
    assert rec.towards_centre((22.0, 21.0), (19.0, 21.0), (21.0, 21.0), fwhm)  # near centre


def test_case_conflict_rejects_a_galaxy_core_taken_for_a_cross():
    """Study mock dud00095, a plain galaxy.  Under "quasar redder", case 4 (the quasar
    brighter in z) puts the quasar at the brightest z pixel, the galaxy's core; the
    core's colour residual makes a compact quad lens, and with the quad rejected, a
    double with one image on the lens centre.  Neither is possible in case 4.  (Its
    Case 1 attempt is a false quad too, chi2 3.83, since the flux term forgives a faint
    saddle image: the retry is run for every object here to reach case 4.)"""
    args, var, _ = _study_mock("mock_plain_5095")
    off = classify_object(*args, 0.186, **var,
                          settings=Settings(max_peak_offset=0.0, retry_all=True))
    assert off["case_2"] == 4 and off["status_2"] == "ok" and off["chi2_2"] < 4
    r = classify_object(*args, 0.186, **var, settings=Settings(max_peak_offset=0.5,
                                                               retry_all=True))
    assert r["case_2"] == 4 and r["status_2"] == "case_conflict"
    # the veto is recorded, not written over the fit: the attempt keeps its chi2
    assert np.isfinite(r["chi2_2"]) and r["chi2_2"] < 4
    with pytest.raises(ValueError, match="max_peak_offset"):
        Settings(max_peak_offset=-1.0)


def test_a_ring_of_five_knots_is_a_quad_lens_and_its_fifth_knot_is_drawn(tmp_path):
    """Study mock dud00043 (seed 2), a star-forming ring with more knots than four: four
    of them make a quad lens (chi2 1.3, its extended flux under the limit), and the
    quasar image keeps another knot, 0.8 times as bright as the faintest "image".  The
    veto of such a fifth source was removed (2026-12-18, docs/steps.md: on 1,920 held-out
    mocks it rejected 20 true quads for 6 false ones); the candidate's figure marks
    the fifth knot for the eye, and an old configuration that sets it is told why."""
    from chitah.evaluation.figures import candidate_figure

    args, var, _ = _study_mock("mock_ring_5043")
    r = classify_object(*args, 0.186, **var)
    assert r["is_lens"] and r["kind"] == "quad" and r["ext_frac"] < 0.2
    assert "fifth_frac" not in r
    drawn = candidate_figure(tmp_path / "ring.png", args[0], args[1], r, pixel_scale=0.186,
                             psf_g=args[2], psf_z=args[3], var_g=var["var_g"],
                             var_z=var["var_z"], dpi=100)
    assert drawn["fifth"][2] > 0.6 * np.min(r["img_flux"])  # the knot, marked
    for key in ("max_fifth", "fifth_min_snr"):
        with pytest.raises(ValueError, match=f"'{key}' was removed on 2026-12-18"):
            Settings.from_dict({key: 0.45})


@pytest.mark.parametrize(("band", "value", "where"), [("g", 1e30, (1, 1)), ("z", 1e30, (0, 42)),
                                                      ("z", -1e30, (40, 3))])
def test_an_isolated_extreme_pixel_is_masked_not_classified(band, value, where):
    """One 1e30 pixel in a corner of a clear quad (it made a non-lens with status ok):
    masked as a spike sharper than the PSF, flagged, the classification unchanged."""
    from chitah.columns import FLAGS

    s = make_system("quad", seed=0)
    clean = classify_object(s.g, s.z, s.psf_g, s.psf_z, SCALE, var_g=s.var_g, var_z=s.var_z)
    img = {"g": s.g.copy(), "z": s.z.copy()}
    img[band][where] = value
    r = classify_object(img["g"], img["z"], s.psf_g, s.psf_z, SCALE, var_g=s.var_g,
                        var_z=s.var_z)
    assert clean["is_lens"] and clean["kind"] == "quad" and not clean["flags"] & FLAGS["spike"]
    assert (r["kind"], r["is_lens"], r["status"]) == (clean["kind"], clean["is_lens"], "ok")
    assert r["flags"] & FLAGS["spike"] and r["flags"] & FLAGS["masked"] and r["n_masked"] > 0


def test_clean_cutouts_have_no_spikes():
    """The spike test never fires on clean cutouts (so their rows cannot change): bright
    and faint quasar images, Gaussian and Moffat PSFs, with and without variances."""
    from chitah.method.spikes import isolated_spikes

    for psf in ("gaussian", "moffat"):
        for qso_z in (17.0, 21.0):
            s = make_system("quad", psf=psf, qso_z=qso_z, seed=1, noise=(0.3, 0.5))
            for img, var, p in ((s.g, s.var_g, s.psf_g), (s.z, s.var_z, s.psf_z)):
                assert not isolated_spikes(img[None], var[None], p).any()
                assert not isolated_spikes(img[None], None, p).any()


def test_zero_weight_pixels_say_how_many_which_band_and_why():
    s = make_system("quad", seed=0)
    var_z = s.var_z.copy()
    var_z[15:28, 15:28] = 0.0
    r = classify_object(s.g, s.z, s.psf_g, s.psf_z, SCALE, var_g=s.var_g, var_z=var_z)
    assert r["status"] == "nan_pixels"
    assert "z 169 zero weight" in r["note"] and "core masked" in r["note"], r["note"]
    var_z = s.var_z.copy()
    var_z[20:23, 20:23] = 0.0
    r = classify_object(s.g, s.z, s.psf_g, s.psf_z, SCALE, var_g=s.var_g, var_z=var_z)
    assert r["status"] == "nan_pixels" and "central" in r["note"]
    assert "z 9 zero weight" in r["note"], r["note"]


def test_a_double_whose_bright_image_took_three_sources_is_a_double_lens(monkeypatch):
    """Survey bench object demo03-00452 (seed 303; injected double inj0049, Case 2,
    images z = 17.6 and 20.6 mag, 3" apart, the faint one 0.13" from a z = 18.9 galaxy).
    At S/N ~1000 the measured PSF leaves the bright image's profile unmatched: the fit
    puts three of the four sources on it, 0.2-0.25" apart, theta12 is small and the rule
    says quad (a failed one, theta_e 5.8").  Merged as one image the sources make the
    double it is."""
    import chitah.method.classify as classify_module

    m = np.load(DATA / "survey_split_double_303.npz")
    args = [m[k].astype(float)[None] for k in ("g", "z")] + [
        m[k].astype(float) for k in ("psf_g", "psf_z")]
    kw = dict(var_g=m["var_g"].astype(float)[None], var_z=m["var_z"].astype(float)[None],
              hypotheses=np.array([[bool(m["two_colour"])] * 2]),
              red_point=np.array([bool(m["red_point"])]), mag=np.array([float(m["mag"])]))
    row = classify_batch(*args, float(m["pixel_scale"]), **kw)[0]
    assert row["is_lens"] and row["kind"] == "double"
    assert row["flags"] & FLAGS["merged_double"]
    circ = np.sqrt(float(m["q"])) * float(m["theta_e"])  # the SIS's radius: circularised
    assert abs(row["theta_e"] - circ) < 0.2 * circ, (row["theta_e"], circ)
    without = tuple(p for p in classify_module.PROPOSALS if p.flag != "merged_double")
    monkeypatch.setattr(classify_module, "PROPOSALS", without)
    plain = classify_batch(*args, float(m["pixel_scale"]), **kw)[0]
    assert plain["kind"] == "quad" and not plain["is_lens"]
