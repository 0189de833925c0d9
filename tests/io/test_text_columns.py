"""Text at full length (ids, tile names, passthrough columns) through the stack, the
catalogue, the release and its exports; ids that are no unique non-empty text refused."""

import h5py
import numpy as np
import pytest
from astropy.table import Table
from synth import make_system

from chitah.io.catalog import read_catalog, read_rows
from chitah.io.stack import CutoutStack, StackError, write_stack
from chitah.steps.classify import classify_stack
from chitah.steps.release import (
    aggregate_release,
    export_candidates,
    load_candidate,
    summarize_release,
)

SHORT = "demo01"
LONG = "demo01_longer_name_" + "x" * 26  # 45 characters
IDS = {SHORT: ["λ-1", "μ-1"], LONG: ["y" * 70, "y" * 70 + "z"]}  # ASCII-less; over 64


def _objects(tile, ids, seed):
    o = np.zeros(len(ids), dtype=[("id", f"U{max(map(len, ids))}"), ("tile", f"U{len(tile)}"),
                                  ("ra", "f8"), ("dec", "f8"), ("label", "O"),
                                  ("vec", "f8", (2, 3))])
    o["id"], o["tile"], o["ra"], o["dec"] = ids, tile, seed + np.arange(len(ids)), 0.0
    o["label"] = ["été ☃", "x"]
    o["vec"] = np.arange(6.0).reshape(2, 3) + seed
    return o


def _write(path, objects, seed=0):
    systems = [make_system("quad", seed=seed + i) for i in range(len(objects))]
    write_stack(path, objects, {"g": np.array([s.g for s in systems]),
                                "z": np.array([s.z for s in systems])},
                {"g": systems[0].psf_g, "z": systems[0].psf_z}, 0.186, "g", "z")


@pytest.fixture(scope="module")
def release(tmp_path_factory):
    """Two tiles (the short name first), classified and aggregated."""
    d = tmp_path_factory.mktemp("text")
    stacks, cats = [], []
    for k, tile in enumerate((SHORT, LONG)):
        stacks.append(d / f"s{k}.h5")
        cats.append(d / f"c{k}.h5")
        _write(stacks[-1], _objects(tile, IDS[tile], 10 * k), seed=10 * k)
        classify_stack(stacks[-1], cats[-1], progress=False)
    aggregate_release(cats, stacks, d / "rel.h5", release="r", config={})
    return d


def test_the_stack_keeps_text_and_arrays_exactly(release):
    with CutoutStack(release / "s1.h5") as s:
        assert s.ids.tolist() == IDS[LONG]
        assert s.objects["tile"].tolist() == [LONG] * 2
        assert s.objects["label"].tolist() == ["été ☃", "x"]
        assert s.objects["vec"].shape == (2, 2, 3)


def test_the_catalogue_keeps_ids_tiles_and_passthrough_columns(release):
    for k, tile in enumerate((SHORT, LONG)):
        c = read_catalog(release / f"c{k}.h5")
        assert c["id"].tolist() == IDS[tile] and c["tile"].tolist() == [tile] * 2
        assert c["label"].tolist() == ["été ☃", "x"]
        np.testing.assert_array_equal(c["vec"][1], np.arange(6.0).reshape(2, 3) + 10 * k)
    raw = Table.read(release / "c0.h5", path="candidates")  # the contract's reader: UTF-8
    assert [v.decode() for v in raw["id"]] == IDS[SHORT]


def test_the_release_and_its_exports_keep_every_tile_name_and_id(release, tmp_path):
    rel = read_catalog(release / "rel.h5")
    ids = IDS[SHORT] + IDS[LONG]
    assert rel["id"].tolist() == ids and rel["tile"].tolist() == [SHORT] * 2 + [LONG] * 2
    assert set(read_rows(release / "rel.h5")["id"][rel["is_lens"]]) <= set(ids)
    assert rel["is_lens"].all()  # bright synthetic quads: all have stored cutouts
    for i in ids:
        assert load_candidate(release / "rel.h5", i)["row"]["id"] == i
    export_candidates(release / "rel.h5", tmp_path / "c.csv", tmp_path / "c.reg")
    csv = Table.read(tmp_path / "c.csv", format="ascii.csv", comment="#")
    assert csv["id"].tolist() == ids and csv["tile"].tolist() == [SHORT] * 2 + [LONG] * 2
    assert all(i in (tmp_path / "c.reg").read_text(encoding="utf-8") for i in ids)


def test_the_release_and_its_tables_carry_units_descriptions_and_provenance(release,
                                                                            tmp_path):
    rel = Table.read(release / "rel.h5", path="candidates")
    assert rel["ra"].unit == "deg" and rel["theta_e"].unit == "arcsec"
    assert rel["tile"].description == "tile the object was cut from"
    assert all(rel[c].description for c in rel.colnames)
    assert rel.meta["release"] == "r" and rel.meta["config"] == {}
    assert rel.meta["git_commit"] and rel.meta["created"] and "settings" in rel.meta
    summarize_release(release / "rel.h5", tmp_path / "s.json", tmp_path / "s.ecsv")
    ecsv = Table.read(tmp_path / "s.ecsv", format="ascii.ecsv")
    assert ecsv["theta_e"].unit == "arcsec" and ecsv["pa"].unit == "deg"
    assert all(ecsv[c].description for c in ecsv.colnames)
    assert ecsv.meta["git_commit"] == rel.meta["git_commit"] and ecsv.meta["settings"]
    export_candidates(release / "rel.h5", tmp_path / "c.csv", tmp_path / "c.reg")
    head = [ln for ln in (tmp_path / "c.csv").read_text(encoding="utf-8").splitlines()
            if ln.startswith("#")]
    assert "# theta_e: arcsec: Einstein radius of Eq. (6)" in head
    assert "# release: r" in head and f"# git_commit: {rel.meta['git_commit']}" in head
    assert any(ln.startswith("# created: ") for ln in head)


@pytest.mark.parametrize(("ids", "match"), [
    (np.array([1, 2]), "object ids must be text"),
    (np.array(["a", ""]), "object id of row 1 is empty"),
    (np.array(["a", "  "]), "object id of row 1 is empty"),
    (np.array(["λ", "λ"]), "object id 'λ' appears more than once"),
    (np.array([b"a", b"\xff"]), "column 'id': row 1 is not UTF-8"),
])
def test_ids_must_be_unique_non_empty_text(tmp_path, ids, match):
    objects = np.zeros(2, dtype=[("id", ids.dtype)])
    objects["id"] = ids
    with pytest.raises(StackError, match=f"s.h5: {match}"):
        _write(tmp_path / "s.h5", objects)
    assert not list(tmp_path.iterdir())


def test_a_stack_with_integer_ids_is_refused_on_reading(release, tmp_path):
    bad = tmp_path / "bad.h5"
    with h5py.File(release / "s0.h5") as f, h5py.File(bad, "w") as g:
        for k, v in f.attrs.items():
            g.attrs[k] = v
        for name in ("images", "psf"):
            f.copy(name, g)
        g["objects"] = np.zeros(2, dtype=[("id", "i8")])
    with pytest.raises(StackError, match=r"bad.h5: /objects: object ids must be text"):
        CutoutStack(bad)


def test_a_column_of_text_arrays_is_refused_naming_it(tmp_path):
    objects = np.zeros(2, dtype=[("id", "U2"), ("names", "U4", (2,))])
    objects["id"] = ["a", "b"]
    with pytest.raises(StackError, match=r"s.h5: /objects column 'names': a \(2,\) array of "
                                         "text per row cannot be stored"):
        _write(tmp_path / "s.h5", objects)
