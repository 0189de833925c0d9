"""Cost of the doubles' ``flux_excess`` measurement, in one run.

Usage::

    python benchmarks/bench_flux_excess.py [--n 200] [--seed 1]

Classifies the ``bench_classify`` objects twice with and twice without the step
(interleaved, one core) and prints ms per object, and the step's own time per fitted
double and per object.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_classify import build

import chitah.lensstage as ls
from chitah.classify import classify_batch


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=200)
    ap.add_argument("--seed", type=int, default=1)
    args = ap.parse_args()
    systems = build(args.n, args.seed)
    g = np.array([s.g for s in systems])
    z = np.array([s.z for s in systems])
    real = ls._flux_excess
    spent = {"s": 0.0, "doubles": 0}

    def timed(doubles):
        t0 = time.perf_counter()
        real(doubles)
        spent["s"] += time.perf_counter() - t0
        spent["doubles"] += len(doubles)

    runs = {"with": [], "without": []}
    try:
        for _ in range(2):
            for name, step in (("with", timed), ("without", lambda doubles: None)):
                ls._flux_excess = step
                t0 = time.perf_counter()
                classify_batch(g, z, systems[0].psf_g, systems[0].psf_z, 0.186)
                runs[name].append((time.perf_counter() - t0) / len(g) * 1e3)
    finally:
        ls._flux_excess = real
    for name, ms in runs.items():
        print(f"{name:8s} flux_excess: " + ", ".join(f"{m:.1f}" for m in ms) + " ms/object")
    per_double = spent["s"] / max(spent["doubles"], 1) * 1e6
    print(f"the step itself: {per_double:.1f} us per fitted double, "
          f"{spent['s'] / (2 * len(g)) * 1e3:.4f} ms per object")


if __name__ == "__main__":
    main()
