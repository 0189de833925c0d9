"""End to end on a simulated survey release: recall, the loss funnel, false candidates.

Usage::

    python benchmarks/bench_survey.py [--seed 202] [--tiles 6] [--size 2000]
        [--baseline REV] [--keep DIR] [--cores 2] [--tiles-per-job 3]

Simulates a CFHTLS-like release (:mod:`chitah.sim.demo`: overlapping tiles, galaxies of both
colours to z = 24.5, stars from z = 14 with saturated ones, a PSF varying over the
release, injected lenses of every case and non-lens look-alikes) with a seed that is not
the demo's, runs the workflow on it as a plain (non-simulated) release, and prints

* the recall of injected quads and doubles per brightness and separation class, and how
  many bright lenses reached the classifier;
* the funnel: objects after each step, and where each injected object was lost;
* false candidates (candidates farther than 1.5" from every injected lens) per tile and
  per deg^2, split into those on the field population and those on injected look-alikes;
* the objects behind them: each bright large lens not found (the stage where it was
  lost, its kind and status there) and each false candidate (what it sits on);
* the run's wall time and CPU time (Snakemake and all its jobs, ``getrusage``), in
  core-hours per deg^2 of the release's area.

With ``--baseline REV`` the same tiles also go through the workflow of git revision REV
(checked out in a temporary worktree), side by side: the previous selection against the
new one.  The seeds of this benchmark are not used to tune the method; quote the held-out
seed.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import yaml

ROOT = Path(__file__).resolve().parents[1]


def simulate(folder, seed, tiles, size):
    from chitah.steps.tile import make_demo_release

    opts = {"n_tiles": tiles, "size": size, "seed": seed, "star_density": 5000.0}
    t0 = time.perf_counter()
    make_demo_release(folder, opts)
    return time.perf_counter() - t0


def run_workflow(code_root, workdir, release, cores, tiles_per_job=3):
    """Run the workflow of the checkout ``code_root`` on ``release``; wall seconds.

    The CPU time of the whole run (Snakemake and every job it waited for, from
    ``getrusage``) goes to ``run_cpu.json`` in ``workdir``.

    ``tiles_per_job`` where the checkout has the setting (older ones: a job per tile)."""
    workdir = Path(workdir)
    workdir.mkdir(parents=True, exist_ok=True)
    cfg = {"releases": {"bench": {"path": str(release), "bands": {"blue": "g", "red": "z"}}}}
    if "tiles_per_job" in (Path(code_root) / "workflow/schemas/config.schema.yaml").read_text():
        cfg["tiles_per_job"] = tiles_per_job
    (workdir / "config.yaml").write_text(yaml.safe_dump(cfg))
    env = {**os.environ, "PYTHONPATH": str(code_root), "PYTHONWARNINGS": "ignore"}
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-m", "snakemake", "-s", str(Path(code_root) / "Snakefile"),
                    "--configfile", str(workdir / "config.yaml"), "-d", str(workdir),
                    "--cores", str(cores), "--quiet", "all"], check=True, env=env,
                   cwd=code_root)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    (workdir / "run_cpu.json").write_text(json.dumps({"wall_s": wall, "cpu_s": cpu}))
    return wall


def cpu_seconds(workdir):
    """CPU time (s) of the run: from ``run_cpu.json`` (getrusage of the whole run), else
    the sum over Snakemake's benchmark files (which sample each job's CPU at intervals,
    0.5 s and then 30 s, and miss what a job spends after its last sample)."""
    path = Path(workdir, "run_cpu.json")
    if path.exists():
        return json.loads(path.read_text())["cpu_s"]
    import csv

    total = 0.0
    for p in Path(workdir, "benchmarks").rglob("*.tsv"):
        with open(p) as fh:
            row = next(csv.DictReader(fh, delimiter="\t"))
        v = row.get("cpu_time", "NA")
        total += float(v) if v not in ("NA", "-", "") else float(row["s"])
    return total


def evaluate(workdir, truth_path):
    """Recall, false candidates and the fates of the injected objects of one run."""
    from astropy.table import Table, vstack

    from chitah.io.catalog import read_catalog
    from chitah.steps.release import release_area, unique_objects
    from chitah.survey.funnel import catalogue_positions, lens_fates, release_funnel, score_release

    wd = Path(workdir)
    cat = read_catalog(wd / "results/bench/candidates.h5")
    if "n_duplicates" not in cat.meta:  # a baseline without de-duplication: do it here
        rows = np.asarray(cat.as_array())
        cat = cat[unique_objects(rows)]
    truth = Table.read(truth_path)
    pre = [Table.read(p) for p in sorted((wd / "results/bench/preselect").glob("*.ecsv"))]
    # a tile that failed (e.g. at its PSF) has an empty table without the columns, as
    # chitah.steps.release.summarize_release knows them: its objects' fate is "tile failed"
    failed = {str(t.meta.get("tile")) for t in pre if t.meta.get("status") == "failed"}
    pre = [t for t in pre if t.meta.get("status") != "failed"]
    if failed:
        print(f"{wd}: {len(failed)} tile(s) failed ({', '.join(sorted(failed))}): the area "
              f"is that of the others")
    # the area of the tiles that were classified (a failed tile's sky has no candidates)
    tiles = [p for p in sorted(Path(truth_path).parent.glob("*_z.fits"))
             if p.name[:-len("_z.fits")] not in failed]
    area = release_area([str(p) for p in tiles])
    if pre and "cut" in pre[0].colnames:
        stacked = vstack([t[["ra", "dec", "ra_det", "dec_det", "cut"]] for t in pre],
                         metadata_conflicts="silent")
        funnel = release_funnel([t.meta["preselection"]["counts"] for t in pre], cat)
    else:
        stacked = Table(names=("ra", "dec", "ra_det", "dec_det", "cut"),
                        dtype=("f8", "f8", "f8", "f8", "U9"))
        funnel = {"detected": None, "cut out": int(sum(len(t) for t in pre)),
                  "in release catalogue": len(cat),
                  "candidates": int(np.sum(cat["is_lens"]))}
    fates = lens_fates(truth, stacked, cat)
    score = score_release(truth, cat, fates, area)
    # false candidates on injected look-alikes versus on the field population
    from astropy.coordinates import SkyCoord

    cands = cat[np.asarray(cat["is_lens"], bool)]
    on_dud, false = 0, []
    if len(cands):
        lens = np.isin(np.asarray(truth["type"]), ("quad", "double"))
        sc = catalogue_positions(cands)
        d_lens = sc.match_to_catalog_sky(SkyCoord(truth["ra"][lens], truth["dec"][lens],
                                                  unit="deg"))[1].arcsec
        k_dud, d_dud = sc.match_to_catalog_sky(SkyCoord(truth["ra"][~lens], truth["dec"][~lens],
                                                        unit="deg"))[:2]
        d_dud = d_dud.arcsec
        on_dud = int(np.sum((d_lens > 1.5) & (d_dud < 1.5)))
        kinds = np.asarray(truth["dud_kind"][~lens]) if "dud_kind" in truth.colnames else None
        for j in np.flatnonzero(d_lens > 1.5):  # what each false candidate sits on
            on = "field" if d_dud[j] >= 1.5 else (
                f"look-alike ({kinds[k_dud[j]]})" if kinds is not None else "look-alike")
            false.append({"id": str(cands["id"][j]), "kind": str(cands["kind"][j]),
                          "case": int(cands["case"][j]), "chi2": float(cands["chi2"][j]),
                          "on": on})
    score["false_on_duds"] = on_dud
    score["false_on_field"] = score["false_candidates"] - on_dud
    score["n_duds"] = int(np.sum(np.asarray(truth["type"]) == "dud"))
    groups = {str(i): (str(g), str(sp)) for i, g, sp in zip(truth["id"], truth["group"],
                                                               truth["sep"], strict=True)}
    for f in fates:
        f["group"], f["sep"] = groups[f["id"]]
    return {"score": score, "funnel": funnel, "fates": fates, "n_tiles": len(tiles),
            "false": false}


def report(name, res, wall, cpu):
    s, f = res["score"], res["funnel"]
    a = s["area_deg2"]
    print(f"\n== {name}: {res['n_tiles']} tiles, {a:.4f} deg^2; {wall:.0f} s wall, "
          f"{cpu / 3600:.3f} core-hours ({cpu / 3600 / a:.2f} core-hours per deg^2)")
    print("recall (found / injected; a lens candidate of either kind is found):")
    wrong = {}
    for x in res["fates"]:
        if x["stage"] == "candidate" and x["type"] in ("quad", "double") \
                and x["kind"] != x["type"]:
            key = f"{x['type']} {x['group']} {x['sep']}"
            wrong[key] = wrong.get(key, 0) + 1
    for k, (n, m) in s["recall"].items():
        if m:
            other = f" ({wrong[k]} as the other kind)" if wrong.get(k) else ""
            print(f"  {k:22s} {n:3d} / {m:3d} = {n / m:.2f}{other}")
    br = s["bright_reached_classification"]
    print(f"bright lenses that reached classification: {br[0]} / {br[1]}")
    print("funnel: " + " -> ".join(f"{k} {v}" for k, v in f.items() if v is not None))
    lost = {}
    for x in res["fates"]:
        lost.setdefault(x["type"], {}).setdefault(x["stage"], 0)
        lost[x["type"]][x["stage"]] += 1
    for kind, d in lost.items():
        print(f"  injected {kind:6s}: " + ", ".join(f"{k} {v}" for k, v in d.items()))
    print(f"false candidates: {s['false_candidates']} ({s['false_candidates'] / res['n_tiles']:.1f}"
          f" per tile, {s['false_per_deg2']:.0f} per deg^2): {s['false_on_field']} on the "
          f"field ({s['false_on_field'] / a:.0f} per deg^2), {s['false_on_duds']} on the "
          f"{s['n_duds']} injected look-alikes")
    # the objects behind the numbers: each bright large lens not found, each false one
    for x in res["fates"]:
        if x["type"] in ("quad", "double") and (x["group"], x["sep"]) == ("bright", "large") \
                and x["stage"] != "candidate":
            got = f": {x['kind']} {x['status']}" if x["kind"] else ""
            print(f"  lost bright large {x['type']:6s} {x['id']} at {x['stage']}{got}")
    for x in res.get("false", []):
        print(f"  false {x['kind']:6s} {x['id']} (case {x['case']}, chi2 {x['chi2']:.3g}) "
              f"on the {x['on']}")


def _revision(root):
    """The commit of a checkout, or ``dirty-<commit>`` with uncommitted changes."""
    rev = subprocess.run(["git", "-C", str(root), "rev-parse", "--short=10", "HEAD"],
                         capture_output=True, text=True, check=True).stdout.strip()
    dirty = subprocess.run(["git", "-C", str(root), "status", "--porcelain", "--", "chitah",
                            "workflow", "Snakefile"], capture_output=True, text=True).stdout
    return f"dirty-{rev}" if dirty.strip() else rev


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seed", type=int, default=202)
    ap.add_argument("--tiles", type=int, default=6)
    ap.add_argument("--size", type=int, default=2000)
    ap.add_argument("--cores", type=int, default=2)
    ap.add_argument("--tiles-per-job", type=int, default=3,
                    help="tiles per job of the per-tile rules (default: 2 jobs of 3 tiles)")
    ap.add_argument("--baseline", help="git revision to run side by side")
    ap.add_argument("--keep", help="folder to work in (kept); default a temporary one")
    ap.add_argument("--json", help="write the results here")
    args = ap.parse_args()
    base = Path(args.keep or tempfile.mkdtemp(prefix="chitah-survey-"))
    release = base / f"release_s{args.seed}_{args.tiles}x{args.size}"
    if not (release / "truth.ecsv").exists():
        t = simulate(release, args.seed, args.tiles, args.size)
        print(f"simulated {args.tiles} tiles of {args.size} px (seed {args.seed}) in {t:.0f} s")
    out = {}
    # a kept folder's runs are reused only for the same code: named by commit (and
    # tiles per job); a checkout with uncommitted changes always runs again
    runs = [("new (this checkout)", ROOT, base / f"run_{_revision(ROOT)}_k{args.tiles_per_job}")]
    if args.baseline:
        wt = base / f"baseline_{args.baseline}"
        if not wt.exists():
            subprocess.run(["git", "-C", str(ROOT), "worktree", "add", "--detach", str(wt),
                            args.baseline], check=True, capture_output=True)
        runs.insert(0, (f"baseline ({args.baseline})", wt,
                        base / f"run_{_revision(wt)}_k{args.tiles_per_job}"))
    for name, code, wd in runs:
        if wd.name.startswith("run_dirty"):
            shutil.rmtree(wd, ignore_errors=True)
        if not (wd / "results/bench/candidates.h5").exists():
            wall = run_workflow(code, wd, release, args.cores, args.tiles_per_job)
        else:
            wall = float("nan")
        res = evaluate(wd, release / "truth.ecsv")
        cpu = cpu_seconds(wd)
        report(name, res, wall, cpu)
        out[name] = {"score": res["score"], "funnel": res["funnel"], "wall_s": wall,
                     "cpu_s": cpu, "fates": res["fates"], "false": res["false"]}
    if args.json:
        Path(args.json).write_text(json.dumps(out, indent=1, default=float))


if __name__ == "__main__":
    main()
