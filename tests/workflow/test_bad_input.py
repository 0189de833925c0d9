"""The workflow on bad input: clear messages, bad tiles recorded, the release made of the
other tiles (slow)."""

import json
import shutil

import numpy as np
import pytest
from astropy.io import fits
from conftest import ROOT, copy_tiles, jobs_of, run_snakemake

from chitah.io.catalog import read_catalog
from chitah.io.stack import CutoutStack

pytestmark = pytest.mark.slow


def test_bad_tiles_are_recorded_and_the_release_is_made_of_the_rest(demo_tiles, tmp_path):
    """A tile without WCS and a truncated one are recorded failures (summary, catalogue
    meta, console); the release catalogue, summary, CSV and gallery are made of the other
    tiles; the truncated tile, once replaced by a good file, is added by a rerun that
    redoes that tile only."""
    rel = copy_tiles(demo_tiles, tmp_path / "bad", ["demo00"])
    for b in "gz":
        # no WCS
        with fits.open(demo_tiles / f"demo01_{b}.fits") as h:
            for k in ("CTYPE1", "CTYPE2", "CRVAL1", "CRVAL2", "CD1_1", "CD2_2", "CD1_2",
                      "CD2_1", "CRPIX1", "CRPIX2"):
                h[0].header.remove(k, ignore_missing=True)
                h[1].header.remove(k, ignore_missing=True)
            h.writeto(rel / f"nowcs_{b}.fits")
        # truncated file
        data = (demo_tiles / f"demo02_{b}.fits").read_bytes()
        (rel / f"trunc_{b}.fits").write_bytes(data[: len(data) // 3])
        # a NaN-filled region
        with fits.open(demo_tiles / f"demo01_{b}.fits") as h:
            h[0].data[100:400, 100:400] = np.nan
            h.writeto(rel / f"nanreg_{b}.fits")
    # two tiles per job: chunks [demo00, nanreg] and [nowcs, trunc] (a bad tile does not
    # take down its chunk's other tile)
    config = {"releases": {"bad": {"path": "bad"}}, "tiles_per_job": 2}
    res = run_snakemake(tmp_path, config, "--cores", "2")  # no --keep-going needed
    logs = {p.name: p.read_text() for p in (tmp_path / "logs/bad/detect").glob("*.log")}
    assert "nowcs_z.fits: no celestial WCS" in logs["nowcs.log"]
    assert "trunc_z.fits" in logs["trunc.log"] and "truncated" in logs["trunc.log"]
    out = tmp_path / "results/bad"
    cat = read_catalog(out / "candidates.h5")
    assert set(cat["tile"]) == {"demo00", "nanreg"}
    failed = {t["tile"]: t for t in cat.meta["failed_tiles"]}
    assert set(failed) == {"nowcs", "trunc"} and cat.meta["n_failed_tiles"] == 2
    assert failed["nowcs"]["step"] == "detect"
    assert "nowcs_z.fits: no celestial WCS" in failed["nowcs"]["reason"]
    assert "trunc_z.fits: cannot read as FITS" in failed["trunc"]["reason"]
    s = json.loads((out / "summary.json").read_text())
    assert s["n_failed_tiles"] == 2
    assert {t["tile"]: t["reason"] for t in s["failed_tiles"]} == \
        {k: v["reason"] for k, v in failed.items()}
    assert "FAILED tile 'trunc' at detect" in res.stderr
    assert (out / "candidates.csv").exists() and (out / "gallery_quads.png").exists()
    # every step of a failed tile wrote a valid 'failed' output
    with CutoutStack(out / "cutouts/trunc.h5") as st:
        assert st.n == 0 and st.file.attrs["status"] == "failed"
    assert read_catalog(out / "classify/trunc.h5").meta["status"] == "failed"
    assert not list((tmp_path / "results").rglob("*.tmp"))

    # the truncated tile replaced by a good file: only its chunk's jobs (and the release's)
    # rerun, and in them only that tile is redone
    for b in "gz":
        shutil.copy(demo_tiles / f"demo02_{b}.fits", rel / f"trunc_{b}.fits")
    dry = jobs_of(run_snakemake(tmp_path, config, "-n").stdout)
    per_tile = [j for j in dry if j in ("detect", "psf", "preselect", "cutouts", "classify")]
    assert sorted(per_tile) == sorted(["detect", "psf", "preselect", "cutouts", "classify"]), dry
    res = run_snakemake(tmp_path, config, "--cores", "2")
    for step in ("detect", "psf", "preselect", "cutouts", "classify"):
        m = json.loads((out / step / "_chunks/nowcs_x2.json").read_text())["tiles"]
        assert m["nowcs"]["reused"] and not m["trunc"]["reused"], (step, m)
    cat = read_catalog(out / "candidates.h5")
    assert set(cat["tile"]) == {"demo00", "nanreg", "trunc"}
    assert [t["tile"] for t in cat.meta["failed_tiles"]] == ["nowcs"]
    assert json.loads((out / "summary.json").read_text())["n_failed_tiles"] == 1


def test_missing_band_and_config_typos(demo_tiles, tmp_path):
    rel = copy_tiles(demo_tiles, tmp_path / "one", ["demo00"])
    shutil.copy(demo_tiles / "demo01_g.fits", rel / "demo01_g.fits")  # no z image
    res = run_snakemake(tmp_path, {"releases": {"one": {"path": "one"}}}, "-n", check=False)
    assert res.returncode != 0
    assert "tile 'demo01' has no image in band(s) ['z']" in res.stdout + res.stderr
    res = run_snakemake(tmp_path, {"releases": {"one": {"path": "one"}},
                                   "preselect": {"mag_maxx": 22}}, "-n", check=False)
    assert res.returncode != 0 and "mag_maxx" in res.stdout + res.stderr
    copy_tiles(demo_tiles, tmp_path / "two", ["demo00"])
    # at parse time, before any job: the schema made from chitah.method.settings (the
    # Snakefile's validate(), here in process: tests/workflow/test_config_checks.py), then
    # Settings itself, which a dry run shows
    from snakemake.exceptions import WorkflowError
    from snakemake.utils import validate

    for block, name in (({"chi2_quadd": 3}, "chi2_quadd"), ({"retry": "yes"}, "retry"),
                        ({"preset": "papr"}, "papr")):
        with pytest.raises(WorkflowError, match=name):
            validate({"releases": {"two": {"path": "two"}}, "classify": block},
                     str(ROOT / "workflow/schemas/config.schema.yaml"))
    res = run_snakemake(tmp_path, {"releases": {"two": {"path": "two"}},
                                   "classify": {"kernel_gauss_level": 0.5}}, "-n", check=False)
    out = res.stdout + res.stderr
    assert res.returncode != 0 and "kernel_gauss_level must be below" in out, out[-2000:]
    res = run_snakemake(tmp_path, {"releases": {"one": {"path": "nowhere"}}}, "-n", check=False)
    assert res.returncode != 0 and "'nowhere' does not exist" in res.stdout + res.stderr


def test_a_tile_without_stars_or_candidates(demo_tiles, tmp_path):
    """A tile of sky noise only: too few stars for a PSF (a failed tile whose reason names
    the file and the fallback), and with psf.fallback_fwhm (a rerun of that tile) an empty
    but valid stack, catalogue and release.  (A release of good and failed tiles:
    the test above.)"""
    rel = tmp_path / "sky"
    rel.mkdir()
    rng = np.random.default_rng(0)
    for b in "gz":
        with fits.open(demo_tiles / f"demo01_{b}.fits") as h:
            sigma = np.sqrt(np.median(h[1].data))
            h[0].data = rng.normal(0, sigma, h[0].data.shape).astype(np.float32)
            h.writeto(rel / f"blank_{b}.fits")
    config = {"releases": {"sky": {"path": "sky"}}}
    run_snakemake(tmp_path, config, "--cores", "2", "results/sky/psf/_chunks/blank.json")
    log = (tmp_path / "logs/sky/psf/blank.log").read_text()
    assert "blank_z.fits: only 0 usable PSF stars" in log and "fallback_fwhm" in log
    info = json.loads((tmp_path / "results/sky/psf/blank_z.json").read_text())
    assert info["status"] == "failed" and "fallback_fwhm" in info["reason"]
    config["psf"] = {"fallback_fwhm": 0.8}
    run_snakemake(tmp_path, config, "--cores", "2")
    with CutoutStack(tmp_path / "results/sky/cutouts/blank.h5") as s:
        assert s.n == 0
    assert len(read_catalog(tmp_path / "results/sky/classify/blank.h5")) == 0
    cat = read_catalog(tmp_path / "results/sky/candidates.h5")  # a valid, empty release
    assert len(cat) == 0 and not cat.meta["failed_tiles"]
    assert not list((tmp_path / "results").rglob("*.tmp"))
