"""The per-tile steps of the survey workflow (what ``workflow/scripts`` call): a demo
release, detection, the PSF, preselection and cutouts.

Each function reads its inputs, calls the library, and writes its outputs atomically
(:mod:`chitah.io.files`), so that an interrupted step never leaves a file that looks
complete.
"""

from __future__ import annotations

import os
from contextlib import ExitStack
from pathlib import Path

import numpy as np
from astropy.io import fits
from astropy.table import Table

from .. import __version__
from ..columns import GATE_COLUMNS
from ..io.files import read_catalogue, write_image, write_json, write_table
from ..io.tiles import open_tile, read_image
from .failure import FAILED, BadInputError, guarded

# Each step imports the library modules it needs itself: a workflow job runs one step in
# a fresh interpreter, and photutils and reproject (dask) cost ~1.5 s of
# start-up together, paid by every job of every tile (benchmarks/bench_workflow.py).

__all__ = ["cutout_step", "detect_step", "make_demo_release", "preselect_step", "psf_step"]


def make_demo_release(out_dir, options, jobs=1):
    """Simulate the demo release: tiles ``{tile}_{g,z}.fits`` (``VARIANCE`` and ``MASK``
    extensions) and ``truth.ecsv`` in ``out_dir`` (``jobs`` processes render the field
    galaxies: the same files for any number)."""
    from ..bounds import from_mapping
    from ..sim.demo import DemoConfig, simulate_release
    from ..sim.simulate import truth_table

    cfg = from_mapping(DemoConfig, dict(options), "demo options")
    out = Path(out_dir)
    truths = []
    for t in simulate_release(cfg, jobs=jobs):
        hdr = t["wcs"].to_header()
        for b in "gz":
            h = hdr.copy()
            h["BAND"] = b
            h["MAGZERO"] = 30.0
            h["SATURATE"] = (cfg.saturation, "counts: saturated pixels are flagged in MASK")
            h["PSF_FWHM"] = (t["fwhm"][b], "true PSF FWHM at the tile centre (arcsec)")
            write_image(out / f"{t['name']}_{b}.fits", t["images"][b], h,
                        {"VARIANCE": t["variances"][b], "MASK": t["mask"][b]})
        truths.extend(t["truth"])
    table = truth_table(truths) if truths else Table()
    table.meta["demo"] = options
    write_table(table, out / "truth.ecsv")


def _zeropoints(tiles, config_zp):
    zp = {}
    for b, t in tiles.items():
        zp[b] = float(config_zp.get(b, t.header.get("MAGZERO", t.header.get("ZP", 30.0))))
    return zp


def _failed_table(out, tile, failure):
    """An empty table whose meta record the tile's failure (:mod:`chitah.steps.failure`)."""
    t = Table()
    t.meta.update({"tile": tile, "status": FAILED, **failure})
    write_table(t, out)


def detect_step(release_dir, tile, blue, red, out, *, zeropoint=None, record_failure=False,
                **options):
    """Detect on the red band, measure both bands; write an ECSV table.

    With ``record_failure`` a bad tile (:data:`chitah.steps.failure.BAD_INPUT`) writes an
    empty table with ``status = "failed"`` and the reason in its meta, and returns 0.
    """
    return guarded(lambda: _detect(release_dir, tile, blue, red, out, zeropoint=zeropoint,
                                   **options),
                   lambda f: _failed_table(out, tile, f) or 0, tile=tile, step="detect",
                   record=record_failure)


def _detect(release_dir, tile, blue, red, out, *, zeropoint=None, **options):
    from ..survey.detect import detect_tile

    with ExitStack() as st:
        tr = st.enter_context(open_tile(release_dir, tile, red))
        tb = st.enter_context(open_tile(release_dir, tile, blue))
        table = detect_tile(tr, forced={blue: tb}, zeropoint=_zeropoints(
            {red: tr, blue: tb}, zeropoint or {}), **options)
        zp = _zeropoints({red: tr, blue: tb}, zeropoint or {})
        table.meta.update({"tile": tile, "detection_band": red, "pixel_scale": tr.pixel_scale,
                           "shape": list(tr.shape), "zeropoint": zp})
    write_table(table, out)
    return len(table)


def preselect_step(release_dir, tile, blue, red, detections, psf_blue, psf_red, cuts, out,
                   catalogue=None, *, record_failure=False):
    """Potential lens galaxies of a tile (:mod:`chitah.survey.preselect`): every detection
    (or catalogue row) with its galaxy measurements, the first cut it failed (``cut``)
    and ``selected``; ``ra, dec`` are the galaxy's centre (the detection's in
    ``ra_det, dec_det``).  The cuts and the counts after each are in the table meta.

    With ``record_failure`` a bad tile, or one whose detections or PSFs record a failure,
    writes an empty table with ``status = "failed"`` (:mod:`chitah.steps.failure`)."""
    from ..survey.preselect import check_cuts

    cuts = check_cuts(cuts)  # a bad cut is the config's error, not the tile's: raised

    def failed(f):
        _failed_table(out, tile, f)
        return {"status": FAILED, **f}

    return guarded(lambda: _preselect(release_dir, tile, blue, red, detections, psf_blue,
                                      psf_red, cuts, out, catalogue),
                   failed, tile=tile, step="preselect",
                   upstream=[detections, psf_blue, psf_red], record=record_failure)


def _preselect(release_dir, tile, blue, red, detections, psf_blue, psf_red, cuts, out,
               catalogue):
    from ..survey.preselect import apply_cuts, colour_in_range

    det = Table.read(detections)
    table = read_catalogue(catalogue) if catalogue else det
    zp = det.meta.get("zeropoint", {})
    n = len(table)
    mag = np.asarray(table["mag"], dtype=float)
    with np.errstate(invalid="ignore"):
        measure = np.flatnonzero((mag >= cuts["mag_min"]) & (mag <= cuts["mag_max"]))
    cols = {k: np.full(n, np.nan) for k in ("colour_gal", "colour_point", "spread",
                                            "spread_err", "snr_red", "snr_colour")}
    cols["composite"] = np.zeros(n, bool)
    cols["two_colour"] = np.zeros(n, bool)
    cols["red_point"] = np.zeros(n, bool)
    masked = np.zeros(n, bool)
    ra, dec = np.asarray(table["ra"], float).copy(), np.asarray(table["dec"], float).copy()
    gx, gy = np.full(n, np.nan), np.full(n, np.nan)
    with ExitStack() as st:
        tb = st.enter_context(open_tile(release_dir, tile, blue))
        tr = st.enter_context(open_tile(release_dir, tile, red))
        if len(measure):
            m = _measure_galaxies(tb, tr, ra[measure], dec[measure], psf_blue, psf_red,
                                  zp.get(blue, 30.0) - zp.get(red, 30.0))
            for k in cols:
                cols[k][measure] = m[k]
            masked[measure] = m["masked"]
            ra[measure], dec[measure] = m["ra"], m["dec"]
            gx[measure], gy[measure] = m["x"], m["y"]
        fwhm_pix = max(m["fwhm"], 1.0) if len(measure) else 1.0
    keep, failed, counts = apply_cuts(mag, masked, cols["colour_gal"], cols["spread"], gx, gy,
                                      cuts, duplicate_radius=fwhm_pix,
                                      two_colour=cols["two_colour"])
    table = table.copy()
    table["number"] = np.arange(n)
    table["ra_det"], table["dec_det"] = table["ra"], table["dec"]
    table["ra"], table["dec"] = ra, dec
    for k, v in cols.items():
        table[k] = v
    table["colour_in_range"] = colour_in_range(cols["colour_gal"], cuts)
    table["cut"] = failed
    table["selected"] = keep
    record = {"cuts": cuts, "counts": counts}
    table.meta.update({"preselection": record, "tile": tile, "source": os.path.basename(
        catalogue or detections)})
    write_table(table, out)
    return record


def _measure_galaxies(tb, tr, ra, dec, psf_blue, psf_red, zp_diff, chunk=256):
    """:func:`chitah.survey.decompose.decompose` of objects at (ra, dec): galaxy centre (sky and
    red-tile pixels), colour (AB), extendedness."""
    from ..method.matching import match_psfs
    from ..survey.cutouts import make_cutouts, resample_psf
    from ..survey.decompose import decompose

    scale = tr.pixel_scale
    half = int(np.ceil(3.8 / scale))
    pb, pr = read_image(psf_blue)[0], read_image(psf_red)[0]
    pb, pr = pb / pb.sum(), pr / pr.sum()
    out = {k: [] for k in ("x", "y", "ra", "dec", "colour_gal", "colour_point", "spread",
                           "spread_err", "snr_red", "snr_colour", "composite", "two_colour",
                           "red_point",
                           "masked")}
    match = None
    for s in range(0, len(ra), chunk):
        c = make_cutouts(tb, tr, ra[s:s + chunk], dec[s:s + chunk], 2 * half + 1)
        if match is None:
            if not c["same_grid"]:
                pb = resample_psf(pb, tb.pixel_scale, scale)
            match = match_psfs(pb, pr)
        d = decompose(c["blue"], c["red"], c["var_blue"], c["var_red"], pb, pr, match,
                      radius=3.0 / scale, centre_radius=1.0 / scale,
                      galaxy_radius=2.0 / scale, aperture=1.0 / scale)
        x = c["x"] + d["x"] - half
        y = c["y"] + d["y"] - half
        r, dd = tr.wcs.wcs_pix2world(x, y, 0)
        with np.errstate(divide="ignore", invalid="ignore"):
            out["colour_gal"].append(-2.5 * np.log10(d["ratio_gal"]) + zp_diff)
            out["colour_point"].append(-2.5 * np.log10(d["ratio_point"]) + zp_diff)
        for k, v in (("x", x), ("y", y), ("ra", r), ("dec", dd), ("spread", d["spread"]),
                     ("spread_err", d["spread_err"]), ("snr_red", d["snr_red"]),
                     ("snr_colour", d["snr_colour"]),
                     ("composite", d["composite"]), ("two_colour", d["two_colour"]),
                     ("red_point", d["red_point"]),
                     ("masked", d["masked"])):
            out[k].append(np.asarray(v))
    res = {k: np.concatenate(v) for k, v in out.items()}
    res["fwhm"] = max(match.fwhm)
    return res


def psf_step(release_dir, tile, band, detections, out_fits, out_json, *, size=31, min_stars=5,
             fallback_fwhm=None, method="stack", user_psf=None, record_failure=False):
    """The PSF of one tile and band: field stars, or a user's stamp or PSFEx model.

    With ``record_failure`` a bad tile (unreadable, too few PSF stars without
    ``fallback_fwhm``), or one whose detections record a failure, writes a 1 x 1 PSF whose
    header and JSON hold ``status = "failed"`` and the reason (:mod:`chitah.steps.failure`).
    """
    def failed(f):
        info = {"tile": tile, "band": band, "status": FAILED, **f}
        hdr = fits.Header()
        hdr["CHSTATUS"], hdr["CHSTEP"] = FAILED, f["step"]
        hdr["CHREASON"] = f["reason"].encode("ascii", "replace").decode()
        write_image(out_fits, np.ones((1, 1)), hdr)
        write_json(info, out_json)
        return info

    return guarded(lambda: _psf(release_dir, tile, band, detections, out_fits, out_json,
                                size=size, min_stars=min_stars, fallback_fwhm=fallback_fwhm,
                                method=method, user_psf=user_psf),
                   failed, tile=tile, step=f"psf ({band})",
                   upstream=[] if user_psf or detections is None else [detections],
                   record=record_failure)


def _psf(release_dir, tile, band, detections, out_fits, out_json, *, size, min_stars,
         fallback_fwhm, method, user_psf):
    from ..method.psf import check_psf, normalize_psf
    from ..survey.starpsf import build_psf, psfex_stamp

    with open_tile(release_dir, tile, band) as t:
        if user_psf:
            try:
                if _is_psfex(user_psf):
                    ny, nx = t.shape
                    psf = psfex_stamp(user_psf, nx / 2, ny / 2)
                    info = {"method": "psfex", "file": os.path.basename(user_psf)}
                else:
                    psf = normalize_psf(read_image(user_psf)[0])
                    info = {"method": "file", "file": os.path.basename(user_psf)}
                check_psf(psf, f"{user_psf}")
            except (OSError, ValueError) as exc:  # the user's file, not our code
                raise BadInputError(f"{user_psf}: unusable PSF file for tile {tile!r} band "
                                    f"{band!r} ({exc})") from exc
            from ..method.psf import psf_fwhm

            info.update({"n_stars": 0, "fwhm_pix": psf_fwhm(psf)})
            info["fwhm_arcsec"] = info["fwhm_pix"] * t.pixel_scale
        else:
            det = Table.read(detections)
            if band != det.meta.get("detection_band"):
                # positions from the detection band through the WCS, measurements of it
                x, y = t.wcs.wcs_world2pix(det["ra"], det["dec"], 0)
                det["x"], det["y"] = x, y
            psf, info = build_psf(t, det, size=size, min_stars=min_stars, method=method,
                                  fallback=fallback_fwhm)
        info.update({"tile": tile, "band": band, "pixel_scale": t.pixel_scale})
    write_image(out_fits, psf)
    write_json(info, out_json)
    return info


def _is_psfex(path):
    """Whether ``path`` is a PSFEx model: a binary table with a ``PSF_MASK`` column, in any
    case (PSFEx writes ``PSF_MASK``; the Legacy Surveys' merged files ``psf_mask``)."""
    with fits.open(path) as h:
        return any(isinstance(x, fits.BinTableHDU)
                   and "PSF_MASK" in (n.upper() for n in x.columns.names) for x in h)


def cutout_step(release_dir, tile, blue, red, preselected, psf_blue, psf_red, size, out, *,
                record_failure=False):
    """The cutout stack (Contract 1) of a tile's preselected objects.

    With ``record_failure`` a bad tile, or one whose preselection or PSFs record a failure,
    writes an empty stack whose root attributes hold ``status = "failed"``, ``step`` and
    ``reason`` (:mod:`chitah.steps.failure`), and returns 0."""
    def failed(f):
        from ..io.stack import write_stack

        objects = np.zeros(0, dtype=[("id", "U48"), ("tile", "U32")])
        side = size or 1  # (None: the tile's, unknown here)
        empty = np.zeros((0, side, side), np.float32)
        write_stack(out, objects, {blue: empty, red: empty},
                    {blue: np.ones((1, 1)), red: np.ones((1, 1))}, 1.0, blue, red,
                    attrs={"tile": tile, "chitah_version": __version__, "status": FAILED,
                           "step": f["step"], "reason": f["reason"]})
        return 0

    return guarded(lambda: _cutouts(release_dir, tile, blue, red, preselected, psf_blue,
                                    psf_red, size, out),
                   failed, tile=tile, step="cutouts",
                   upstream=[preselected, psf_blue, psf_red], record=record_failure)


def _cutouts(release_dir, tile, blue, red, preselected, psf_blue, psf_red, size, out):
    from ..io.stack import write_stack
    from ..survey.cutouts import make_cutouts, resample_psf

    sel = Table.read(preselected)
    if "selected" in sel.colnames:
        sel = sel[np.asarray(sel["selected"], dtype=bool)]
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
        number = sel["number"] if "number" in sel.colnames else np.arange(n)
        ids = [f"{tile}-{int(i):05d}" for i in number]
        width = max([len(tile)] + [len(i) for i in ids])  # text at full length
        objects = np.zeros(n, dtype=[("id", f"U{width}"), ("tile", f"U{max(1, len(tile))}"),
                                     ("ra", "f8"), ("dec", "f8"),
                                     ("x", "f8"), ("y", "f8"), ("mag", "f8"), ("edge", "?"),
                                     ("edge_dist", "f8"), ("colour_gal", "f8"),
                                     ("composite", "?"), ("two_colour", "?"),
                                     ("red_point", "?"), ("colour_in_range", "?"),
                                     ("cd1_1", "f8"), ("cd1_2", "f8"),
                                     ("cd2_1", "f8"), ("cd2_2", "f8")])
        objects["id"] = ids
        objects["tile"] = tile
        objects["ra"], objects["dec"] = sel["ra"], sel["dec"]
        objects["x"], objects["y"] = c["x"], c["y"]
        objects["mag"] = sel["mag"]
        objects["edge"] = c["edge"]
        ny, nx = tr.shape
        objects["edge_dist"] = np.minimum.reduce([c["x"], c["y"], nx - 1 - c["x"],
                                                  ny - 1 - c["y"]])
        for k in ("colour_gal", "composite", *GATE_COLUMNS):
            if k in sel.colnames:
                objects[k] = sel[k]
            elif k in GATE_COLUMNS:  # no decomposition: no gate
                objects[k] = True
        cd = tr.wcs.pixel_scale_matrix
        objects["cd1_1"], objects["cd1_2"] = cd[0, 0], cd[0, 1]
        objects["cd2_1"], objects["cd2_2"] = cd[1, 0], cd[1, 1]
        variances = None if c["var_blue"] is None else {blue: c["var_blue"], red: c["var_red"]}
        write_stack(out, objects, {blue: c["blue"], red: c["red"]},
                    {blue: pb / pb.sum(), red: pr / pr.sum()}, c["pixel_scale"], blue, red,
                    variances=variances, attrs={"tile": tile, "chitah_version": __version__,
                                                "same_grid": bool(c["same_grid"])})
    return n
