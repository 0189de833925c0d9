"""Cost and effect of the recentred lens centroid (``recentre_fwhm``), in one run.

Usage::

    python benchmarks/bench_recentre.py [--n 160] [--seed 1] [--rounds 3]

Classifies the ``bench_classify`` mix (one core, in this process) with the default and
with ``recentre_fwhm = 0``, interleaved, and prints ms per object for each (median of the
rounds), their ratio, how many objects carry the ``recentred`` flag and how many
decisions differ.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_classify import build

from chitah.columns import FLAGS
from chitah.method.classify import classify_batch
from chitah.method.settings import Settings


def run(systems, settings):
    g = np.array([s.g for s in systems])
    z = np.array([s.z for s in systems])
    t0 = time.perf_counter()
    rows = classify_batch(g, z, systems[0].psf_g, systems[0].psf_z, 0.186, settings=settings)
    return (time.perf_counter() - t0) / len(systems) * 1e3, rows


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=160)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--rounds", type=int, default=3)
    args = ap.parse_args(argv)
    systems = build(args.n, args.seed)
    variants = {"default": Settings(), "recentre_fwhm=0": Settings(recentre_fwhm=0.0)}
    times = {k: [] for k in variants}
    rows = {}
    for _ in range(args.rounds):
        for name, settings in variants.items():
            ms, rows[name] = run(systems, settings)
            times[name].append(ms)
    on, off = (np.median(times[k]) for k in variants)
    flagged = int(np.sum((rows["default"]["flags"] & FLAGS["recentred"]) > 0))
    changed = int(np.sum((rows["default"]["is_lens"] != rows["recentre_fwhm=0"]["is_lens"])
                         | (rows["default"]["kind"] != rows["recentre_fwhm=0"]["kind"])))
    print(f"{args.n} objects, {args.rounds} rounds (median), one core")
    print(f"default          {on:7.1f} ms/object")
    print(f"recentre_fwhm=0  {off:7.1f} ms/object")
    print(f"ratio            {on / off:7.3f}  ({on - off:+.1f} ms/object)")
    print(f"objects whose accepted attempt is recentred: {flagged}; decisions changed: "
          f"{changed}")


if __name__ == "__main__":
    main()
