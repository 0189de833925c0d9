"""Flux anomalies measured on the CASTLES quads, and the realistic mock population."""

import numpy as np
import pytest
from numpy.testing import assert_allclose

from chitah.sim.anomalies import CASTLES_ANOMALIES, draw_anomalies, measure_anomalies
from chitah.sim.simulate import (
    REALISTIC,
    PopulationConfig,
    SurveyConfig,
    render_lens,
    simulate,
    truth_table,
)


def test_stored_anomalies_are_the_measurement_on_castles(shared_data):
    from chitah.io.lenses import read_known_lenses

    got = measure_anomalies(read_known_lenses(shared_data / "lensed_quasars" / "castles.csv"))
    for parity in ("minimum", "saddle"):
        assert_allclose(got[parity], CASTLES_ANOMALIES[parity], atol=0.006)
    # the systems a smooth SIE + shear does not describe are left out, with the reason
    assert set(got["skipped"]) == {"PMNJ0134-0931", "HE0230-2130", "HST14176+5226"}
    assert all("chi2" in why for why in got["skipped"].values())


def test_measurement_recovers_an_injected_anomaly():
    """A quad made from a known SIE + shear, one saddle 1 mag fainter: measured back."""
    from chitah.io.lenses import KnownLens
    from chitah.lensmodel.solve import solve_lens_equation

    im = solve_lens_equation(0.05, 0.03, 1.2, 0.7, 0.4, (0.0, 0.0), 0.05, -0.02)
    assert len(im) == 4
    mags = 19.0 - 2.5 * np.log10(np.abs(im.magnification))
    saddle = int(np.flatnonzero(im.magnification < 0)[0])
    mags[saddle] += 1.0
    lens = KnownLens("mock", list("ABCD"), im.x, im.y, {"F814W": mags}, ["G"],
                     np.zeros(1), np.zeros(1), {}, "AB")
    got = measure_anomalies({"mock": lens})
    a = np.array(got["minimum"] + got["saddle"])
    assert got["systems"] == ["mock"]
    # median-centred: the faint saddle stands out by 1 mag from the other three
    assert np.max(got["saddle"]) - np.median(a) == pytest.approx(1.0, abs=0.02)
    assert np.sort(np.abs(a))[:3] == pytest.approx([0, 0, 0], abs=0.02)


def test_draws_come_from_the_pool_of_each_image_parity():
    rng = np.random.default_rng(3)
    mu = np.array([4.0, -3.0, 2.5, -1.0] * 200)
    a = draw_anomalies(rng, mu, {"minimum": (0.0,), "saddle": (2.0,)})
    assert abs(np.mean(a[mu > 0])) < 0.02 and np.mean(a[mu < 0]) == pytest.approx(2.0, abs=0.02)
    assert 0.03 < np.std(a[mu > 0]) < 0.07  # the jitter


def _anomalies(truths):
    out, saddle = [], []
    for row in truths:
        n = row["n_images"]
        mu = np.asarray(row["img_mu"])[:n]
        m = np.asarray(row["img_zmag"])[:n] + 2.5 * np.log10(np.abs(mu))
        out.extend(m - np.median(m))
        saddle.extend(mu < 0)
    return np.array(out), np.array(saddle)


def test_realistic_population_has_heavy_tailed_anomalies_and_faint_saddles():
    study, _ = _anomalies(truth_table(simulate(40, 0, 0, seed=21)["truth"]))
    real, saddle = _anomalies(truth_table(simulate(40, 0, 0, seed=21,
                                                   population=REALISTIC)["truth"]))
    assert np.mean(np.abs(study) > 0.5) < 0.06
    assert np.mean(np.abs(real) > 0.5) > 0.15
    assert np.mean(real[saddle]) > np.mean(real[~saddle]) + 0.1


def test_a_lensed_host_adds_its_light_and_is_recorded():
    survey = SurveyConfig()
    psfs = survey.psfs()
    runs = {}
    for frac in (0.0, 1.0):
        pop = PopulationConfig(host_fraction=frac, neighbour_probability=0.0)
        runs[frac] = render_lens(np.random.default_rng([5, 1, 0]), "quad", survey, pop, psfs)
    (img0, t0), (img1, t1) = runs[0.0], runs[1.0]
    assert np.isnan(t0["host_zmag"]) and np.isfinite(t1["host_zmag"])
    assert t0["img_zmag"] == t1["img_zmag"]  # the same lens; only the host added
    host_z = img1["z"] - img0["z"]
    assert host_z.min() > -1e-6 * host_z.max()
    unlensed = 10 ** (-0.4 * (t1["host_zmag"] - survey.zeropoint))
    # a lensed quad's host is magnified (total magnification of a quad > 4), and most of
    # it falls inside the 8" cutout
    assert 2.0 * unlensed < host_z.sum()
    assert img1["g"].sum() > img0["g"].sum()


def test_population_names_its_bad_values():
    with pytest.raises(ValueError, match="anomalies must be 'gaussian' or 'castles'"):
        PopulationConfig(anomalies="student")
    with pytest.raises(ValueError, match="host_fraction"):
        PopulationConfig(host_fraction=1.5)
