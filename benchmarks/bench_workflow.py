"""Wall time, memory and stage split of the default workflow run.

Usage::

    python benchmarks/bench_workflow.py [--cores 2] [--keep DIR]

Runs ``snakemake --cores N`` with the repository's config.yaml (the demo release: 4 tiles
of 1500 x 1500 pixels) in a fresh folder, then prints the wall time, objects per second,
the peak memory (max RSS) of every rule from Snakemake's benchmark files, and the time per
stage.  Then runs the detection and cutout stages on one tile of 1500 and one of 3000
pixels to show that their memory does not grow with the tile size.

``--scaling 4 12`` instead runs the demo with 4 and with 12 tiles and prints the marginal
wall time per tile and per object: what each further tile of a release costs on these
cores once the pipeline is full (start-up and the release-level steps cancel).
"""

from __future__ import annotations

import argparse
import csv
import itertools
import json
import subprocess
import sys
import tempfile
import time
from collections import defaultdict
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parents[1]


def run(workdir, config, cores, targets=()):
    cfg = Path(workdir) / "config.yaml"
    cfg.write_text(yaml.safe_dump(config))
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-m", "snakemake", "-s", str(ROOT / "Snakefile"),
                    "--configfile", str(cfg), "-d", str(workdir), "--cores", str(cores),
                    "--quiet", "all", *targets], check=True)
    return time.perf_counter() - t0


def benchmarks(workdir):
    """{rule: [(seconds, max_rss_MB), ...]} from the benchmark TSVs."""
    out = defaultdict(list)
    for p in Path(workdir, "benchmarks").rglob("*.tsv"):
        # benchmarks/{release}/{rule}/{tile}.tsv or benchmarks/{release}/{rule}.tsv
        rule = p.parent.name if p.parent.parent.parent.name == "benchmarks" else p.stem
        with open(p) as fh:
            row = next(csv.DictReader(fh, delimiter="\t"))
        rss = row.get("max_rss", "NA")
        out[rule].append((float(row["s"]), float(rss) if rss not in ("NA", "-") else float("nan")))
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cores", type=int, default=2)
    ap.add_argument("--keep", help="run in this folder instead of a temporary one")
    ap.add_argument("--scaling", type=int, nargs="+", metavar="N_TILES",
                    help="only time demo releases of these tile counts")
    args = ap.parse_args()
    config = yaml.safe_load((ROOT / "config.yaml").read_text())
    if args.scaling:
        return scaling(config, args.scaling, args.cores)
    wd = Path(args.keep or tempfile.mkdtemp(prefix="chitah-wf-"))
    wd.mkdir(parents=True, exist_ok=True)
    wall = run(wd, config, args.cores)
    summary = json.loads((wd / "results/demo/summary.json").read_text())
    n = summary["n_objects"]
    print(f"default run ({config['demo']['n_tiles']} tiles of {config['demo']['size']} px, "
          f"--cores {args.cores}): {wall:.0f} s wall, {n} objects classified, "
          f"{n / wall:.2f} objects/s overall")
    print(f"recovered {summary.get('recovered')} of {summary.get('injected_lenses')} injected "
          f"lenses; {summary.get('false_candidates')} false candidates")
    b = benchmarks(wd)
    total = sum(s for v in b.values() for s, _ in v)
    print(f"{'stage':>14} {'jobs':>5} {'CPU-side s':>11} {'share':>6} {'max RSS MB':>11}")
    for rule, v in sorted(b.items(), key=lambda kv: -sum(s for s, _ in kv[1])):
        s = sum(x for x, _ in v)
        print(f"{rule:>14} {len(v):5d} {s:11.1f} {100 * s / total:5.1f}% "
              f"{max(r for _, r in v):11.0f}")
    for size in (1500, 3000):
        d = Path(tempfile.mkdtemp(prefix=f"chitah-size{size}-"))
        cfg = {"releases": {"demo": {"path": "resources/demo", "simulate": True}},
               "demo": {"n_tiles": 1, "size": size, "seed": 2}}
        run(d, cfg, args.cores)
        bb = benchmarks(d)
        print(f"tile {size} px: max RSS detect {max(r for _, r in bb['detect']):.0f} MB, "
              f"cutouts {max(r for _, r in bb['cutouts']):.0f} MB, psf "
              f"{max(r for _, r in bb['psf']):.0f} MB")


def scaling(config, counts, cores):
    print(f"{'tiles':>6} {'objects':>8} {'wall s':>7}")
    rows = []
    for n_tiles in counts:
        cfg = {**config, "demo": {**config["demo"], "n_tiles": n_tiles}}
        wd = Path(tempfile.mkdtemp(prefix=f"chitah-wf{n_tiles}-"))
        wall = run(wd, cfg, cores)
        n = json.loads((wd / "results/demo/summary.json").read_text())["n_objects"]
        rows.append((n_tiles, n, wall))
        print(f"{n_tiles:6d} {n:8d} {wall:7.1f}")
    for (t0, n0, w0), (t1, n1, w1) in itertools.pairwise(rows):
        print(f"marginal {t0}->{t1} tiles on {cores} cores: {(w1 - w0) / (t1 - t0):.1f} s wall "
              f"per tile, {(w1 - w0) / (n1 - n0) * 1e3:.0f} ms wall per object")


if __name__ == "__main__":
    main()
