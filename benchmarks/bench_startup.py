"""Start-up cost of a ``chitah classify`` job: what every tile pays before it classifies.

Usage::

    python benchmarks/bench_startup.py [--repeat 5] [--baseline REV]

Writes a one-object cutout stack, then times (median of ``--repeat`` runs, each a fresh
Python process started from a neutral folder) ``chitah classify`` on it and the bare
import of the classify step, and says which heavy packages the import pulls in.  With
``--baseline REV`` the same is measured, interleaved, for git revision REV (checked out
in a temporary worktree): compare the two in one run, the machine being shared.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
HEAVY = ("astropy", "scipy.optimize", "scipy.signal", "matplotlib", "photutils", "reproject")
IMPORT = ("import sys, chitah.cli, chitah.steps.classify; "
          f"print(' '.join(m for m in {HEAVY!r} if m in sys.modules))")


def tiny_stack(path):
    sys.path.insert(0, str(ROOT / "tests"))
    from synth import make_system

    from chitah.io.stack import write_stack

    s = make_system("quad", seed=1)
    objects = np.zeros(1, dtype=[("id", "U8")])
    objects["id"] = ["o1"]
    write_stack(path, objects, {"g": s.g[None], "z": s.z[None]}, {"g": s.psf_g, "z": s.psf_z},
                0.186, "g", "z")


def timed(cmd, root, cwd):
    env = {**os.environ, "PYTHONPATH": str(root), "PYTHONWARNINGS": "ignore"}
    t0 = time.perf_counter()
    out = subprocess.run(cmd, check=True, env=env, cwd=cwd, capture_output=True, text=True)
    return time.perf_counter() - t0, out.stdout.strip()


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--baseline", help="git revision to measure beside this checkout")
    args = ap.parse_args()
    work = Path(tempfile.mkdtemp(prefix="chitah-startup-"))
    stack = work / "one.h5"
    tiny_stack(stack)
    roots = {"this checkout": ROOT}
    if args.baseline:
        wt = work / f"baseline_{args.baseline}"
        subprocess.run(["git", "-C", str(ROOT), "worktree", "add", "--detach", str(wt),
                        args.baseline], check=True, capture_output=True)
        roots = {f"baseline {args.baseline}": wt, **roots}
    times = {name: {"classify": [], "import": []} for name in roots}
    heavy = {}
    for k in range(args.repeat):
        for name, root in roots.items():
            out = work / f"c_{k}.h5"
            t, _ = timed([sys.executable, "-m", "chitah.cli", "classify", str(stack), "-o",
                          str(out), "--quiet"], root, work)
            out.unlink()
            times[name]["classify"].append(t)
            t, mods = timed([sys.executable, "-c", IMPORT], root, work)
            times[name]["import"].append(t)
            heavy[name] = mods or "none"
    for name, t in times.items():
        print(f"{name:24s} chitah classify (1 object) {np.median(t['classify']):.2f} s, "
              f"import {np.median(t['import']):.2f} s (median of {args.repeat}); "
              f"heavy packages imported: {heavy[name]}")
    if args.baseline:
        subprocess.run(["git", "-C", str(ROOT), "worktree", "remove", "--force",
                        str(roots[f'baseline {args.baseline}'])], capture_output=True)


if __name__ == "__main__":
    main()
