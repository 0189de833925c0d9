"""Cost and effect of every check beyond the paper (:mod:`chitah.method.checks`), in one run.

Usage::

    python benchmarks/bench_checks.py [--n 200] [--seed 1]

Classifies the ``bench_classify`` objects (one core) with each check's ``measure`` and
``rejects`` timed, and prints per check: the attempts it looked at, how many it
rejected, its time per attempt looked at and per object classified, and the whole
classification's ms per object for scale.
"""

from __future__ import annotations

import argparse
import sys
import time
from collections import defaultdict
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_classify import build

from chitah.method.checks import CHECKS
from chitah.method.classify import classify_batch


def _timed(check, spent):
    measure, rejects = check.measure, check.rejects

    def timed_measure(a, settings):
        t0 = time.perf_counter()
        out = measure(a, settings)
        spent[check.__class__.__name__]["s"] += time.perf_counter() - t0
        spent[check.__class__.__name__]["seen"] += 1
        return out

    def timed_rejects(a, value, settings):
        t0 = time.perf_counter()
        out = rejects(a, value, settings)
        spent[check.__class__.__name__]["s"] += time.perf_counter() - t0
        spent[check.__class__.__name__]["rejected"] += int(out)
        return out

    return timed_measure, timed_rejects


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=200)
    ap.add_argument("--seed", type=int, default=1)
    args = ap.parse_args()
    systems = build(args.n, args.seed)
    g = np.array([s.g for s in systems])
    z = np.array([s.z for s in systems])
    spent = defaultdict(lambda: {"s": 0.0, "seen": 0, "rejected": 0})
    checks = [c for stage in CHECKS.values() for c in stage]
    for c in checks:
        c.measure, c.rejects = _timed(c, spent)
    try:
        t0 = time.perf_counter()
        classify_batch(g, z, systems[0].psf_g, systems[0].psf_z, 0.186)
        total = (time.perf_counter() - t0) / len(g) * 1e3
    finally:
        for c in checks:
            del c.measure, c.rejects
    print(f"{len(g)} objects, {total:.1f} ms per object classified (default settings)")
    print(f"{'check':14s} {'status':14s} {'looked at':>9s} {'rejected':>8s} "
          f"{'us/attempt':>10s} {'ms/object':>9s}")
    for c in checks:
        name = c.__class__.__name__
        d = spent[name]
        per = d["s"] / max(d["seen"], 1) * 1e6
        print(f"{name:14s} {c.status or '(column)':14s} {d['seen']:9d} {d['rejected']:8d} "
              f"{per:10.1f} {d['s'] / len(g) * 1e3:9.3f}")


if __name__ == "__main__":
    main()
