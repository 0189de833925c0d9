"""File-level steps of the survey workflow (what ``workflow/scripts`` call).

Each function reads its inputs, calls the library, and writes its outputs atomically
(to ``*.tmp``, then renamed), so that an interrupted step never leaves a file that looks
complete.
"""

from __future__ import annotations

import hashlib
import json
import os
from contextlib import ExitStack
from pathlib import Path

import numpy as np
from astropy.io import fits
from astropy.table import Table

from .. import __version__
from .tiles import open_tile, read_image

# Each step imports the library modules it needs itself: a workflow job runs one step in
# a fresh interpreter, and photutils, reproject (dask) and scipy.signal cost ~1.5 s of
# start-up together, paid by every job of every tile (benchmarks/bench_workflow.py).

__all__ = [
    "cutout_step",
    "detect_step",
    "make_demo_release",
    "match_step",
    "preselect_step",
    "psf_step",
    "sha256",
    "write_table",
]


def _tmp(path):
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    return path.with_name(path.name + ".tmp")


def write_table(table, path):
    """Write an astropy Table as ECSV (or FITS by extension) atomically."""
    tmp = _tmp(path)
    fmt = "fits" if str(path).endswith(".fits") else "ascii.ecsv"
    table.write(tmp, format=fmt, overwrite=True)
    os.replace(tmp, path)


def write_json(obj, path):
    tmp = _tmp(path)
    with open(tmp, "w") as fh:
        json.dump(obj, fh, indent=1, default=float)
    os.replace(tmp, path)


def write_image(path, data, header=None, extra=None):
    """A FITS image (primary HDU) with optional extensions ``{name: array}``, atomically."""
    tmp = _tmp(path)
    hdus = [fits.PrimaryHDU(np.asarray(data, dtype=np.float32), header=header)]
    for name, arr in (extra or {}).items():
        hdus.append(fits.ImageHDU(np.asarray(arr, dtype=np.float32), header=header, name=name))
    fits.HDUList(hdus).writeto(tmp, overwrite=True)
    os.replace(tmp, path)


def sha256(path, chunk=1 << 20):
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        while b := fh.read(chunk):
            h.update(b)
    return h.hexdigest()


def make_demo_release(out_dir, options):
    """Simulate the demo release: tiles ``{tile}_{g,z}.fits`` (VARIANCE extension) and
    ``truth.ecsv`` in ``out_dir``."""
    from ..demo import DemoConfig, simulate_tile, tile_names
    from ..simulate import truth_table

    cfg = DemoConfig(**options)
    out = Path(out_dir)
    truths = []
    for i, name in enumerate(tile_names(cfg)):
        t = simulate_tile(cfg, i)
        hdr = t["wcs"].to_header()
        for b in "gz":
            h = hdr.copy()
            h["BAND"] = b
            h["MAGZERO"] = 30.0
            h["PSF_FWHM"] = (t["fwhm"][b], "true PSF FWHM (arcsec)")
            write_image(out / f"{name}_{b}.fits", t["images"][b], h,
                        {"VARIANCE": t["variances"][b]})
        truths.extend(t["truth"])
    table = truth_table(truths) if truths else Table()
    table.meta["demo"] = options
    write_table(table, out / "truth.ecsv")


def _zeropoints(tiles, config_zp):
    zp = {}
    for b, t in tiles.items():
        zp[b] = float(config_zp.get(b, t.header.get("MAGZERO", t.header.get("ZP", 30.0))))
    return zp


def detect_step(release_dir, tile, blue, red, out, *, zeropoint=None, **options):
    """Detect on the red band, measure both bands; write an ECSV table."""
    from ..detect import detect_tile

    with ExitStack() as st:
        tr = st.enter_context(open_tile(release_dir, tile, red))
        tb = st.enter_context(open_tile(release_dir, tile, blue))
        table = detect_tile(tr, forced={blue: tb}, zeropoint=_zeropoints(
            {red: tr, blue: tb}, zeropoint or {}), **options)
        table.meta.update({"tile": tile, "detection_band": red, "pixel_scale": tr.pixel_scale,
                           "shape": list(tr.shape)})
    write_table(table, out)
    return len(table)


def preselect_step(detections, blue, red, cuts, out, catalogue=None):
    """Preselected potential lens galaxies (ECSV) with the cuts and counts in its meta."""
    from ..preselect import preselect

    table = Table.read(catalogue if catalogue else detections)
    keep, record = preselect(table, blue, red, cuts)
    sel = table[keep]
    sel["preselect_id"] = np.arange(len(sel))
    sel.meta.update({"preselection": record, "source": os.path.basename(
        catalogue or detections)})
    write_table(sel, out)
    return record


def psf_step(release_dir, tile, band, detections, out_fits, out_json, *, size=31, min_stars=5,
             fallback_fwhm=None, user_psf=None):
    """The PSF of one tile and band: field stars, or a user's stamp or PSFEx model."""
    from ..psf import check_psf, normalize_psf
    from ..starpsf import build_psf, psfex_stamp

    with open_tile(release_dir, tile, band) as t:
        if user_psf:
            if _is_psfex(user_psf):
                ny, nx = t.shape
                psf = psfex_stamp(user_psf, nx / 2, ny / 2)
                info = {"method": "psfex", "file": os.path.basename(user_psf)}
            else:
                psf = normalize_psf(read_image(user_psf)[0])
                info = {"method": "file", "file": os.path.basename(user_psf)}
            check_psf(psf, f"{user_psf}")
            from ..psf import psf_fwhm

            info.update({"n_stars": 0, "fwhm_pix": psf_fwhm(psf)})
            info["fwhm_arcsec"] = info["fwhm_pix"] * t.pixel_scale
        else:
            det = Table.read(detections)
            if band != det.meta.get("detection_band"):
                # positions from the detection band through the WCS, measurements of it
                x, y = t.wcs.wcs_world2pix(det["ra"], det["dec"], 0)
                det["x"], det["y"] = x, y
            psf, info = build_psf(t, det, size=size, min_stars=min_stars,
                                  fallback=fallback_fwhm)
        info.update({"tile": tile, "band": band, "pixel_scale": t.pixel_scale})
    write_image(out_fits, psf)
    write_json(info, out_json)
    return info


def _is_psfex(path):
    with fits.open(path) as h:
        return any(isinstance(x, fits.BinTableHDU) and "PSF_MASK" in x.columns.names for x in h)


def match_step(psf_blue, psf_red, out_fits, out_json):
    """The PSF-matching kernel of a tile (Section 2.1 a) and which band it widens."""
    from ..matching import match_psfs

    pb = read_image(psf_blue)[0]
    pr = read_image(psf_red)[0]
    m = match_psfs(pb / pb.sum(), pr / pr.sum())
    kernel = m.kernel if m.kernel is not None else np.pad([[1.0]], pb.shape[0] // 2)
    write_image(out_fits, kernel)
    info = {"fwhm_blue_pix": m.fwhm[0], "fwhm_red_pix": m.fwhm[1],
            "convolved": ["blue", "red", "none"][m.narrow if m.narrow >= 0 else 2]}
    write_json(info, out_json)
    return info


def cutout_step(release_dir, tile, blue, red, preselected, psf_blue, psf_red, size, out):
    """The cutout stack (Contract 1) of a tile's preselected objects."""
    from ..cutouts import make_cutouts, resample_psf
    from .stack import write_stack

    sel = Table.read(preselected)
    with ExitStack() as st:
        tb = st.enter_context(open_tile(release_dir, tile, blue))
        tr = st.enter_context(open_tile(release_dir, tile, red))
        c = make_cutouts(tb, tr, np.asarray(sel["ra"], float), np.asarray(sel["dec"], float),
                         size)
        pb = read_image(psf_blue)[0]
        pr = read_image(psf_red)[0]
        if not c["same_grid"]:
            pb = resample_psf(pb / pb.sum(), tb.pixel_scale, tr.pixel_scale)
        n = len(sel)
        objects = np.zeros(n, dtype=[("id", "U48"), ("tile", "U32"), ("ra", "f8"), ("dec", "f8"),
                                     ("x", "f8"), ("y", "f8"), ("mag", "f8"), ("edge", "?"),
                                     ("cd1_1", "f8"), ("cd1_2", "f8"), ("cd2_1", "f8"),
                                     ("cd2_2", "f8")])
        objects["id"] = [f"{tile}-{i:05d}" for i in range(n)]
        objects["tile"] = tile
        objects["ra"], objects["dec"] = sel["ra"], sel["dec"]
        objects["x"], objects["y"] = c["x"], c["y"]
        objects["mag"] = sel["mag"]
        objects["edge"] = c["edge"]
        cd = tr.wcs.pixel_scale_matrix
        objects["cd1_1"], objects["cd1_2"] = cd[0, 0], cd[0, 1]
        objects["cd2_1"], objects["cd2_2"] = cd[1, 0], cd[1, 1]
        variances = None if c["var_blue"] is None else {blue: c["var_blue"], red: c["var_red"]}
        write_stack(out, objects, {blue: c["blue"], red: c["red"]},
                    {blue: pb / pb.sum(), red: pr / pr.sum()}, c["pixel_scale"], blue, red,
                    variances=variances, attrs={"tile": tile, "chitah_version": __version__,
                                                "same_grid": bool(c["same_grid"])})
    return n
