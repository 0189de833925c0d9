"""Cost of the preselection's two-colour decomposition and of its colour residual, in one run.

Usage::

    python benchmarks/bench_decompose.py [--n 256] [--seed 1] [--repeat 3]

Decomposes ``n`` synthetic 43 x 43 stamps (galaxies alone, Case 1 and Case 2 quads, a
few stars; Moffat PSFs, g wider than z) as the preselection does
(:func:`chitah.survey.decompose.decompose`, one core), and times the whole decomposition
and :func:`chitah.survey.decompose.colour_residual` alone on the same stamps (CPU time,
best of ``repeat``).  Prints ms per object of each and the residual's share.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
from synth import SCALE, make_system

from chitah.method.matching import match_psfs
from chitah.survey import decompose as dec


def stamps(n, seed):
    """``n`` stamps: a third galaxies alone, a third Case 1 quads (faint images), a third
    Case 2 quads (bright images)."""
    rng = np.random.default_rng(seed)
    out = []
    for i in range(n):
        kind = i % 3
        s = int(rng.integers(1 << 30))
        if kind == 0:
            out.append(make_system("none", positions=([], []), lens_z=rng.uniform(18, 21),
                                   psf="moffat", seed=s))
        else:
            out.append(make_system("quad", theta_e=rng.uniform(0.8, 2.0),
                                   qso_z=rng.uniform(21.5, 23) if kind == 1 else 19.5,
                                   lens_z=rng.uniform(18, 20.5), psf="moffat", seed=s))
    g = np.array([s.g for s in out])
    z = np.array([s.z for s in out])
    vg = np.array([s.var_g for s in out])
    vz = np.array([s.var_z for s in out])
    return g, z, vg, vz, out[0].psf_g, out[0].psf_z


def best(f, repeat):
    times = []
    for _ in range(repeat):
        t0 = time.process_time()
        f()
        times.append(time.process_time() - t0)
    return min(times)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=256)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    g, z, vg, vz, pg, pz = stamps(args.n, args.seed)
    match = match_psfs(pg, pz)
    kw = {"radius": 3.0 / SCALE, "centre_radius": 1.0 / SCALE, "galaxy_radius": 2.0 / SCALE,
          "aperture": 1.0 / SCALE}
    whole = best(lambda: dec.decompose(g, z, vg, vz, pg, pz, match, **kw), args.repeat)
    # the residual's own inputs, as decompose makes them
    captured = {}
    real = dec.colour_residual

    def capture(*a):
        captured["args"] = a
        return real(*a)

    dec.colour_residual = capture
    d = dec.decompose(g, z, vg, vz, pg, pz, match, **kw)
    dec.colour_residual = real
    alone = best(lambda: real(*captured["args"]), args.repeat)
    n = args.n
    print(f"{n} stamps, one core, CPU time (best of {args.repeat})")
    print(f"  decompose (whole)     {whole / n * 1e3:6.2f} ms per object")
    print(f"  colour_residual alone {alone / n * 1e3:6.2f} ms per object "
          f"({alone / whole:.0%} of the decomposition)")
    print(f"  two-coloured: {int(d['two_colour'].sum())} of {n} "
          f"({int(np.sum(d['two_colour'][0::3]))} of the {len(d['two_colour'][0::3])} "
          "galaxies alone)")


if __name__ == "__main__":
    main()
