"""How long Snakemake takes to plan a release of many tiles (a dry run).

Usage::

    python benchmarks/bench_dag.py [--tiles 250 1000 4000] [--tiles-per-job 50] [--baseline REV]

For each count, makes a release folder of that many placeholder tiles (empty
``{tile}_g.fits`` / ``{tile}_z.fits``; a dry run never opens them) and times
``snakemake -n`` on it: the planning overhead a survey pays before the first job starts,
and on every rerun, with ``--tiles-per-job`` tiles per job of the per-tile rules (a
version without that setting plans a job per tile).  Prints seconds (wall, and the CPU
of the Snakemake process, steadier on a shared machine), jobs planned, and milliseconds
per tile.  With ``--baseline REV`` the same release is planned, interleaved, by git
revision REV too (checked out in a temporary worktree): compare the two in one run.
"""

from __future__ import annotations

import argparse
import os
import re
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parents[1]


def make_release(n_tiles):
    wd = Path(tempfile.mkdtemp(prefix=f"chitah-dag{n_tiles}-"))
    tiles = wd / "tiles"
    tiles.mkdir()
    for i in range(n_tiles):
        for band in ("g", "z"):
            (tiles / f"t{i:05d}_{band}.fits").touch()
    return wd


def plan(wd, root=ROOT, tiles_per_job=50):
    """(wall s, CPU s, jobs) of ``snakemake -n`` of the checkout ``root`` in ``wd``."""
    shutil.rmtree(wd / ".snakemake", ignore_errors=True)
    config = {"releases": {"big": {"path": str(wd / "tiles")}}}
    if "tiles_per_job" in (root / "workflow/schemas/config.schema.yaml").read_text():
        config["tiles_per_job"] = tiles_per_job
    cfg = wd / "config.yaml"
    cfg.write_text(yaml.safe_dump(config))
    env = {**os.environ, "PYTHONPATH": str(root)}
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    res = subprocess.run([sys.executable, "-m", "snakemake", "-s", str(root / "Snakefile"),
                          "--configfile", str(cfg), "-d", str(wd), "-n", "--cores", "2"],
                         capture_output=True, text=True, check=True, env=env, cwd=wd)
    seconds = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    m = re.search(r"^total\s+(\d+)", res.stdout, flags=re.M)
    return seconds, cpu, int(m.group(1)) if m else -1


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--tiles", type=int, nargs="+", default=[250, 1000, 4000])
    ap.add_argument("--tiles-per-job", type=int, default=50)
    ap.add_argument("--baseline", help="git revision to plan beside this checkout")
    args = ap.parse_args()
    roots = {"this checkout": ROOT}
    if args.baseline:
        wt = Path(tempfile.mkdtemp(prefix="chitah-dag-baseline-")) / args.baseline
        subprocess.run(["git", "-C", str(ROOT), "worktree", "add", "--detach", str(wt),
                        args.baseline], check=True, capture_output=True)
        roots = {f"baseline {args.baseline}": wt, **roots}
    print(f"{'version':>24} {'tiles':>7} {'jobs':>7} {'dry run s':>10} {'CPU s':>7} "
          f"{'ms/tile':>8}", flush=True)
    try:
        for n in args.tiles:
            wd = make_release(n)
            for name, root in roots.items():
                s, cpu, jobs = plan(wd, root, args.tiles_per_job)
                print(f"{name:>24} {n:7d} {jobs:7d} {s:10.1f} {cpu:7.1f} {1e3 * s / n:8.1f}",
                      flush=True)
            shutil.rmtree(wd, ignore_errors=True)
    finally:
        if args.baseline:
            subprocess.run(["git", "-C", str(ROOT), "worktree", "remove", "--force",
                            str(roots[f"baseline {args.baseline}"])], capture_output=True)


if __name__ == "__main__":
    main()
