"""Catalogues that describe themselves: units, descriptions and provenance through
astropy's HDF5 reader, read_catalog, an older file without them, re-deciding, and the
commented CSV."""

import csv
import json
from datetime import datetime

import h5py
import numpy as np
import pytest
from astropy.table import Table

from chitah import __version__
from chitah.columns import COLUMNS, UNITS, column_info, empty_rows, to_storage
from chitah.io.catalog import (
    META_DATASET,
    CatalogWriter,
    read_catalog,
    read_catalog_meta,
)
from chitah.io.commented_csv import csv_comments, write_csv
from chitah.steps.redecide import redecide_catalogue

SETTINGS = {"chi2_quad": 4.0, "use_variance": True, "nested": {"a": [1, 2.5]}}


def _rows(n=3):
    """Rows of :data:`COLUMNS` with stack columns after them (``ra``, ``tile``, one the
    registry does not know, and one renamed for a clash)."""
    base = empty_rows(n)
    extra = [("tile", "U8"), ("ra", "f8"), ("dec", "f8"), ("label", "U8"), ("in_q", "f8")]
    rows = np.zeros(n, dtype=base.dtype.descr + extra)
    for name in base.dtype.names:
        rows[name] = base[name]
    rows["id"] = [f"o{i}" for i in range(n)]
    rows["theta_e"] = 1.25
    rows["tile"], rows["ra"], rows["dec"], rows["label"] = "t1", 150.0, 2.0, "x"
    return rows


@pytest.fixture
def catalogue(tmp_path):
    path = tmp_path / "c.h5"
    with CatalogWriter(path, {"settings": SETTINGS, "settings_hash": "abc",
                              "chi2_quad": 4.0, "chi2_double": 1.0}) as w:
        w.append(_rows())
    return path


def _check_provenance(meta):
    assert meta["chitah_version"] == __version__
    assert isinstance(meta["git_commit"], str) and meta["git_commit"]
    created = datetime.fromisoformat(meta["created"])
    assert created.utcoffset().total_seconds() == 0  # UTC


def test_astropy_reads_units_descriptions_and_provenance(catalogue):
    t = Table.read(catalogue, path="candidates")
    assert t["theta_e"].unit == "arcsec" and t["img_x"].unit == "arcsec"
    assert t["pa"].unit == "deg" and t["theta12"].unit == "deg"
    assert t["flux_excess"].unit == "mag" and t["fwhm_red"].unit == "pix"
    assert t["ra"].unit == "deg" and t["chi2"].unit is None and t["id"].unit is None
    assert all(t[c].description for c in t.colnames)
    assert t["label"].description == "input column"
    assert t["in_q"].description.startswith("the cutout stack's 'q'")
    assert "B4/B1" in t["b4_b1"].description
    np.testing.assert_array_equal(t["theta_e"], 1.25)
    _check_provenance(t.meta)
    assert t.meta["settings"] == SETTINGS and t.meta["settings_hash"] == "abc"
    assert t.meta["n_objects"] == 3 and t.meta["chitah_format"] == "candidates"


def test_read_catalog_gives_the_same_units_and_the_root_attributes(catalogue):
    c = read_catalog(catalogue)
    t = Table.read(catalogue, path="candidates")
    for name in c.colnames:
        assert c[name].unit == t[name].unit and c[name].description == t[name].description
    assert c.meta == read_catalog_meta(catalogue) == t.meta
    assert c["id"].tolist() == ["o0", "o1", "o2"]


def test_every_known_column_has_a_description_and_a_parsable_unit():
    import astropy.units as u

    for name, _, unit, desc in COLUMNS:
        assert desc and column_info(name) == (unit, desc)
    for unit in set(UNITS.values()) - {""}:
        u.Unit(unit)  # raises on a unit astropy does not know


def test_an_empty_catalogue_describes_its_columns(tmp_path):
    with CatalogWriter(tmp_path / "e.h5"):
        pass
    t = Table.read(tmp_path / "e.h5", path="candidates")
    assert len(t) == 0 and t["theta_e"].unit == "arcsec" and t.meta["n_objects"] == 0


def test_a_catalogue_written_before_units_still_reads(tmp_path):
    """The earlier format: root attributes and ``columns`` only, no units, no header."""
    path = tmp_path / "old.h5"
    with h5py.File(path, "w") as f:
        f.attrs["chitah_format"] = "candidates"
        f.attrs["format_version"] = 1
        f.attrs["settings"] = json.dumps(SETTINGS)
        f.attrs["chitah_version"] = "0.0.9"
        d = f.create_dataset("candidates", data=to_storage(_rows(2)))
        d.attrs["columns"] = json.dumps({"id": "input object id", "label": "input column"})
    c = read_catalog(path)
    assert c["id"].tolist() == ["o0", "o1"] and c.meta["settings"] == SETTINGS
    assert c["theta_e"].unit == "arcsec" and c["ra"].unit == "deg"  # from chitah.columns
    assert all(c[n].description for n in c.colnames)
    t = Table.read(path, path="candidates")  # astropy: the columns, without units
    assert len(t) == 2 and t["theta_e"].unit is None


def test_redecide_rewrites_the_header_with_the_new_thresholds(catalogue, tmp_path):
    redecide_catalogue(catalogue, tmp_path / "r.h5", chi2_quad=2.0)
    t = Table.read(tmp_path / "r.h5", path="candidates")
    assert t.meta["chi2_quad"] == 2.0 and t.meta["redecided"]["chi2_quad"] == 2.0
    assert t["theta_e"].unit == "arcsec"
    with h5py.File(tmp_path / "r.h5") as f:
        assert META_DATASET in f


def test_the_csv_header_names_units_descriptions_and_provenance(tmp_path):
    t = Table({"id": ["#1", "a#b", "c,d", "e"], "theta_e": [1.0, 2.0, np.nan, 4.0]})
    t["theta_e"].unit, t["theta_e"].description = "arcsec", "Einstein\nradius"
    path = tmp_path / "c.csv"
    write_csv(t, path, ["title", *csv_comments(t, {"release": "r", "settings": SETTINGS})])
    lines = path.read_text().splitlines()
    head = [ln for ln in lines if ln.startswith("#")]
    assert lines[:len(head)] == head  # the header first, then the data
    assert "# theta_e: arcsec: Einstein radius" in head and "# id: :" in head
    assert "# release: r" in head and f"# settings: {json.dumps(SETTINGS)}" in head
    back = Table.read(path, format="ascii.csv", comment="#")
    assert back["id"].tolist() == ["#1", "a#b", "c,d", "e"]  # '#' quoted, not a comment
    np.testing.assert_array_equal(back["theta_e"], t["theta_e"])
    rows = list(csv.reader(ln for ln in lines if not ln.startswith("#")))
    assert rows[0] == ["id", "theta_e"] and [r[0] for r in rows[1:]] == back["id"].tolist()
