"""The loss funnel and the fates of injected objects (chitah.survey.funnel), and the release-level
de-duplication and area (chitah.steps.release)."""

import numpy as np
import pytest
from astropy.table import Table
from astropy.wcs import WCS

from chitah.steps.release import release_area, unique_objects
from chitah.survey.funnel import STAGES, lens_fates, match_truth, release_funnel, score_release

ARCSEC = 1 / 3600.0


def _truth():
    return Table({"id": ["a", "b", "c", "d", "e"],
                  "type": ["quad", "double", "quad", "double", "dud"],
                  "group": ["bright"] * 5, "sep": ["large"] * 5,
                  "ra": 150 + np.arange(5) * 10 * ARCSEC, "dec": np.full(5, 2.0)})


def test_every_injected_object_ends_at_one_stage():
    t = _truth()
    # a: detected and cut by colour; b: preselected and a candidate; c: not detected;
    # d: preselected, classified, rejected; e (dud): a false candidate
    pre = Table({"ra_det": [t["ra"][0], t["ra"][1] + 0.8 * ARCSEC, t["ra"][3], t["ra"][4]],
                 "dec_det": [2.0] * 4, "ra": [t["ra"][0], t["ra"][1], t["ra"][3], t["ra"][4]],
                 "dec": [2.0] * 4, "cut": ["colour", "", "", ""]})
    cat = Table({"id": ["x1", "x2", "x3"], "ra": [t["ra"][1], t["ra"][3], t["ra"][4]],
                 "dec": [2.0] * 3, "kind": ["double", "quad", "double"],
                 "status": ["ok", "fifth_source", "ok"], "is_lens": [True, False, True]})
    fates = lens_fates(t, pre, cat)
    assert [f["stage"] for f in fates] == ["colour", "candidate", "not detected", "rejected",
                                          "candidate"]
    assert fates[3]["status"] == "fifth_source" and fates[1]["kind"] == "double"
    assert all(f["stage"] in STAGES for f in fates)
    s = score_release(t, cat, fates, area_deg2=0.5)
    assert s["recall"]["quad bright large"] == [0, 2]
    assert s["recall"]["double bright large"] == [1, 2]
    assert s["false_candidates"] == 1 and s["false_per_deg2"] == pytest.approx(2.0)
    assert s["bright_reached_classification"] == [2, 4]



def test_an_object_on_a_failed_tile_is_lost_with_its_tile_not_undetected():
    """A tile that failed (its PSF, a bad file) has no detections: its injected objects
    end at "tile failed"; one found on the overlapping tile keeps its own fate."""
    t = _truth()
    t["tile"] = ["t1", "t1", "t2", "t2", "t2"]
    pre = Table({"ra_det": [t["ra"][1]], "dec_det": [2.0], "ra": [t["ra"][1]], "dec": [2.0],
                 "cut": ["colour"]})
    cat = Table({"id": ["x"], "ra": [t["ra"][0]], "dec": [2.0], "kind": ["quad"],
                 "status": ["ok"], "is_lens": [True]})
    stages = [f["stage"] for f in lens_fates(t, pre, cat, failed_tiles=["t2"])]
    assert stages == ["candidate", "colour", "tile failed", "tile failed", "tile failed"]
    assert [f["stage"] for f in lens_fates(t, pre, cat)][2:] == ["not detected"] * 3

def test_what_the_truth_says_of_each_candidate_agrees_with_the_false_count():
    t = _truth()
    # on lens b; on the look-alike e; nowhere; on lens d by its cutout centre but 3" off by
    # its lens position (what counts); 1" from lens a
    cat = Table({"id": ["x1", "x2", "x3", "x4", "x5"],
                 "ra": [t["ra"][1], t["ra"][4], 151.0, t["ra"][3], t["ra"][0] + ARCSEC],
                 "dec": [2.0] * 5, "ra_lens": [t["ra"][1], t["ra"][4], 151.0,
                                               t["ra"][3] + 3 * ARCSEC, t["ra"][0] + ARCSEC],
                 "dec_lens": [2.0] * 5, "kind": ["double"] * 5, "status": ["ok"] * 5,
                 "is_lens": [True] * 5})
    m = match_truth(cat, t)
    assert m == [{"type": "double", "id": "b"}, {"type": "dud", "id": "e"},
                 {"type": "", "id": ""}, {"type": "", "id": ""}, {"type": "quad", "id": "a"}]
    fates = lens_fates(t, Table(names=("ra", "dec", "ra_det", "dec_det", "cut")), cat)
    false = score_release(t, cat, fates, 1.0)["false_candidates"]
    assert false == sum(x["type"] not in ("quad", "double") for x in m) == 3
    assert match_truth(cat[:0], t) == [] and match_truth(cat, t[:0])[0]["type"] == ""


def test_funnel_counts_add_up_over_tiles():
    counts = [{"detected": 100, "magnitude": 40, "masked": 39, "colour": 20, "extended": 12,
               "duplicate": 11},
              {"detected": 50, "magnitude": 10, "masked": 10, "colour": 5, "extended": 4,
               "duplicate": 4}]
    cat = Table({"kind": ["quad", "none", "double"], "is_lens": [True, False, False]})
    f = release_funnel(counts, cat)
    assert f["detected"] == 150 and f["after colour"] == 25 and f["cut out"] == 15
    assert f["in release catalogue"] == 3 and f["classified"] == 2 and f["candidates"] == 1
    assert list(f.values()) == sorted(f.values(), reverse=True)


def test_each_sky_object_is_kept_once_from_its_best_centred_tile():
    rows = np.zeros(5, dtype=[("id", "U8"), ("tile", "U8"), ("ra", "f8"), ("dec", "f8"),
                              ("edge_dist", "f8")])
    rows["tile"] = ["t0", "t1", "t0", "t1", "t2"]
    rows["ra"] = [150.0, 150.0 + 0.3 * ARCSEC, 150.01, 150.02, 150.0 + 0.5 * ARCSEC]
    rows["dec"] = 2.0
    rows["edge_dist"] = [5.0, 80.0, 50.0, 50.0, 40.0]
    keep = unique_objects(rows)
    # the object seen by t0, t1 and t2 is kept from t1, where it is farthest from an edge
    assert list(keep) == [False, True, True, True, False]
    same_tile = rows.copy()
    same_tile["tile"] = "t0"  # two detections in one tile are two objects
    assert unique_objects(same_tile).all()


def test_one_galaxy_found_from_two_detections_of_a_tile_is_kept_once():
    """A segment's centroid and its own peak (chitah.survey.detect) can lead to the same
    galaxy: rows of one tile whose fitted lens centres lie within 0.5" are one object,
    and the lens candidate (else the lower chi2) is kept."""
    rows = np.zeros(6, dtype=[("id", "U8"), ("tile", "U8"), ("ra", "f8"), ("dec", "f8"),
                              ("edge_dist", "f8"), ("ra_lens", "f8"), ("dec_lens", "f8"),
                              ("is_lens", "?"), ("chi2", "f8")])
    rows["tile"] = "t0"
    rows["ra"] = [150.0, 150.0 + 1.5 * ARCSEC, 150.01, 150.01 + 1.8 * ARCSEC, 150.02,
                  150.02 + 1.6 * ARCSEC]  # the cutout centres differ ...
    rows["dec"], rows["dec_lens"] = 2.0, 2.0
    rows["ra_lens"] = [150.0, 150.0 + 0.1 * ARCSEC, 150.01, 150.01 + 0.2 * ARCSEC, 150.02,
                       150.02 + 0.9 * ARCSEC]  # ... the lens centres do, but for the last
    rows["is_lens"] = [False, True, False, False, True, True]
    rows["chi2"] = [20.0, 0.5, 8.0, np.nan, 0.2, 0.3]
    rows["edge_dist"] = 100.0
    assert list(unique_objects(rows)) == [False, True, True, False, True, True]
    apart = rows.copy()
    apart["tile"] = ["t0", "t1", "t0", "t1", "t0", "t1"]  # other tiles: the first rule's
    assert list(unique_objects(apart)) == [True, True, True, True, True, True]


def _wcs(crpix):
    w = WCS(naxis=2)
    w.wcs.ctype = ["RA---TAN", "DEC--TAN"]
    w.wcs.crval = [150.0, 2.0]
    w.wcs.crpix = crpix
    w.wcs.cd = [[-0.2 * ARCSEC, 0], [0, 0.2 * ARCSEC]]
    return w


def test_release_area_counts_overlaps_once(tmp_path):
    from astropy.io import fits

    for name, crpix in (("a", [500.5, 500.5]), ("b", [100.5, 500.5])):  # 400 px overlap
        fits.PrimaryHDU(np.zeros((1000, 1000), np.float32),
                        header=_wcs(crpix).to_header()).writeto(tmp_path / f"{name}_z.fits")
    one = release_area([tmp_path / "a_z.fits"])
    both = release_area([tmp_path / "a_z.fits", tmp_path / "b_z.fits"])
    side = 1000 * 0.2 / 3600
    assert one == pytest.approx(side**2, rel=0.05)
    assert both == pytest.approx(side**2 * 1.4, rel=0.05)
