"""Speed of the SIE fit: chitah's batched analytic fit vs a lenstronomy + scipy peer.

Both fit the same configurations with the same objective (the paper's Eq. 10), the same
40 starts, the same bounds (the same unbounded reparametrisation) and the same
explore-then-converge strategy; the peer evaluates the lens with lenstronomy's
``EPL_NUMBA`` (gamma = 2, i.e. the SIE, with its exact Hessian) inside
``scipy.optimize.least_squares`` (finite-difference Jacobian), one start at a time.

Usage::

    python benchmarks/bench_lensmodel.py [--n 300] [--n-peer 60] [--seed 1] [--baseline REV]

Prints median wall time per configuration for ``fit_sie`` (one call per configuration),
for ``fit_sie_batch`` (all configurations in one call) and for the peer, the ratios, and
the median chi^2 of each on the configurations both fitted.  With ``--baseline REV`` the
``fit_sie`` of git revision REV (checked out in a temporary worktree, run in a second
process) fits the same configurations, interleaved with this checkout's in blocks of ten
(the machine being shared): its time, its ratio to the peer, and whether this checkout
finds the same minima (chi^2 no higher than the baseline's by more than 1e-6 relative).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np
from scipy.optimize import least_squares

from chitah.lensmodel import fit_sie, fit_sie_batch
from chitah.lensmodel.batch import MODELS
from chitah.lensmodel.fit import FTOL, SourcePlaneProblem, _best_distinct, _prepare, sie_starts

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))
from synth import lens_configurations  # noqa: E402 - the tests' configuration builder

#: The baseline's fit_sie, in its own process: "a b" on stdin fits configurations a..b-1
WORKER = """
import json, sys, time
import numpy as np
from chitah.lensmodel import fit_sie, fit_sie_batch
d = np.load(sys.argv[1])
xs, ys, cs = d["x"], d["y"], d["c"]
fit_sie(xs[0], ys[0], cs[0])
print("ready", flush=True)
for line in sys.stdin:
    if line.strip() == "batch":
        t0 = time.perf_counter()
        chi2 = fit_sie_batch(xs, ys, cs).chi2
        print(json.dumps([time.perf_counter() - t0, chi2.tolist()]), flush=True)
        continue
    a, b = map(int, line.split())
    out = []
    for i in range(a, b):
        t0 = time.perf_counter()
        chi2 = fit_sie(xs[i], ys[i], cs[i]).chi2
        out.append((time.perf_counter() - t0, chi2))
    print(json.dumps(out), flush=True)
"""


class Baseline:
    """``fit_sie`` of another git revision, in a worktree and a process of its own."""

    def __init__(self, rev, confs):
        self.tmp = Path(tempfile.mkdtemp(prefix="chitah-bench-lensmodel-"))
        self.wt = self.tmp / "baseline"
        subprocess.run(["git", "-C", str(ROOT), "worktree", "add", "--detach", str(self.wt),
                        rev], check=True, capture_output=True)
        data = self.tmp / "confs.npz"
        np.savez(data, **{k: np.array([cf[i] for cf in confs]) for i, k in enumerate("xyc")})
        env = {**os.environ, "PYTHONPATH": str(self.wt)}
        self.proc = subprocess.Popen([sys.executable, "-c", WORKER, str(data)], env=env,
                                     stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True,
                                     cwd=self.tmp)
        assert self.proc.stdout.readline().strip() == "ready"

    def fit(self, a, b):
        """Times and chi^2 of fit_sie on configurations a..b-1."""
        self.proc.stdin.write(f"{a} {b}\n")
        self.proc.stdin.flush()
        return json.loads(self.proc.stdout.readline())

    def batch(self):
        """Time and chi^2 of fit_sie_batch on all configurations."""
        self.proc.stdin.write("batch\n")
        self.proc.stdin.flush()
        return json.loads(self.proc.stdout.readline())

    def close(self):
        self.proc.stdin.close()
        self.proc.wait()
        subprocess.run(["git", "-C", str(ROOT), "worktree", "remove", "--force", str(self.wt)],
                       capture_output=True)


class LenstronomyPeer:
    """The paper's chi^2 evaluated with lenstronomy, minimised with scipy, start by start."""

    def __init__(self):
        from lenstronomy.LensModel.lens_model import LensModel

        self.lens = LensModel(["EPL_NUMBA"])

    def residuals(self, p, x, y, c, sigma=0.2, sigma_c=0.2):
        te, e1, e2, cx, cy = p
        e = np.hypot(e1, e2)
        q = (1 - e) / (1 + e)
        kw = [{"theta_E": np.sqrt(q) * te, "gamma": 2.0, "e1": e1, "e2": e2,
               "center_x": cx, "center_y": cy}]
        bx, by = self.lens.ray_shooting(x, y, kw)
        fxx, fxy, _, fyy = self.lens.hessian(x, y, kw)
        det = (1 - fxx) * (1 - fyy) - fxy * fxy
        s = 1.0 / np.sqrt(np.maximum(np.abs(det), 1e-4))
        mx, my = np.sum(s * bx) / s.sum(), np.sum(s * by) / s.sum()
        return np.concatenate([s * (bx - mx) / sigma, s * (by - my) / sigma,
                               [(cx - c[0]) / sigma_c, (cy - c[1]) / sigma_c]])

    def fit(self, x, y, c, n_keep=6, n_explore=8):
        xx, yy, cc, sig, sigc, _ = _prepare(x, y, c, 0.2, 0.2, 4, "peer", "raise")
        starts = sie_starts(xx, yy, cc)[0]
        m = len(starts)
        prob = SourcePlaneProblem(MODELS["sie"],
                                  *(np.repeat(a, m, 0) for a in (xx, yy, cc, sig, sigc)),
                                  "paper", 0.2, 0.3)
        u0 = prob.to_internal(starts)

        def fun(u):
            return self.residuals(prob.to_physical(u[None], rows=[0])[0], x, y, c)

        def run(u, nfev):
            r = least_squares(fun, u, method="trf", max_nfev=nfev, ftol=FTOL, xtol=1e-10)
            return r.x, 2.0 * r.cost

        explored = [run(u, n_explore + 1) for u in u0]
        params = prob.to_physical(np.array([e[0] for e in explored]))
        chi2 = np.array([e[1] for e in explored])
        rows = _best_distinct(params, chi2, 1, m, n_keep)[0]
        return min(run(np.array(explored[i][0]), None)[1] for i in rows)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=300, help="configurations (default 300)")
    ap.add_argument("--n-peer", type=int, default=60,
                    help="of which the peer fits this many (it is slow; default 60)")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--baseline", help="git revision whose fit_sie to time beside this one")
    args = ap.parse_args()
    confs = lens_configurations(args.n // 2, args.n - args.n // 2, args.seed)
    step = max(1, len(confs) // args.n_peer)
    peer_idx = list(range(0, len(confs), step))[: args.n_peer]

    base = Baseline(args.baseline, confs) if args.baseline else None
    fit_sie(*confs[0])  # warm-up
    t_single, chi_single, t_base, chi_base = [], [], [], []
    for a in range(0, len(confs), 10):
        b = min(a + 10, len(confs))
        if base is not None and a % 20 == 0:  # alternate which goes first
            for t, chi2 in base.fit(a, b):
                t_base.append(t)
                chi_base.append(chi2)
        for x, y, c in confs[a:b]:
            t0 = time.perf_counter()
            chi_single.append(fit_sie(x, y, c).chi2)
            t_single.append(time.perf_counter() - t0)
        if base is not None and a % 20 != 0:
            for t, chi2 in base.fit(a, b):
                t_base.append(t)
                chi_base.append(chi2)
    xs, ys, cs = (np.array([cf[k] for cf in confs]) for k in range(3))
    t0 = time.perf_counter()
    batch = fit_sie_batch(xs, ys, cs)
    t_batch = (time.perf_counter() - t0) / len(confs)
    if base is not None:
        t_batch_base = base.batch()[0] / len(confs)
        base.close()

    peer = LenstronomyPeer()
    peer.fit(*confs[0])  # numba compilation
    t_peer, chi_peer = [], []
    for i in peer_idx:
        t0 = time.perf_counter()
        chi_peer.append(peer.fit(*confs[i]))
        t_peer.append(time.perf_counter() - t0)

    ts, tp = np.array(t_single), np.array(t_peer)
    cs_, cp = np.array(chi_single), np.array(chi_peer)
    both = cs_[peer_idx]
    print(f"configurations: {len(confs)} (half noisy mock quads, half random); "
          f"peer on {len(peer_idx)} of them")
    print(f"fit_sie        median {np.median(ts) * 1e3:8.2f} ms/config   "
          f"(mock quads {np.median(ts[: len(ts) // 2]) * 1e3:.2f}, "
          f"random {np.median(ts[len(ts) // 2:]) * 1e3:.2f})")
    print(f"fit_sie_batch  mean   {t_batch * 1e3:8.2f} ms/config   (all {len(confs)} in one call)")
    print(f"lenstronomy    median {np.median(tp) * 1e3:8.2f} ms/config")
    ratios = (f"speed-up vs peer: fit_sie {np.median(tp) / np.median(ts[peer_idx]):.1f}x, "
              f"fit_sie_batch {np.median(tp) / t_batch:.1f}x")
    if base is not None:
        tb, cb = np.array(t_base), np.array(chi_base)
        print(f"fit_sie of {args.baseline} (baseline, interleaved) median "
              f"{np.median(tb) * 1e3:8.2f} ms/config   (mock quads "
              f"{np.median(tb[: len(tb) // 2]) * 1e3:.2f}, random "
              f"{np.median(tb[len(tb) // 2:]) * 1e3:.2f}); this checkout "
              f"{np.median(tb) / np.median(ts):.2f}x faster (median of per-configuration "
              f"ratios {np.median(tb / ts):.2f}x)")
        print(f"fit_sie_batch of {args.baseline} mean {t_batch_base * 1e3:8.2f} ms/config; "
              f"this checkout {t_batch_base / t_batch:.2f}x faster")
        ratios += (f"; baseline fit_sie {np.median(tp) / np.median(tb[peer_idx]):.1f}x, "
                   f"fit_sie_batch {np.median(tp) / t_batch_base:.1f}x")
        rel = (cs_ - cb) / np.maximum(np.abs(cb), 1e-12)
        print(f"chi2 vs baseline: this checkout's no higher (within 1e-6 relative) in "
              f"{np.sum(rel <= 1e-6)} of {rel.size}, max |relative difference| "
              f"{np.max(np.abs(rel)):.1e}")
    print(ratios)
    rel = (both - cp) / np.maximum(cp, 1e-3)
    print(f"median chi2 on the shared configurations: chitah {np.median(both):.4f}, "
          f"peer {np.median(cp):.4f}; chitah lower or equal (within 1e-4 relative) in "
          f"{np.mean(rel <= 1e-4) * 100:.0f}%, lower by > 1% in {np.mean(rel < -0.01) * 100:.0f}%, "
          f"higher by > 1% in {np.mean(rel > 0.01) * 100:.0f}%")
    print(f"batch == single calls: max |chi2 difference| "
          f"{np.max(np.abs(batch.chi2 - cs_)):.2e}")


if __name__ == "__main__":
    main()
