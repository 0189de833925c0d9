"""The per-tile steps (chitah.steps.tile) on real and broken input."""

import json
import os

import numpy as np

from chitah.io.tiles import read_image
from chitah.method.psf import psf_fwhm
from chitah.steps.tile import _is_psfex, psf_step


def test_real_legacy_survey_psfex_files_as_psf_files(shared_data, tmp_path):
    """BASS/MzLS merged PSFEx files name their columns in lower case (``psf_mask``) and
    keep the polynomial keywords as columns: read as PSFEx, evaluated at the tile."""
    src = shared_data / "real_imaging"
    for band, name, scale in (("g", "bass_g", 0.454), ("z", "mzls_z", 0.26)):
        ccd = "ccd4" if band == "g" else "ccd3"
        for suffix, new in (("_image", ""), ("_invvar", "_invvar"), ("_dq", "_dq")):
            os.symlink(src / f"{name}_{ccd}{suffix}.fits", tmp_path / f"field_{band}{new}.fits")
        user = src / f"{name}_psfex.fits"
        assert _is_psfex(user)
        out = tmp_path / f"psf_{band}.fits"
        info = psf_step(tmp_path, "field", band, None, out, tmp_path / f"psf_{band}.json",
                        user_psf=str(user))
        assert info["method"] == "psfex"
        assert json.loads((tmp_path / f"psf_{band}.json").read_text())["method"] == "psfex"
        psf = read_image(out)[0]
        assert psf.ndim == 2 and psf.shape[0] % 2 == 1 and abs(psf.sum() - 1) < 1e-5
        assert 0.7 < psf_fwhm(psf) * scale < 2.5
        assert np.isclose(info["fwhm_arcsec"], psf_fwhm(psf) * scale, rtol=1e-2)


def _sysstack(path, tile, seeds, *, variance=True):
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
    from synth import make_system

    from chitah.io.stack import write_stack

    systems = [make_system("quad", seed=s) for s in seeds]
    objects = np.zeros(len(seeds), dtype=[("id", "U48"), ("tile", "U32"), ("ra", "f8"),
                                          ("dec", "f8")])
    objects["id"] = [f"{tile}-{k:05d}" for k in range(len(seeds))]
    objects["tile"] = tile
    objects["ra"] = 150.0 + 0.01 * np.arange(len(seeds)) + (0.5 if tile == "b" else 0.0)
    objects["dec"] = 2.0
    var = {"g": np.array([s.var_g for s in systems]), "z": np.array([s.var_z for s in systems])}
    write_stack(path, objects, {"g": np.array([s.g for s in systems]),
                                "z": np.array([s.z for s in systems])},
                {"g": systems[0].psf_g, "z": systems[0].psf_z}, 0.186, "g", "z",
                variances=var if variance else None, attrs={"tile": tile})


def test_a_release_of_tiles_with_and_without_variances(tmp_path):
    """Tiles that differ in what they carry: every candidate has its row of
    ``/cutouts/var_*`` (NaN where its tile had none, read back as None) and the gallery
    draws them all."""
    from chitah.io.catalog import read_catalog
    from chitah.steps.classify import classify_stack
    from chitah.steps.release import _release_candidates, aggregate_release, gallery

    stacks, cats = [], []
    for tile, variance in (("a", True), ("b", False)):
        _sysstack(tmp_path / f"{tile}.h5", tile, [0, 1], variance=variance)
        classify_stack(tmp_path / f"{tile}.h5", tmp_path / f"cat_{tile}.h5", progress=False)
        stacks.append(tmp_path / f"{tile}.h5")
        cats.append(tmp_path / f"cat_{tile}.h5")
    n = aggregate_release(cats, stacks, tmp_path / "release.h5", release="r", config={})
    cat = read_catalog(tmp_path / "release.h5")
    assert n == int(cat["is_lens"].sum()) and set(cat["tile"][cat["is_lens"]]) == {"a", "b"}
    import h5py

    with h5py.File(tmp_path / "release.h5") as f:
        k = f["cutouts/ids"].shape[0]
        assert k == n and f["cutouts/var_blue"].shape[0] == k == f["cutouts/red"].shape[0]
    _, cands = _release_candidates(tmp_path / "release.h5")
    for oid, c in cands.items():
        assert (c["var_g"] is None) == oid.startswith("b-")
    drawn = gallery(tmp_path / "release.h5", tmp_path / "figures",
                    {"quad": tmp_path / "q.png", "double": tmp_path / "d.png"},
                    tmp_path / "chi2.png")
    assert drawn == n and len(list((tmp_path / "figures").glob("*.png"))) == n


def test_an_empty_release_is_a_valid_catalogue(tmp_path):
    """No tile has rows (preselection kept nothing): an empty, valid catalogue, no .tmp."""
    from chitah.io.catalog import CatalogWriter, read_catalog
    from chitah.io.stack import write_stack
    from chitah.steps.release import aggregate_release

    empty = np.zeros((0, 43, 43), np.float32)
    write_stack(tmp_path / "s.h5", np.zeros(0, dtype=[("id", "U48")]),
                {"g": empty, "z": empty}, {"g": np.ones((1, 1)), "z": np.ones((1, 1))}, 0.2,
                "g", "z")
    with CatalogWriter(tmp_path / "c.h5", {"tile": "t"}):
        pass
    assert aggregate_release([tmp_path / "c.h5"], [tmp_path / "s.h5"], tmp_path / "r.h5",
                             release="r", config={}) == 0
    assert len(read_catalog(tmp_path / "r.h5")) == 0
    assert not list(tmp_path.glob("*.tmp"))


def test_bad_tiles_are_recorded_and_bugs_are_raised(tmp_path, monkeypatch):
    """A truncated tile: with record_failure a 'failed' table naming the file, passed on by
    the later steps; without, the TileError.  An error of our own code is never
    recorded."""
    import pytest
    from astropy.table import Table

    from chitah.io.tiles import TileError
    from chitah.steps import tile as steps
    from chitah.steps.failure import failure_of, guarded

    (tmp_path / "t_g.fits").write_bytes(b"SIMPLE  =                    T" + b" " * 50)
    (tmp_path / "t_z.fits").write_bytes(b"SIMPLE  =                    T" + b" " * 50)
    with pytest.raises(TileError, match=r"t_z\.fits"):
        steps.detect_step(tmp_path, "t", "g", "z", tmp_path / "det.ecsv")
    assert steps.detect_step(tmp_path, "t", "g", "z", tmp_path / "det.ecsv",
                             record_failure=True) == 0
    meta = Table.read(tmp_path / "det.ecsv").meta
    assert meta["status"] == "failed" and "t_z.fits" in meta["reason"]
    info = steps.psf_step(tmp_path, "t", "z", tmp_path / "det.ecsv", tmp_path / "p.fits",
                          tmp_path / "p.json", record_failure=True)
    assert info["status"] == "failed" and info["step"] == "detect"
    assert failure_of([tmp_path / "p.fits"])["reason"] == meta["reason"]
    assert steps.cutout_step(tmp_path, "t", "g", "z", tmp_path / "det.ecsv",
                             tmp_path / "p.fits", tmp_path / "p.fits", 43,
                             tmp_path / "c.h5", record_failure=True) == 0
    assert failure_of([tmp_path / "c.h5"])["step"] == "detect"

    def bug():
        raise TypeError("a bug")

    with pytest.raises(TypeError, match="a bug"):
        guarded(bug, lambda f: pytest.fail("recorded a bug"), tile="t", step="x")


def test_a_full_disk_names_the_release_and_the_redecided_catalogue(tmp_path, monkeypatch):
    """The release and ``chitah redecide`` (HDF5 writers, which h5py can crash in when a
    write fails) check the free space first: an error naming the output, nothing left."""
    import shutil
    from collections import namedtuple

    import pytest

    from chitah.io.files import OutputError
    from chitah.steps.classify import classify_stack
    from chitah.steps.redecide import redecide_catalogue
    from chitah.steps.release import aggregate_release

    _sysstack(tmp_path / "a.h5", "a", [0, 1])
    classify_stack(tmp_path / "a.h5", tmp_path / "cat.h5", progress=False)
    usage = namedtuple("usage", "total used free")
    monkeypatch.setattr(shutil, "disk_usage", lambda p: usage(10**6, 10**6 - 1000, 1000))
    with pytest.raises(OutputError, match=r"release\.h5: cannot write the output \(No space"):
        aggregate_release([tmp_path / "cat.h5"], [tmp_path / "a.h5"], tmp_path / "release.h5",
                          release="r", config={})
    with pytest.raises(OutputError, match=r"new\.h5: cannot write the output \(No space"):
        redecide_catalogue(tmp_path / "cat.h5", tmp_path / "new.h5")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.h5", "cat.h5"]
