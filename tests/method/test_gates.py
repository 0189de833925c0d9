"""What the preselection tells the classifier: the colour hypotheses it allows, and the
brightness that bounds a lens's Einstein radius (classify_batch ``hypotheses``,
``red_point``, ``mag``)."""

import numpy as np
import pytest
from synth import QSO_RED_GZ, make_system

from chitah.evaluation.evaluate import accepted
from chitah.method.classify import classify_batch
from chitah.method.settings import Settings


@pytest.fixture(scope="module")
def quad():
    return make_system("quad", theta_e=1.3, qso_z=20.5, lens_z=19.2, seed=11)


def _run(s, **kw):
    return classify_batch(s.g[None], s.z[None], s.psf_g, s.psf_z, 0.186, var_g=s.var_g[None],
                          var_z=s.var_z[None], settings=kw.pop("settings", Settings()), **kw)[0]


def test_a_lens_is_found_with_its_colours_allowed(quad):
    r = _run(quad, hypotheses=np.array([[True, True]]), mag=np.array([18.5]))
    assert r["is_lens"] and r["kind"] == "quad" and r["status"] == "ok"


def test_one_colour_objects_are_not_classified(quad):
    r = _run(quad, hypotheses=np.array([[False, False]]))
    assert r["status"] == "one_colour" and r["kind"] == "none" and not r["is_lens"]
    assert "one colour" in r["note"]
    # without the gate (the paper's method), the same object is classified
    r = _run(quad, hypotheses=np.array([[False, False]]), settings=Settings(two_colour=False))
    assert r["is_lens"]


def test_only_the_allowed_hypotheses_are_tried(quad):
    # "redder" only: the Case 1/2 attempt is not tried, the retry decides
    r = _run(quad, hypotheses=np.array([[False, True]]))
    assert r["status_1"] == "not_tried" and r["attempt"] == 2
    # "bluer" only: no retry even for a non-lens first attempt
    noise = make_system("none", positions=([], []), lens_z=19.5, seed=12)
    r = _run(noise, hypotheses=np.array([[True, False]]))
    assert r["kind_2"] == "none" and r["attempt"] == 1
    with pytest.raises(ValueError, match=r"\(N, 2\) bool array"):
        _run(quad, hypotheses=np.array([True, False]))
    with pytest.raises(ValueError, match=r"red_point must be an \(N,\) bool array"):
        _run(quad, red_point=np.array([True, False]))


def test_a_lens_too_faint_for_its_einstein_radius_is_vetoed_and_keeps_its_fit(quad):
    bright = _run(quad, mag=np.array([18.5]))
    te = bright["theta_e"]
    # just above the limit: mag + 5 log10(theta_e) = light_limit + 0.1
    faint_mag = Settings().light_limit + 0.1 - 5 * np.log10(te)
    r = _run(quad, mag=np.array([faint_mag]))
    assert not r["is_lens"] and r["status"] == "underluminous"
    assert r["chi2"] == pytest.approx(bright["chi2"]) and r["theta_e"] == pytest.approx(te)
    ok = _run(quad, mag=np.array([faint_mag - 0.2]))
    assert ok["is_lens"]
    off = _run(quad, mag=np.array([faint_mag]), settings=Settings(light_limit=0))
    assert off["is_lens"]


def test_a_case_3_4_double_needs_point_like_red_light_and_keeps_its_fit():
    # a red quasar's double beside a bluer galaxy: found under Cases 3/4 ...
    s = make_system("double", theta_e=1.3, qso_z=20.0, lens_z=19.5, qso_gz=QSO_RED_GZ,
                    lens_gz=1.5, seed=20)
    both = np.array([[True, True]])
    r = _run(s, hypotheses=both, red_point=np.array([True]))
    assert r["is_lens"] and r["kind"] == "double" and r["case"] in (3, 4)
    # ... but not where the preselection found its red light extended
    v = _run(s, hypotheses=both, red_point=np.array([False]))
    assert not v["is_lens"] and v["status_2"] == "red_extended" and v["kind_2"] == "double"
    assert v["chi2_2"] == pytest.approx(r["chi2"])  # the fit is recorded
    # re-decided with that veto off, it is the lens again
    from astropy.table import Table

    kind, lens, _ = accepted(Table(np.array([v])), allow=["red_extended"])
    assert lens[0] and kind[0] == "double"
    # the paper's method and the gate off ignore it
    off = _run(s, hypotheses=both, red_point=np.array([False]), settings=Settings(two_colour=False))
    assert off["is_lens"]
