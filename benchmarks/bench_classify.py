"""Speed and memory of ``chitah classify``.

Usage::

    python benchmarks/bench_classify.py [--n 500] [--big 5000] [--seed 1]

Builds a stack of ``--n`` mixed synthetic objects (1/4 quads, 1/4 doubles, 1/2 galaxies
with random point sources, CFHTLS-like: 43x43 px of 0.186", Gaussian PSFs 0.8"/0.7"),
then prints: ms per object on one core (in this process; the default and the paper
preset), peak memory (max RSS of a ``chitah classify`` subprocess) for ``--n`` and
``--big`` objects, and the wall-time speed-up of ``--jobs 2``.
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

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
from synth import make_system

from chitah.io.stack import write_stack
from chitah.method.settings import Settings
from chitah.steps.classify import classify_stack


def build(n, seed):
    rng = np.random.default_rng(seed)
    systems = []
    for i in range(n):
        kind = ("quad", "double", "none", "none")[i % 4]
        te = rng.uniform(0.6, 2.2)
        if kind == "none":
            k = int(rng.integers(2, 5))
            pos = (21 + rng.uniform(-12, 12, k), 21 + rng.uniform(-12, 12, k))
            systems.append(make_system("none", positions=pos, seed=seed * 100000 + i,
                                       qso_z=rng.uniform(20.5, 23)))
        else:
            systems.append(make_system(kind, theta_e=te, seed=seed * 100000 + i,
                                       qso_z=rng.uniform(20.5, 23)))
    return systems


def write(systems, path, repeat=1):
    g = np.array([s.g for s in systems] * repeat, dtype=np.float32)
    z = np.array([s.z for s in systems] * repeat, dtype=np.float32)
    objects = np.zeros(len(g), dtype=[("id", "U16")])
    objects["id"] = [f"o{i}" for i in range(len(g))]
    write_stack(path, objects, {"g": g, "z": z},
                {"g": systems[0].psf_g, "z": systems[0].psf_z}, 0.186, "g", "z")


_MEASURE = """
import re, resource, subprocess, sys
p = subprocess.run(sys.argv[1:], capture_output=True, text=True, check=True)
secs = re.search(r"in ([0-9.]+) s", p.stderr).group(1)
print(resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss, secs)
"""


def run_cli(stack, out, jobs):
    """Wall time, classification time (s) and peak RSS (MB, the process and its workers)."""
    t0 = time.perf_counter()
    cmd = [sys.executable, "-m", "chitah.cli", "classify", str(stack), "-o", str(out),
           "--jobs", str(jobs), "--quiet"]
    res = subprocess.run([sys.executable, "-c", _MEASURE, *cmd], capture_output=True,
                         text=True, check=True)
    rss_kb, secs = res.stdout.split()
    return time.perf_counter() - t0, float(secs), int(rss_kb) / 1024


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=500)
    ap.add_argument("--big", type=int, default=5000)
    ap.add_argument("--seed", type=int, default=1)
    args = ap.parse_args()
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    tmp = Path(tempfile.mkdtemp(prefix="chitah-bench-"))
    systems = build(args.n, args.seed)
    small, big = tmp / "small.h5", tmp / "big.h5"
    write(systems, small)
    write(systems, big, repeat=max(1, args.big // args.n))

    t0 = time.perf_counter()
    summary = classify_stack(small, tmp / "cat.h5", progress=False)
    t1 = time.perf_counter() - t0
    t0 = time.perf_counter()
    paper = classify_stack(small, tmp / "cat_paper.h5", settings=Settings.paper(),
                           progress=False)
    tp = time.perf_counter() - t0
    print(f"objects: {args.n} (quads, doubles, galaxies with random point sources)")
    for name, t, s in (("default", t1, summary), ("paper preset", tp, paper)):
        print(f"one core, in process, {name}: {t / args.n * 1e3:.1f} ms/object "
              f"({args.n / t:.1f} objects/s); lens candidates {s['quad_lenses']} quad, "
              f"{s['double_lenses']} double; status {s['status']}")
    print(f"default / paper preset time: {t1 / tp:.2f}x")
    w1, s1, m1 = run_cli(small, tmp / "c1.h5", 1)
    w2, s2, m2 = run_cli(small, tmp / "c2.h5", 2)
    print(f"chitah classify --jobs 1: {s1:.1f} s ({w1:.1f} s wall with start-up); "
          f"--jobs 2: {s2:.1f} s ({w2:.1f} s wall); speed-up {s1 / s2:.2f}x "
          f"({w1 / w2:.2f}x wall)")
    nb = max(1, args.big // args.n) * args.n
    _, sb, mb = run_cli(big, tmp / "cb.h5", 1)
    print(f"peak memory (max RSS of the largest process): {m1:.0f} MB for {args.n} objects, "
          f"{mb:.0f} MB for {nb} objects ({nb / sb:.1f} objects/s); --jobs 2: {m2:.0f} MB")


if __name__ == "__main__":
    main()
