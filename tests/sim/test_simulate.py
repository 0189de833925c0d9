"""The mock generator: physics of the mocks, populations, determinism."""

import hashlib

import numpy as np
import pytest
from numpy.testing import assert_allclose

from chitah.evaluation.study import write_mocks
from chitah.lensmodel.solve import lens_map
from chitah.sim.duds import DUD_KINDS
from chitah.sim.simulate import BRIGHTNESS_GROUPS, SurveyConfig, simulate, truth_table


@pytest.fixture(scope="module")
def sim():
    return simulate(36, 36, 12, seed=7)


def test_images_solve_the_lens_equation(sim):
    t = truth_table(sim["truth"])
    lenses = t[t["type"] != "dud"]
    assert len(lenses) == 72
    for row in lenses:
        n = row["n_images"]
        x = np.asarray(row["img_x"])[:n] - row["light_x"]
        y = np.asarray(row["img_y"])[:n] - row["light_y"]
        off = (row["mass_x"] - row["light_x"], row["mass_y"] - row["light_y"])
        bx, by, *_ = lens_map(x, y, row["theta_e"], row["q"], np.deg2rad(row["pa"]), off,
                              row["gamma1"], row["gamma2"])
        assert_allclose(bx, row["source_x"] - row["light_x"], atol=1e-6)
        assert_allclose(by, row["source_y"] - row["light_y"], atol=1e-6)
        assert n == (4 if row["type"] == "quad" else 2)


def test_fluxes_scale_with_magnification():
    from chitah.sim.simulate import PopulationConfig

    exact = simulate(20, 20, 0, seed=7, population=PopulationConfig(flux_anomaly=0.0))
    for row in truth_table(exact["truth"]):
        n = row["n_images"]
        mu = np.abs(np.asarray(row["img_mu"])[:n])
        mag = np.asarray(row["img_zmag"])[:n]
        assert_allclose(mag - mag.max(), -2.5 * np.log10(mu / mu.min()), atol=1e-9)
        assert_allclose(mag.max(), row["faintest_zmag"], atol=1e-9)
    # with the default 0.2 mag anomalies: the same up to that scatter
    d = []
    for row in truth_table(simulate(60, 60, 0, seed=7)["truth"]):
        n = row["n_images"]
        m = np.asarray(row["img_zmag"])[:n] + 2.5 * np.log10(np.abs(row["img_mu"][:n]))
        d.extend(m - m.mean())
    assert 0.1 < np.std(d) < 0.25


def test_groups_classes_and_duds_are_populated():
    t = truth_table(simulate(60, 60, 12, seed=3)["truth"])
    for kind in ("quad", "double"):
        sub = t[t["type"] == kind]
        for g in BRIGHTNESS_GROUPS:
            for s in ("large", "small"):
                assert np.sum((sub["group"] == g) & (sub["sep"] == s)) >= 3, (kind, g, s)
        lo, hi = BRIGHTNESS_GROUPS["faint"]
        faint = sub[sub["group"] == "faint"]["faintest_zmag"]
        assert np.all((faint >= lo) & (faint <= hi))
        assert np.all((sub["theta_e"] >= 0.3) & (sub["theta_e"] <= 2.5))
        assert np.all((sub["sep"] == "large") == (sub["theta_e"] > 1.1))
    duds = t[t["type"] == "dud"]
    assert set(duds["dud_kind"]) == set(DUD_KINDS)
    assert {1, 2}.issubset(set(t["expected_case"][t["type"] != "dud"]))
    assert t["red_qso"].sum() > 0  # some Case 3/4 lenses


def test_noise_matches_the_stated_depth():
    survey = SurveyConfig()
    sky_g, sky_z = survey.sky_sigma()
    sim = simulate(0, 0, 6, survey=survey, seed=2)
    corner = sim["images"]["z"][:, :6, :6]  # far from the galaxy: sky only
    assert_allclose(corner.std(), sky_z, rtol=0.15)
    assert_allclose(np.sqrt(sim["variances"]["g"][:, 0, 0]), sky_g, rtol=0.05)


def test_same_seed_same_bytes(tmp_path):
    paths = []
    for k in range(2):
        s, t = tmp_path / f"m{k}.h5", tmp_path / f"t{k}.ecsv"
        write_mocks(s, t, n_quads=3, n_doubles=3, n_duds=3, seed=11, progress=False)
        paths.append((s, t))
    digest = [[hashlib.sha256(p.read_bytes()).hexdigest() for p in pair] for pair in paths]
    assert digest[0] == digest[1]
    other = simulate(3, 3, 3, seed=12)["images"]["g"]
    assert not np.allclose(other, simulate(3, 3, 3, seed=11)["images"]["g"])


def test_object_i_does_not_depend_on_the_run_size():
    a = simulate(5, 2, 2, seed=4)
    b = simulate(2, 4, 2, seed=4)
    assert np.array_equal(a["images"]["z"][1], b["images"]["z"][1])  # quad00001
    assert np.array_equal(a["images"]["z"][6], b["images"]["z"][3])  # double00001


@pytest.mark.parametrize(("kwargs", "message"), [
    ({"n_quads": -1}, "n_quads must be >= 0"), ({"n_doubles": 2.5}, "n_doubles must be an integer"),
    ({"n_duds": True}, "n_duds must be an integer"), ({"seed": -3}, "seed must be >= 0")])
def test_simulate_counts_are_checked_by_name(kwargs, message):
    with pytest.raises(ValueError, match=message):
        simulate(**{"n_quads": 0, "n_doubles": 0, "n_duds": 0, **kwargs})


@pytest.mark.parametrize(("change", "message"), [
    ({"pixel_scale": 1e6}, "SurveyConfig.pixel_scale must be >= 0.01 and <= 5.0"),
    ({"pixel_scale": 0.0}, "SurveyConfig.pixel_scale must be >= 0.01"),
    ({"size": 5}, "SurveyConfig.size must be >= 11"), ({"fwhm_z": 0.0}, "fwhm_z must be > 0"),
    ({"psf_size": 31.0}, "SurveyConfig.psf_size must be an integer")])
def test_survey_config_numbers_are_checked_by_name(change, message):
    with pytest.raises(ValueError, match=message):
        SurveyConfig(**change)
