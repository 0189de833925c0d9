"""How long Snakemake takes to plan a release of many tiles (a dry run).

Usage::

    python benchmarks/bench_dag.py [--tiles 250 1000 4000]

For each count, makes a release folder of that many placeholder tiles (empty
``{tile}_g.fits`` / ``{tile}_z.fits``; a dry run never opens them) and times
``snakemake -n`` on it: the planning overhead a survey pays before the first job starts,
and on every rerun.  Prints seconds, jobs planned, and milliseconds per tile.
"""

from __future__ import annotations

import argparse
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parents[1]


def plan(n_tiles):
    wd = Path(tempfile.mkdtemp(prefix=f"chitah-dag{n_tiles}-"))
    tiles = wd / "tiles"
    tiles.mkdir()
    for i in range(n_tiles):
        for band in ("g", "z"):
            (tiles / f"t{i:05d}_{band}.fits").touch()
    cfg = wd / "config.yaml"
    cfg.write_text(yaml.safe_dump({"releases": {"big": {"path": str(tiles)}}}))
    t0 = time.perf_counter()
    res = subprocess.run([sys.executable, "-m", "snakemake", "-s", str(ROOT / "Snakefile"),
                          "--configfile", str(cfg), "-d", str(wd), "-n", "--cores", "2"],
                         capture_output=True, text=True, check=True)
    seconds = time.perf_counter() - t0
    m = re.search(r"^total\s+(\d+)", res.stdout, flags=re.M)
    return seconds, int(m.group(1)) if m else -1


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--tiles", type=int, nargs="+", default=[250, 1000, 4000])
    args = ap.parse_args()
    print(f"{'tiles':>7} {'jobs':>7} {'dry run s':>10} {'ms/tile':>8}")
    for n in args.tiles:
        s, jobs = plan(n)
        print(f"{n:7d} {jobs:7d} {s:10.1f} {1e3 * s / n:8.1f}")


if __name__ == "__main__":
    main()
