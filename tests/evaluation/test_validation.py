"""Validation on real lenses and real skies (needs ../shared/data)."""

import json

import pytest

from chitah.cli import main


@pytest.fixture(scope="module")
def validation(shared_data, tmp_path_factory):
    out = tmp_path_factory.mktemp("validation")
    assert main(["validate", "--data", str(shared_data), "-o", str(out)]) == 0
    return {p.stem: json.loads(p.read_text()) for p in out.glob("*.json")}, out


def test_cosmos_5921_is_found_as_a_case_1_quad(validation):
    """The rendering (0.8" z' seeing, images 0.5-0.9" from the lens) is a Case 1 quad with
    chi2 < 4.  theta_e comes out 0.88" vs 0.70-0.74": at this seeing the lens and the
    inner image blend, and the fitted images sit ~0.1-0.25" off the HST positions; the
    tolerances (theta_e within 0.66"-0.95", offsets < 0.3" = 0.4 FWHM) say so.  On the HST
    positions themselves the lens model gives 0.715"."""
    r = validation[0]["cosmos5921"]
    assert r["input"].startswith("rendering")
    assert r["kind"] == "quad" and r["case"] == 1 and r["is_lens"] and r["chi2"] < 4
    assert 0.66 < r["theta_e"] < 0.95
    assert max(r["image_offsets_arcsec"].values()) < 0.3
    assert r["hst_positions_fit"]["chi2"] < 4 and 0.66 < r["hst_positions_fit"]["theta_e"] < 0.78
    assert (validation[1] / "cosmos5921.png").stat().st_size > 20000


def test_known_lenses(validation):
    k = validation[0]["known_lenses"]
    assert k["quad"]["lens_model_pass"] == k["quad"]["n"] == 18
    assert k["double"]["lens_model_pass"] >= 35 and k["double"]["n"] == 38
    for note in k["double"]["failures"].values():  # every failure has a physical reason
        assert any(w in note for w in ("off the image axis", "more lens galaxies", "cluster"))
    # CFHTLS-like renderings (0.7-0.8" seeing) of systems mostly under 1" in theta_e, with
    # their real (anomalous) flux ratios: the default (image plane + flux term) keeps few
    # quads (7 of 18 measured; 9 of 18
    # without the image-plane and flux checks) and about
    # half the doubles (21 of 38: the SIE with its prior fits 28, the 5 sigma limit on
    # both images removes 7 whose faint image is real; the paper's SIS kept 26).  See
    # docs/validation.md.
    assert k["quad"]["rendered_recovered"] >= 3
    assert k["double"]["rendered_recovered_fraction"] >= 0.5


def test_cloverleaf_positions_on_pan_starrs_pixels(validation):
    """Four point sources on the PS1 z warp (chip gap masked) land within 0.05" of the
    CASTLES (HST) astrometry after a common shift; with the x axis flipped (the wrong
    parity) the residuals are ~0.5": the orientation (x = -dRA, y = dDec) is right."""
    h = validation[0]["h1413"]
    assert h["masked_pixels"] > 100
    assert h["rms"] < 0.05 and max(h["offsets"]) < 0.06
    assert h["rms_flipped"] > 5 * h["rms"]


def test_real_non_lens_skies(validation):
    s = validation[0]["real_skies"]
    # one double with the default SIE of doubles (around a neighbour 3.5" from the
    # cutout centre; its SIS chi2 is 2.9): see docs/validation.md
    assert s["bass_mzls"]["classified"] >= 3 and s["bass_mzls"]["candidates"] <= 1
    assert set(s["bass_mzls"]["kinds_of_candidates"]) <= {"double"}
    assert not s["hsc_cosmos"]["is_lens"]


def test_real_lens_pixels_degraded_to_ground_seeing(validation):
    """The space-based images of real_lenses/ degraded to CFHTLS-like g, z: every system
    whose images fit in the cutout is classified, each miss with its kind, status and
    chi2, and a figure per lens (docs/validation.md quotes the counts)."""
    r = validation[0]["real_lenses"]
    assert r["quad"]["n"] + r["double"]["n"] + len(r["outside_cutout"]) == 12
    assert r["outside_cutout"] == ["Q0957+561_HST-NICMOS2_F160W"]  # B is 5" from the lens
    for k in ("quad", "double"):
        assert r[k]["found"] + len(r[k]["missed"]) == r[k]["n"]
    assert "J0607-2152_HST-WFC3IR_F160W" not in r["quad"]["missed"]
    assert len(list((validation[1] / "real_lenses").glob("*.png"))) == 12
