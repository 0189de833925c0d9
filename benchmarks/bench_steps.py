"""What each step beyond the paper costs and buys, on data that looks like the sky.

Usage::

    python benchmarks/bench_survey.py --seed S --keep RUNS/kS        # once per seed
    python benchmarks/bench_steps.py --runs RUNS/k* --study STUDY --data ../shared/data \\
        [--only NAME ...] [--json FILE]

For the recommended default and for each variant that turns one step off (its switch at
the value of ``Settings.paper()``; :data:`chitah.method.classify.STEPS`, and the settings
that are not steps), in one run:

* the cutout stacks of every kept survey release (``bench_survey.py --keep``) classified
  again in process (two workers), each release's catalogue made as the workflow makes it
  and scored by ``bench_survey.evaluate``: bright large quads and doubles found, false
  candidates (on the field, on the injected look-alikes), and the classification's own
  time per object (the catalogue's ``time_ms``: comparable between rows of one run);
* ``chitah study`` on the realistic mocks in ``--study`` (made once with a seed never tuned
  on; reused): bright large quads and doubles TPR / FPR at the paper's thresholds;
* ``chitah validate``: CASTLES rendered quads and doubles, the HST/JWST lenses degraded to
  ground-based seeing, COSMOS 5921+0638, and the candidates on the HSC and BASS fields.

One line per variant; the default's first.  A variant is worth removing where it saves
time and costs nothing on any of these (or costs real lenses for no false candidate).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "benchmarks"))

#: Settings that are not steps of STEPS but were added beyond the paper too.
OTHER = ("quad_over_double", "use_variance", "smooth_peaks", "centroid_start",
         "double_model")


def variants():
    """``{name: settings changes}``: the default, then one step off at a time."""
    from chitah.method.classify import STEPS
    from chitah.method.settings import PAPER, Settings

    default = Settings()
    out = {"default": {}}
    for step in STEPS:  # each of its settings that the paper sets and the default changes
        for switch in step.settings:
            if switch in PAPER and getattr(default, switch) != PAPER[switch]:
                out.setdefault(f"no_{switch}", {switch: PAPER[switch]})
    for switch in OTHER:
        if getattr(default, switch) != PAPER[switch]:
            out[f"no_{switch}"] = {switch: PAPER[switch]}
    return out


def _classify(stack, cat, changes):
    from chitah.method.settings import Settings
    from chitah.steps.classify import classify_stack

    classify_stack(stack, cat, settings=Settings().with_(**changes), progress=False)
    return cat


def survey(runs, out, changes, pool):
    """Each kept release classified with ``changes``: scores and time per object."""
    import bench_survey
    from astropy.table import Table

    from chitah.steps.release import aggregate_release

    scores, times = [], []
    for run in runs:
        # the newest run of the folder (bench_survey.py names them by commit)
        wd = max(Path(run).glob("run_*/results/bench/candidates.h5"),
                 key=lambda p: p.stat().st_mtime).parents[2]
        truth = next(Path(run).glob("release_*/truth.ecsv"))
        new = out / Path(run).name
        (new / "results/bench/classify").mkdir(parents=True, exist_ok=True)
        pre = new / "results/bench/preselect"
        if not pre.exists():
            pre.symlink_to((wd / "results/bench/preselect").resolve())
        stacks = sorted((wd / "results/bench/cutouts").glob("*.h5"))
        cats = [new / "results/bench/classify" / s.name for s in stacks]
        list(pool.map(_classify, stacks, cats, [changes] * len(stacks)))
        aggregate_release(cats, stacks, new / "results/bench/candidates.h5", release="bench",
                          config={})
        res = bench_survey.evaluate(new, truth)
        scores.append(res["score"])
        for c in cats:
            t = Table.read(c, path="candidates")
            times.extend(np.asarray(t["time_ms"]).tolist())
    return scores, float(np.mean(times)) if times else float("nan")


def bench_mix(systems, changes):
    """CPU ms per object of ``bench_classify.py``'s mix (one core, in process)."""
    from chitah.method.classify import classify_batch
    from chitah.method.settings import Settings

    g = np.array([s.g for s in systems])
    z = np.array([s.z for s in systems])
    t0 = time.process_time()
    classify_batch(g, z, systems[0].psf_g, systems[0].psf_z, 0.186,
                   settings=Settings().with_(**changes))
    return (time.process_time() - t0) / len(systems) * 1e3


def _pool_survey(scores):
    """Pooled bright large quads / doubles found and false candidates."""
    tot = {}
    for s in scores:
        for k in ("quad", "double"):
            found, n = s["recall"][f"{k} bright large"]
            a, b = tot.get(k, (0, 0))
            tot[k] = (a + found, b + n)
        for k in ("false_candidates", "false_on_field", "false_on_duds"):
            tot[k] = tot.get(k, 0) + s[k]
    return tot


def study(folder, changes, label, args):
    """The study mocks in ``folder`` (``--population``) classified with ``changes``."""
    cmd = [sys.executable, "-m", "chitah.cli", "study", "-o", str(folder), "--population",
           args.population, "--psf", "gaussian", "--seed", str(args.study_seed), "--n-quads",
           str(args.n_quads), "--n-doubles", str(args.n_doubles), "--n-duds",
           str(args.n_duds), "--jobs", "2", "--quiet", "--label", label,
           "--settings", json.dumps(changes)]
    subprocess.run(cmd, check=True, capture_output=True, text=True)
    r = json.load(open(Path(folder) / f"{label}_gaussian.json"))  # the PSF appended
    q = r["roc"]["quad"]["bright"]["large"]["marked"]["4.0"]
    d = r["roc"]["double"]["bright"]["large"]["marked"]["1.0"]
    return {"quad": (q["tpr"], q["fpr"]), "double": (d["tpr"], d["fpr"]),
            "counts": _study_counts(folder, r["settings"], r["simulation"]["key"])}


def _study_counts(folder, settings, key):
    """Over every mock of all groups: (true quads found as quad lenses, other mocks
    taken for quad lenses, true doubles found as doubles, others taken for doubles)."""
    from astropy.table import Table

    from chitah.evaluation.study import code_digest
    from chitah.io.catalog import read_catalog
    from chitah.method.settings import Settings

    # the files chitah.evaluation.study.run_study names: this mock set, settings and code
    digest = Settings.from_dict(settings).digest()
    cat = read_catalog(Path(folder) / f"catalogue_{key}_{digest}_{code_digest()}.h5")
    truth = Table.read(Path(folder) / f"truth_{key}.ecsv", format="ascii.ecsv")
    kind, lens = np.asarray(cat["kind"]), np.asarray(cat["is_lens"], bool)
    typ = np.asarray(truth["type"])
    out = []
    for k in ("quad", "double"):
        taken = lens & (kind == k)
        out += [int(np.sum(taken & (typ == k))), int(np.sum(taken & (typ != k)))]
    return tuple(out)


def validate(data, out, changes):
    """``chitah validate`` with ``changes``: its summary numbers."""
    cmd = [sys.executable, "-m", "chitah.cli", "validate", "--data", str(data), "-o", str(out),
           "--settings", json.dumps(changes)]
    subprocess.run(cmd, check=True, capture_output=True, text=True)
    v = json.load(open(Path(out) / "validation.json"))
    kl, rl, rs = v["known_lenses"], v["real_lenses"], v["real_skies"]
    return {"castles": (kl["quad"]["rendered_recovered"], kl["double"]["rendered_recovered"]),
            "real": (rl["quad"]["found"], rl["double"]["found"]),
            "cosmos": (v["cosmos5921"]["kind"], v["cosmos5921"]["is_lens"],
                       v["cosmos5921"]["chi2"], v["cosmos5921"]["theta_e"]),
            "skies": int(rs["hsc_cosmos"]["is_lens"]) + rs["bass_mzls"]["candidates"]}


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", nargs="+", required=True, help="bench_survey.py --keep folders")
    ap.add_argument("--study", help="folder of the study mocks of --population and "
                                    "--study-seed (made if absent)")
    ap.add_argument("--study-seed", type=int, default=67)
    ap.add_argument("--population", choices=("realistic", "study"), default="realistic",
                    help="the mocks of --study: realistic (default) or the paper's bench")
    ap.add_argument("--n-quads", type=int, default=200)
    ap.add_argument("--n-doubles", type=int, default=200)
    ap.add_argument("--n-duds", type=int, default=80)
    ap.add_argument("--n-mix", type=int, default=120,
                    help="objects of bench_classify.py's mix timed in process")
    ap.add_argument("--data", help="the real-data folder for chitah validate")
    ap.add_argument("--variant", action="append",
                    help="another variant, NAME=JSON of settings changes (repeatable)")
    ap.add_argument("--only", nargs="*", help="variants to run (default: all)")
    ap.add_argument("--out", help="work folder (default: a temporary one)")
    ap.add_argument("--json", help="write every variant's numbers here")
    args = ap.parse_args()
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    out = Path(args.out or tempfile.mkdtemp(prefix="chitah-steps-"))
    todo = variants()
    for item in args.variant or ():
        name, _, changes = item.partition("=")
        try:
            todo[name] = json.loads(changes)
        except ValueError:
            ap.error(f"--variant {item!r}: expected NAME=JSON, e.g. "
                     "'strict={\"chi2_quad\": 3}'")
    if args.only:
        todo = {k: v for k, v in todo.items() if k == "default" or k in args.only}
    results = {}
    sys.path.insert(0, str(ROOT / "tests"))
    from bench_classify import build

    systems = build(args.n_mix, 1)
    print("| variant | ms/object (bench mix) | ms/object (survey) | bright large quads | "
          "bright large doubles | "
          "false (field / look-alikes) | study realistic quads TPR/FPR | doubles TPR/FPR | "
          "all mocks: quads found / false, doubles found / false | "
          "CASTLES q/d | real pixels q/d | COSMOS (chi2, theta_e) | HSC+BASS candidates |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    from chitah.evaluation.study import code_digest

    code = code_digest()
    with ProcessPoolExecutor(max_workers=2) as pool:
        for name, changes in todo.items():
            t0 = time.perf_counter()
            done = out / name / "result.json"
            inputs = {"changes": changes, "code": code, "runs": [str(p) for p in args.runs],
                      "study": args.study, "study_seed": args.study_seed,
                      "population": args.population, "n_mocks": [args.n_quads, args.n_doubles,
                                                                 args.n_duds],
                      "data": args.data}
            if done.exists():  # an earlier run of the same variant, inputs and code: reused
                r = json.loads(done.read_text())
                if r.get("inputs") == inputs:
                    results[name] = r
                    print(r["line"], flush=True)
                    continue
            scores, ms = survey(args.runs, out / name, changes, pool)
            p = _pool_survey(scores)
            r = {"changes": changes, "inputs": inputs, "ms_per_object": ms, "survey": p,
                 "per_release": scores}
            r["ms_bench_mix"] = mix = bench_mix(systems, changes)
            cells = [f"{mix:.1f}", f"{ms:.1f}", "{}/{}".format(*p["quad"]),
                     "{}/{}".format(*p["double"]),
                     f"{p['false_candidates']} ({p['false_on_field']} / {p['false_on_duds']})"]
            if args.study:
                s = study(args.study, changes, f"steps_{name}", args)
                r["study"] = s
                cells += ["{:.3f} / {:.3f}".format(*s["quad"]),
                          "{:.3f} / {:.3f}".format(*s["double"]),
                          "{} / {}, {} / {}".format(*s["counts"])]
            else:
                cells += ["", "", ""]
            if args.data:
                v = validate(args.data, out / name / "validation", changes)
                r["validate"] = v
                k, lens, chi2, te = v["cosmos"]
                cells += ["{}/{}".format(*v["castles"]), "{}/{}".format(*v["real"]),
                          f"{k}{'' if lens else ' (no)'} {chi2:.2f}, {te:.3f}\"",
                          str(v["skies"])]
            else:
                cells += ["", "", "", ""]
            r["line"] = (f"| {name} {json.dumps(changes) if changes else ''} | "
                         + " | ".join(cells) + " |")
            results[name] = r
            done.write_text(json.dumps(r, default=str))
            print(r["line"], flush=True)
            print(f"  ({name}: {time.perf_counter() - t0:.0f} s)", file=sys.stderr, flush=True)
    if args.json:
        Path(args.json).write_text(json.dumps(results, indent=1, default=str))


if __name__ == "__main__":
    main()
