"""The Snakemake workflow, end to end, in a temporary folder (slow: ~3 minutes)."""

import json
import re

import astropy.units as u
import h5py
import numpy as np
import pytest
from astropy.table import Table
from conftest import TINY_DEMO, copy_tiles, jobs_of, run_snakemake

from chitah.io.catalog import read_catalog
from chitah.io.stack import CutoutStack
from chitah.io.tiles import read_image
from chitah.method.matching import match_psfs

pytestmark = pytest.mark.slow


def test_demo_run_finds_the_injected_lenses(demo_run):
    wd, _, _ = demo_run
    cat = read_catalog(wd / "results/demo/candidates.h5")
    pre = [Table.read(p) for p in (wd / "results/demo/preselect").glob("*.ecsv")]
    n_sel = sum(int(np.sum(t["selected"])) for t in pre)
    # a row for every preselected object, each sky object once (tiles overlap)
    assert len(cat) == n_sel - cat.meta["n_duplicates"] > 0
    for col in ("id", "kind", "case", "chi2", "is_lens", "theta_e", "status", "tile", "ra",
                "dec"):
        assert col in cat.colnames
    assert set(cat["kind"]) <= {"quad", "double", "none"}
    assert set(cat["tile"]) == {"demo00", "demo01"}
    s = json.loads((wd / "results/demo/summary.json").read_text())
    assert s["injected_lenses"] == 2 * (TINY_DEMO["n_quads"] + TINY_DEMO["n_doubles"])
    assert s["recovered"] >= 0.5 * s["injected_lenses"]
    assert s["quad_candidates"] + s["double_candidates"] == int(np.sum(cat["is_lens"]))
    # the funnel: detected -> each cut -> cut out -> classified -> candidates
    f = s["funnel"]
    assert f["detected"] == sum(len(t) for t in pre)
    assert list(f.values()) == sorted(f.values(), reverse=True)
    assert f["candidates"] == int(np.sum(cat["is_lens"]))
    assert len(s["injected"]) == s["injected_lenses"] + 2 * TINY_DEMO["n_duds"]
    assert sum(x["stage"] == "candidate" for x in s["injected"] if x["type"] != "dud") == \
        s["recovered"]
    assert (wd / "results/demo/funnel.png").stat().st_size > 10000


def test_the_console_shows_each_classify_job_and_ends_with_the_summary(demo_run):
    """What ``snakemake --cores 2`` shows (the console is its stderr, which the jobs share):
    each classify job's progress and result, no "Shell command: None" per job (every rule
    runs a script; profiles/default), and after the last step the candidates, the funnel
    and where the results are."""
    _, _, res = demo_run
    out = res.stderr
    assert "Shell command" not in out
    for tile in ("demo00", "demo01"):
        assert re.search(rf"^classify demo/{tile}: (\d+)/\1 objects \(100%\)", out, re.M)
        assert re.search(rf"^classify demo/{tile}: \d+ quad and \d+ double lenses of \d+ "
                         rf"objects in \d+ s$", out, re.M)
    assert re.search(r"^gallery demo: candidate figures: (\d+)/\1 figures", out, re.M)
    end = out[out.rindex("steps (100%) done"):]
    assert re.search(r"chitah: release 'demo': \d+ quad and \d+ double candidates", end)
    assert "funnel: detected" in end and "injected lenses found:" in end
    assert "results: results/demo/" in end and "snakemake --report" in end


def test_objects_in_tile_overlaps_are_classified_once(demo_run):
    from astropy.coordinates import SkyCoord

    wd, _, _ = demo_run
    cat = read_catalog(wd / "results/demo/candidates.h5")
    sc = SkyCoord(cat["ra"], cat["dec"], unit="deg")
    i, j, d, _ = sc.search_around_sky(sc, 1.0 * u.arcsec)
    other = (i != j) & (np.asarray(cat["tile"])[i] != np.asarray(cat["tile"])[j])
    assert not other.any()
    # the overlap held copies from both tiles, and the best-centred one was kept
    assert cat.meta["n_duplicates"] > 0
    pre = {t.meta["tile"]: t for t in (Table.read(p) for p in
                                       (wd / "results/demo/preselect").glob("*.ecsv"))}
    both = np.zeros(len(cat), bool)
    for k, row in enumerate(cat):
        other_tile = "demo01" if row["tile"] == "demo00" else "demo00"
        t = pre[other_tile]
        t = t[np.asarray(t["selected"], bool)]
        d = SkyCoord(row["ra"], row["dec"], unit="deg").separation(
            SkyCoord(t["ra"], t["dec"], unit="deg")).arcsec
        both[k] = len(d) and d.min() < 1.0
    assert both.any()
    assert np.all(cat["edge_dist"][both] >= 21)  # held whole (43-pixel cutouts) by the kept tile


def test_catalogue_provenance_and_cutouts(demo_run):
    wd, _, _ = demo_run
    with h5py.File(wd / "results/demo/candidates.h5") as f:
        assert f.attrs["chitah_version"]
        assert json.loads(f.attrs["config"])["demo"]["size"] == TINY_DEMO["size"]
        inputs = json.loads(f.attrs["inputs"])
        assert set(inputs) == {f"demo0{i}_{b}.fits" for i in (0, 1) for b in "gz"}
        assert all(len(v) == 64 for v in inputs.values())
        ids = [v.decode() for v in f["cutouts/ids"][()]]
        assert int(f.attrs["n_candidates"]) == len(ids) > 0
        assert f.attrs["blue_band"] == "g" and f.attrs["red_band"] == "z"
        red, blue = f["cutouts/red"][()], f["cutouts/blue"][()]
        assert red.shape == blue.shape == (len(ids), 43, 43)
        assert f["cutouts/psf_red"].shape[0] == len(ids)
    # the stored candidate cutouts are the stack's own pixels of that object
    found = False
    for path in sorted((wd / "results/demo/cutouts").glob("*.h5")):
        with CutoutStack(path) as s:
            if ids[0] in list(s.ids):
                k = list(s.ids).index(ids[0])
                c = s.chunk(k, k + 1)
                np.testing.assert_allclose(c["z"][0], red[0], rtol=1e-6, atol=1e-6)
                np.testing.assert_allclose(c["g"][0], blue[0], rtol=1e-6, atol=1e-6)
                found = True
    assert found, f"candidate {ids[0]} is in no cutout stack"
    psf = json.loads((wd / "results/demo/psf/demo00_z.json").read_text())
    assert psf["method"] == "stack" and psf["n_stars"] >= 5
    assert 0.55 < psf["fwhm_arcsec"] < 0.95
    pb, pz = (read_image(wd / f"results/demo/psf/demo00_{b}.fits")[0] for b in "gz")
    assert match_psfs(pb / pb.sum(), pz / pz.sum()).narrow == 1  # g is the wider band: z widened


def test_nothing_to_do_after_a_run(demo_run):
    wd, config, _ = demo_run
    res = run_snakemake(wd, config, "-n", "--cores", "2")
    assert jobs_of(res.stdout) == []


def test_report(demo_report):
    html = demo_report.read_text(errors="replace")
    assert "candidates" in html and len(html) > 10000
    # the front page takes in each release's sections (tests/workflow/test_report.py
    # looks at it in a browser)
    assert "chitah: lensed-quasar candidates" in html and "Release demo" in html
    assert "chitah-candidates" in html


def test_new_tiles_and_releases_rerun_only_what_is_new(demo_tiles, tmp_path):
    wd = tmp_path
    copy_tiles(demo_tiles, wd / "dr1", ["demo00", "demo01"])
    config = {"releases": {"dr1": {"path": "dr1"}}}
    run_snakemake(wd, config, "--cores", "2")
    # a new tile in the release: only its per-tile jobs and the release products run
    copy_tiles(demo_tiles, wd / "dr1", ["demo02"])
    jobs = jobs_of(run_snakemake(wd, config, "-n", "--cores", "2").stdout)
    per_tile = {"detect", "preselect", "psf", "cutouts", "classify"}
    assert sorted(j for j in jobs if j in per_tile) == sorted(
        ["detect", "preselect", "psf", "cutouts", "classify"])
    assert {"aggregate", "summary"} <= set(jobs)
    for b in "gz":  # (not run: dr1 stays at two tiles)
        (wd / "dr1" / f"demo02_{b}.fits").unlink()
    assert jobs_of(run_snakemake(wd, config, "-n", "--cores", "2").stdout) == []
    # a second release: its jobs only; and the comparison of the two
    copy_tiles(demo_tiles, wd / "dr2", ["demo00", "demo01", "demo02"])
    config2 = {"releases": {"dr1": {"path": "dr1"}, "dr2": {"path": "dr2"}},
               "compare": [["dr1", "dr2"]]}
    jobs = jobs_of(run_snakemake(wd, config2, "-n", "--cores", "2").stdout)
    assert jobs.count("detect") == 3 and jobs.count("classify") == 3  # dr2's tiles only
    run_snakemake(wd, config2, "--cores", "2")
    comp = Table.read(wd / "results/compare/dr1__dr2.ecsv")
    new = comp[comp["change"] == "new"]
    cat2 = read_catalog(wd / "results/dr2/candidates.h5")
    n_new_tile = int(np.sum(cat2["is_lens"] & (cat2["tile"] == "demo02")))
    assert len(new) <= n_new_tile and all(i.startswith("demo02-") for i in new["id_new"])
    # a dr1 candidate may change its verdict only because dr2 classifies it from the new
    # tile, which holds it better centred (the overlap's de-duplication), never vanish
    for row in comp[comp["change"] == "lost"]:
        d = np.hypot((cat2["ra"] - row["ra"]) * np.cos(np.deg2rad(row["dec"])),
                     cat2["dec"] - row["dec"]) * 3600
        assert d.min() < 1.5 and cat2["tile"][np.argmin(d)] == "demo02", row


def test_lint():
    import subprocess
    import sys

    from conftest import ROOT

    res = subprocess.run([sys.executable, "-m", "snakemake", "-s", str(ROOT / "Snakefile"),
                          "--lint", "-d", str(ROOT)], capture_output=True, text=True)
    assert "Congratulations" in res.stdout + res.stderr, res.stdout + res.stderr


def test_the_stacks_carry_the_colour_cut_and_its_two_colour_exception(demo_run):
    """Each stack's objects carry ``colour_in_range`` as the preselection measured it (the
    classifier reads it to try Cases 3/4); every object kept is in range or two-coloured."""
    from chitah.survey.preselect import colour_in_range

    wd, _, _ = demo_run
    with h5py.File(wd / "results/demo/candidates.h5") as f:
        cuts = json.loads(f.attrs["config"])["preselect"]
    n = 0
    for path in sorted((wd / "results/demo/cutouts").glob("*.h5")):
        with CutoutStack(path) as s:
            o = s.objects
            inside = colour_in_range(o["colour_gal"], cuts)
            np.testing.assert_array_equal(o["colour_in_range"], inside)
            assert np.all(inside | o["two_colour"])
            n += int(inside.sum())
    assert n > 0
