"""End-to-end classification of synthetic cutouts, the retry, and bad input."""

import numpy as np
import pytest
from synth import QSO_RED_GZ, make_system

from chitah.classify import classify_batch, classify_object
from chitah.settings import Settings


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
    assert (n["status"] == "ok").all()
    assert n["is_lens"].sum() <= 2  # chance alignments can fit (paper Fig. 6 e, f)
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


def test_a_first_stage_double_is_retried_and_loses_to_a_quad():
    s = make_system("quad", qso_gz=QSO_RED_GZ, qso_z=21.5, theta_e=1.4)
    args = (s.g[None], s.z[None], s.psf_g, s.psf_z, 0.186)
    first = classify_batch(*args, stage="first")
    fake = first.copy()  # pretend Cases 1/2 had found a double lens
    fake["kind"] = fake["kind_1"] = "double"
    fake["chi2"] = fake["chi2_1"] = 0.5
    fake["status"] = fake["status_1"] = "ok"
    fake["is_lens"] = True
    new = classify_batch(*args, stage="retry", previous=fake)[0]
    assert new["status_2"] == "ok" and new["kind"] == "quad" and new["attempt"] == 2
    assert new["is_lens"] and new["kind_1"] == "double" and new["chi2_1"] == 0.5
    paper = classify_batch(*args, stage="retry", previous=fake,
                           settings=Settings.paper())[0]
    assert paper["status_2"] == "" and paper["kind"] == "double"  # the first lens wins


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
