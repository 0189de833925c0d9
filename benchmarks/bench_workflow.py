"""Wall time, memory and stage split of the default workflow run.

Usage::

    python benchmarks/bench_workflow.py [--cores 2] [--keep DIR]

Runs ``snakemake --cores N`` with the repository's config.yaml (the demo release: 4 tiles
of 1500 x 1500 pixels) in a fresh folder, then prints the wall time, objects per second,
the peak memory (max RSS) of every rule from Snakemake's benchmark files, and the time per
stage.  Then runs the detection and cutout stages on one tile of 1500 and one of 3000
pixels to show that their memory does not grow with the tile size.
"""

from __future__ import annotations

import argparse
import csv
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
    args = ap.parse_args()
    config = yaml.safe_load((ROOT / "config.yaml").read_text())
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


if __name__ == "__main__":
    main()
