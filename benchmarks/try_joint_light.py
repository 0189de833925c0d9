"""The joint Sersic + point-source test of docs/survey.md ("Tried and dropped"), kept to rerun.

Usage::

    python benchmarks/bench_survey.py --seed 202 --keep DIR
    python benchmarks/try_joint_light.py DIR

For every candidate of the kept run: one PSF-convolved Sersic (centre, q, PA, n shared by
g and z; r_eff and amplitude per band) plus a PSF at each fitted image, on the native
cutouts with their own PSFs; then the chi^2 of dropping each image (refitted).  Prints one
line per candidate with what it is in the truth table.
"""

import glob
import sys
import time

import numpy as np
from scipy.optimize import least_squares
from scipy.signal import fftconvolve
from scipy.special import gamma, gammaincinv

OS = 3
_G = {}


def _grid(ny, nx):
    if (ny, nx) not in _G:
        yy, xx = np.mgrid[0 : ny * OS, 0 : nx * OS]
        _G[ny, nx] = ((xx + 0.5) / OS - 0.5, (yy + 0.5) / OS - 0.5)
    return _G[ny, nx]


def sersic_img(shape, x0, y0, r_eff, n, q, pa):
    ny, nx = shape
    o = OS
    xx, yy = _grid(ny, nx)
    xs = xx - x0
    ys = yy - y0
    c, s = np.cos(pa), np.sin(pa)
    xp = xs * c + ys * s
    yp = -xs * s + ys * c
    r = np.sqrt(xp**2 + (yp / q) ** 2)
    b = gammaincinv(2 * n, 0.5)
    prof = np.exp(-b * ((np.maximum(r, 0.01 * r_eff) / r_eff) ** (1 / n) - 1))
    img = prof.reshape(ny, o, nx, o).mean(axis=(1, 3))
    total = 2 * np.pi * q * r_eff**2 * n * np.exp(b) * b ** (-2 * n) * gamma(2 * n)
    return img / total


def point_img(shape, x, y, psf):
    # PSF shifted by Fourier shift to (x, y)
    ny, nx = shape
    out = np.zeros(shape)
    ph, pw = psf.shape
    ix, iy = int(np.round(x)), int(np.round(y))
    dx, dy = x - ix, y - iy
    k = np.fft.rfft2(psf)
    fy = np.fft.fftfreq(ph)[:, None]
    fx = np.fft.rfftfreq(pw)[None, :]
    sh = np.fft.irfft2(k * np.exp(-2j * np.pi * (fx * dx + fy * dy)), s=psf.shape)
    cy, cx = ph // 2, pw // 2
    for j in range(ph):
        yj = iy - cy + j
        if 0 <= yj < ny:
            x_lo = ix - cx
            a, bnd = max(0, x_lo), min(nx, x_lo + pw)
            if a < bnd:
                out[yj, a:bnd] += sh[j, a - x_lo : bnd - x_lo]
    return out


class Joint:
    def __init__(self, g, z, vg, vz, psf_g, psf_z, xs, ys, x0, y0, radius):
        self.data = [g, z]
        self.psf = [psf_g, psf_z]
        yy, xx = np.indices(g.shape)
        inside = np.hypot(xx - x0, yy - y0) < radius
        self.w = []
        for im, v in ((g, vg), (z, vz)):
            w = np.where(
                np.isfinite(im) & np.isfinite(v) & (v > 0) & inside, 1 / np.where(v > 0, v, 1), 0.0
            )
            self.w.append(w)
        self.pts = [[point_img(g.shape, x, y, p) for x, y in zip(xs, ys, strict=True)]
                    for p in self.psf]
        self.x0, self.y0 = x0, y0

    def model(self, p, use):
        x0, y0, q, pa, n, lr_g, lr_z = p
        res, out = [], []
        for b in range(2):
            gal = fftconvolve(
                sersic_img(self.data[b].shape, x0, y0, np.exp(lr_g if b == 0 else lr_z), n, q, pa),
                self.psf[b],
                mode="same",
            )
            basis = [gal, np.ones_like(gal)] + [self.pts[b][k] for k in use]
            B = np.array(basis).reshape(len(basis), -1)
            w = self.w[b].ravel()
            d = np.where(w > 0, self.data[b].ravel(), 0.0)
            sw = np.sqrt(w)
            amp, *_ = np.linalg.lstsq((B * sw).T, d * sw, rcond=None)
            r = (d - amp @ B) * sw
            res.append(r)
            out.append(amp)
        return np.concatenate(res), out

    def fit(self, use, p0):
        lo = [self.x0 - 3, self.y0 - 3, 0.2, -10, 0.5, np.log(0.3), np.log(0.3)]
        hi = [self.x0 + 3, self.y0 + 3, 1.0, 10, 8.0, np.log(40), np.log(40)]
        p0 = np.clip(p0, np.array(lo) + 1e-6, np.array(hi) - 1e-6)
        sol = least_squares(
            lambda p: self.model(p, use)[0],
            p0,
            bounds=(lo, hi),
            x_scale=[0.3, 0.3, 0.1, 0.3, 0.5, 0.2, 0.2],
            max_nfev=60,
        )
        r, amp = self.model(sol.x, use)
        return float(r @ r), sol.x, amp


def dchi2_per_image(g, z, vg, vz, psf_g, psf_z, xs, ys, x0, y0, radius):
    J = Joint(g, z, vg, vz, psf_g, psf_z, xs, ys, x0, y0, radius)
    best = None
    for n0 in (1.5, 4.0):
        c, p, amp = J.fit(list(range(len(xs))), [x0, y0, 0.8, 0.3, n0, np.log(4), np.log(4)])
        if best is None or c < best[0]:
            best = (c, p, amp)
    c_all, p_all, amp_all = best
    out = []
    for k in range(len(xs)):
        use = [i for i in range(len(xs)) if i != k]
        bk = None
        for p0 in (p_all,):
            c, p, amp = J.fit(use, p0)
            if bk is None or c < bk:
                bk = c
        out.append(bk - c_all)
    return np.array(out), c_all, p_all, amp_all


def main(base):
    """Print the test for every candidate of the kept run in ``base``."""
    from astropy.coordinates import SkyCoord
    from astropy.table import Table

    from chitah.io.catalog import read_catalog
    from chitah.io.stack import CutoutStack
    from chitah.survey.funnel import catalogue_positions

    truth = Table.read(glob.glob(base + "/release*/truth.ecsv")[0])
    ts = SkyCoord(truth["ra"], truth["dec"], unit="deg")
    for tile in sorted(glob.glob(base + "/run_new/results/bench/classify/*.h5")):
        name = tile.split("/")[-1][:-3]
        cat = read_catalog(tile)
        st = CutoutStack(base + f"/run_new/results/bench/cutouts/{name}.h5")
        ids = list(st.ids)
        for row in cat:
            if not row["is_lens"]:
                continue
            i = ids.index(row["id"])
            d = st.chunk(i, i + 1)
            sc = catalogue_positions(cat[[list(cat["id"]).index(row["id"])]])
            j, dd, _ = sc.match_to_catalog_sky(ts)
            lab = truth["type"][j[0]] if dd.arcsec[0] < 1.5 else "FIELD"
            if lab == "dud":
                lab = "dud_" + truth["dud_kind"][j[0]]
            k = 4 if row["kind"] == "quad" else 2
            s = st.pixel_scale
            c = (d["g"].shape[-1] - 1) / 2
            xs = c + row["img_x"][:k] / s
            ys = c + row["img_y"][:k] / s
            x0 = c + row["light_x"] / s
            y0 = c + row["light_y"] / s
            fw = row["fwhm_red"]
            radius = np.max(np.hypot(xs - x0, ys - y0)) + 2 * fw
            t0 = time.time()
            dc, _c2, p, _amp = dchi2_per_image(
                d["g"][0],
                d["z"][0],
                d["var_g"][0],
                d["var_z"][0],
                d["psf_g"],
                d["psf_z"],
                xs,
                ys,
                x0,
                y0,
                radius,
            )
            r = np.hypot(xs - x0, ys - y0) * s / row["theta_e"]
            print(
                f"{row['id']:14s} {row['kind']:6s} {lab:14s} dchi2 "
                f"{np.array2string(dc, precision=1, max_line_width=200)} "
                f"r/te {np.round(r, 2)} snr {np.round(row['img_snr'][:k], 1)} n {p[4]:.1f} "
                f"{time.time() - t0:.1f}s",
                flush=True,
            )


if __name__ == "__main__":
    main(sys.argv[1])
