"""Preselection cuts (chitah.survey.preselect) and the external catalogue reader."""

import numpy as np
import pytest
from astropy.table import Table

from chitah.io.files import read_catalogue
from chitah.survey.preselect import CUTS, apply_cuts, check_cuts, colour_in_range


def test_each_object_fails_the_first_cut_it_does_not_pass():
    mag = np.array([15.0, 19.0, 19.0, 19.0, 19.0, 20.0, 20.1, 23.0])
    masked = np.array([False, True, False, False, False, False, False, False])
    colour = np.array([2.0, 2.0, 0.3, 2.0, 2.0, 1.5, 1.6, 2.0])
    spread = np.array([0.01, 0.01, 0.01, 0.0, 0.01, 0.01, 0.01, 0.01])
    x = np.array([0, 10, 20, 30, 40, 50, 51, 60.0])
    y = np.zeros(8)
    keep, failed, counts = apply_cuts(mag, masked, colour, spread, x, y, duplicate_radius=3)
    assert list(failed) == ["magnitude", "masked", "colour", "extended", "", "", "duplicate",
                            "magnitude"]
    assert list(keep) == [False, False, False, False, True, True, False, False]
    assert counts == {"detected": 8, "magnitude": 6, "masked": 5, "colour": 4, "extended": 3,
                      "duplicate": 2}
    assert list(counts)[1:] == list(CUTS)


def test_a_two_coloured_object_passes_the_colour_cut_and_the_others_still_apply():
    """Under a bright quad's images the galaxy's colour is not measured: an object with
    light of two colours passes the colour cut whatever it reads (NaN too), a
    one-coloured blue one does not, and the extendedness cut still applies to both."""
    colour = [0.4, 0.4, 8.0, np.nan, 0.4]
    spread = [0.01, 0.01, 0.01, 0.01, 0.0]
    two = [True, False, True, True, True]
    keep, failed, _ = apply_cuts([19.0] * 5, [False] * 5, colour, spread, [0, 10, 20, 30, 40],
                                 [0.0] * 5, two_colour=two)
    assert list(failed) == ["", "colour", "", "", "extended"]
    assert list(keep) == [True, False, True, True, False]
    assert list(colour_in_range([0.4, 0.8, 3.5, 8.0, np.nan])) == [False, True, True, False,
                                                                   False]


def test_unmeasured_objects_fail_rather_than_pass():
    keep, failed, _ = apply_cuts([19.0], [False], [np.nan], [0.01], [0.0], [0.0])
    assert not keep[0] and failed[0] == "colour"


@pytest.mark.parametrize(("cuts", "message"), [
    ({"mag_maxx": 22}, "unknown preselection cut"),
    ({"colour_min": "0.8"}, "must be a finite number"),
    ({"spread_min": True}, "must be a finite number"),
    ({"mag_min": 23.0, "mag_max": 22.0}, "mag_min = 23.0 is above mag_max"),
])
def test_bad_cuts_are_named(cuts, message):
    with pytest.raises(ValueError, match=message):
        check_cuts(cuts)


def test_external_catalogue_columns_are_checked(tmp_path):
    good = Table({"ra": [150.0], "dec": [2.0], "mag": [19.0], "extra": ["x"]})
    good.write(tmp_path / "good.ecsv")
    t = read_catalogue(tmp_path / "good.ecsv")
    assert t.colnames == ["ra", "dec", "mag"]
    Table({"ra": [150.0], "dec": [2.0]}).write(tmp_path / "nomag.ecsv")
    with pytest.raises(ValueError, match=r"nomag.ecsv: the catalogue has no column 'mag'"):
        read_catalogue(tmp_path / "nomag.ecsv")
    Table({"ra": ["a"], "dec": [2.0], "mag": [19.0]}).write(tmp_path / "text.ecsv")
    with pytest.raises(ValueError, match="column 'ra' must be numeric"):
        read_catalogue(tmp_path / "text.ecsv")
    Table({"ra": [np.nan], "dec": [2.0], "mag": [19.0]}).write(tmp_path / "nan.ecsv")
    with pytest.raises(ValueError, match="no finite ra/dec"):
        read_catalogue(tmp_path / "nan.ecsv")
    (tmp_path / "junk.ecsv").write_text("not a table\x00")
    with pytest.raises(ValueError, match=r"junk\.ecsv: cannot read the catalogue"):
        read_catalogue(tmp_path / "junk.ecsv")
