"""Peak memory of the per-tile steps against the tile size.

Usage::

    python benchmarks/bench_memory.py [--sizes 1500 3000 6000]

Simulates a one-tile demo release of each size, then runs the detection, PSF and cutout
steps each in a fresh interpreter and prints two numbers per step: the peak of Python's
own allocations (``tracemalloc``: the arrays the step holds) and the process's max RSS
(which also counts memory-mapped tile pages the step touched and the libraries). The
first must stay flat as tiles grow: detection works on blocks of at most 1152^2 pixels,
the PSF and the cutouts read stamps by section.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
from pathlib import Path

STEP = r"""
import json, resource, sys, tracemalloc
from chitah.steps.tile import cutout_step, detect_step, psf_step, preselect_step
d, step = sys.argv[1], sys.argv[2]
rel, res = f"{d}/release", f"{d}/out"
tracemalloc.start()
if step == "detect":
    detect_step(rel, "demo00", "g", "z", f"{res}/det.ecsv", zeropoint={"g": 30.0, "z": 30.0})
elif step == "psf":
    psf_step(rel, "demo00", "z", f"{res}/det.ecsv", f"{res}/psf_z.fits", f"{res}/psf_z.json")
    psf_step(rel, "demo00", "g", f"{res}/det.ecsv", f"{res}/psf_g.fits", f"{res}/psf_g.json")
else:
    preselect_step(f"{res}/det.ecsv", "g", "z", {}, f"{res}/pre.ecsv")
    cutout_step(rel, "demo00", "g", "z", f"{res}/pre.ecsv", f"{res}/psf_g.fits",
                f"{res}/psf_z.fits", 43, f"{res}/stack.h5")
peak = tracemalloc.get_traced_memory()[1]
print(json.dumps({"heap": peak / 1e6,
                  "rss": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1e3}))
"""


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[1500, 3000, 6000])
    args = ap.parse_args()
    print(f"{'tile px':>8} {'Mpx':>6} {'step':>8} {'heap peak MB':>13} {'max RSS MB':>11}")
    for size in args.sizes:
        d = Path(tempfile.mkdtemp(prefix=f"chitah-mem{size}-"))
        (d / "out").mkdir()
        subprocess.run([sys.executable, "-c",
                        "import sys; from chitah.steps.tile import make_demo_release; "
                        "make_demo_release(sys.argv[1], {'n_tiles': 1, 'size': int(sys.argv[2]),"
                        " 'seed': 2})", str(d / "release"), str(size)], check=True)
        for step in ("detect", "psf", "cutouts"):
            res = subprocess.run([sys.executable, "-c", STEP, str(d), step], check=True,
                                 capture_output=True, text=True)
            m = json.loads(res.stdout.strip().splitlines()[-1])
            print(f"{size:8d} {size * size / 1e6:6.1f} {step:>8} {m['heap']:13.1f} "
                  f"{m['rss']:11.0f}", flush=True)


if __name__ == "__main__":
    main()
