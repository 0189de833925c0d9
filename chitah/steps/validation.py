"""``chitah validate``: the validation runs on the real data, as files.

Writes to ``out_dir``:

* ``cosmos5921.json`` and ``cosmos5921.png`` (the Figure 12 analogue), from real B/z'
  cutouts when given, else from the rendering of
  :func:`chitah.evaluation.validate.render_cosmos5921`;
* ``known_lenses.ecsv`` (lens-model stage on CASTLES) and ``known_lenses_rendered.ecsv``
  (the same systems rendered CFHTLS-like and classified), with ``known_lenses.json``;
* ``h1413.json`` (four point sources on the Pan-STARRS z image of the Cloverleaf);
* ``real_skies.json`` (the HSC and BASS/MzLS non-lens fields through the pipeline).
"""

from __future__ import annotations

import json
import tempfile
from pathlib import Path

import numpy as np
from astropy.table import Table

from ..evaluation.figures import candidate_figure
from ..evaluation.validate import (
    fit_real_quad,
    known_lens_table,
    render_cosmos5921,
    render_known_lens,
)
from ..io.files import write_json, write_table
from ..io.lenses import read_known_lenses
from ..io.tiles import read_image, read_wcs
from ..method.classify import classify_batch, classify_object
from ..method.settings import Settings

__all__ = ["run_validation"]

COSMOS_LITERATURE = {"theta_e_faure2008": 0.70, "theta_e_anguita2009": 0.71,
                     "theta_e_chitah2015": 0.74, "chi2_chitah2015": 0.53, "case": 1,
                     "kind": "quad"}


def _cosmos(data, out, settings, cutouts=None):
    system = read_known_lenses(data / "lensed_quasars" /
                               "anguita2009_cosmos5921_0638.csv")["COSMOS5921+0638"]
    if cutouts:
        view = {"g": read_image(cutouts["blue"])[0], "z": read_image(cutouts["red"])[0],
                "pixel_scale": float(cutouts["pixel_scale"]),
                "psf_g": read_image(cutouts["psf_blue"])[0],
                "psf_z": read_image(cutouts["psf_red"])[0],
                "var_g": None, "var_z": None, "label": "real cutouts"}
        lens = system.main_lens()
        view["x"], view["y"] = system.x - lens[0], system.y - lens[1]
    else:
        view = render_cosmos5921(system)
    row = classify_object(view["g"], view["z"], view["psf_g"], view["psf_z"],
                          view["pixel_scale"], var_g=view["var_g"], var_z=view["var_z"],
                          settings=settings)
    fx, fy = np.asarray(row["img_x"]), np.asarray(row["img_y"])
    d = np.hypot(view["x"][:, None] - fx[None], view["y"][:, None] - fy[None])
    offsets = d.min(axis=1)
    rec = {"input": view["label"], "kind": row["kind"], "case": row["case"], "chi2": row["chi2"],
           "chi2_src": row["chi2_src"], "chi2_c": row["chi2_c"], "theta_e": row["theta_e"],
           "theta_e_circ": row["theta_e_circ"], "is_lens": row["is_lens"],
           "image_offsets_arcsec": dict(zip(system.image_names, offsets.tolist(), strict=True)),
           "light_offset_arcsec": float(np.hypot(row["light_x"], row["light_y"])),
           "literature": COSMOS_LITERATURE}
    hst = known_lens_table({"COSMOS5921+0638": system})[0]
    rec["hst_positions_fit"] = {"chi2": float(hst["chi2"]), "theta_e": float(hst["theta_e"])}
    write_json(rec, out / "cosmos5921.json")
    candidate_figure(out / "cosmos5921.png", view["g"], view["z"], row,
                     pixel_scale=view["pixel_scale"], psf_g=view["psf_g"], psf_z=view["psf_z"],
                     var_g=view["var_g"], var_z=view["var_z"],
                     title=f"COSMOS 5921+0638 ({view['label']})", settings=settings)
    return rec


def _classify_renders(renders, ids, settings):
    """Classify renderings (dicts of g, z, var_g, var_z, one psf_g, psf_z, pixel_scale)."""
    r0 = renders[0]
    return classify_batch(np.array([r["g"] for r in renders]), np.array([r["z"] for r in renders]),
                          r0["psf_g"], r0["psf_z"], r0["pixel_scale"],
                          var_g=np.array([r["var_g"] for r in renders]),
                          var_z=np.array([r["var_z"] for r in renders]), ids=ids,
                          settings=settings)


def _max_separation(x, y):
    """The largest distance between two of the images ``x, y`` (arcsec)."""
    return float(np.max(np.hypot(x[:, None] - x[None], y[:, None] - y[None])))


def _known(data, out, settings):
    systems = read_known_lenses(data / "lensed_quasars" / "castles.csv")
    table = known_lens_table(systems, settings)
    write_table(table, out / "known_lenses.ecsv")
    fitted = [n for n, k in zip(table["name"], table["kind"], strict=True) if k != "other"]
    renders = [render_known_lens(systems[n], seed=i) for i, n in enumerate(fitted)]
    rows = _classify_renders(renders, fitted, settings)
    kinds = dict(zip(table["name"], table["kind"], strict=True))
    sep = {n: _max_separation(systems[n].x, systems[n].y) for n in fitted}
    rt = Table({"name": fitted, "true_kind": [kinds[n] for n in fitted],
                "max_separation": [sep[n] for n in fitted], "kind": rows["kind"],
                "case": rows["case"], "chi2": rows["chi2"], "theta_e": rows["theta_e"],
                "is_lens": rows["is_lens"], "status": rows["status"]})
    write_table(rt, out / "known_lenses_rendered.ecsv")
    summary = {}
    for k in ("quad", "double"):
        t = table[table["kind"] == k]
        r = rt[rt["true_kind"] == k]
        found = r["is_lens"] & (r["kind"] == k)
        resolved = r["max_separation"] > 1.0
        summary[k] = {"n": len(t), "lens_model_pass": int(np.sum(t["is_lens"])),
                      "rendered_recovered": int(np.sum(found)),
                      "rendered_recovered_fraction": float(np.mean(found)) if len(r) else None,
                      "rendered_recovered_separation_over_1arcsec":
                          float(np.mean(found[resolved])) if resolved.any() else None,
                      "failures": {n: note for n, note, ok in zip(
                          t["name"], t["note"], t["is_lens"], strict=True) if not ok}}
    write_json(summary, out / "known_lenses.json")
    return summary


def _h1413(data, out):
    d = data / "real_imaging"
    img, hdr = read_image(d / "ps1_H1413+117_z_sci.fits")
    var, _ = read_image(d / "ps1_H1413+117_z_var.fits")
    wcs = read_wcs(hdr)
    system = read_known_lenses(data / "lensed_quasars" / "castles.csv")["H1413+117"]
    # the published offsets (x = -dRA, y = dDec) about the CASTLES centre of the images
    ra0, dec0 = 213.94270, 11.49539  # H1413+117, J2000
    ny, nx = img.shape
    rc, dc = wcs.all_pix2world([(nx - 1) / 2], [(ny - 1) / 2], 0)
    res = fit_real_quad(img - np.nanmedian(img[np.isfinite(img)]), var, wcs, float(rc[0]),
                        float(dc[0]), system.x, system.y)
    res.update({"published": "CASTLES (HST)", "images": system.image_names,
                "masked_pixels": int(np.sum(~(np.isfinite(var) & (var > 0)))),
                "nominal_position": [ra0, dec0]})
    write_json(res, out / "h1413.json")
    return res


def _real_skies(data, out, settings):
    from ..io.tiles import open_tile
    from ..survey.cutouts import make_cutouts, resample_psf
    from ..survey.detect import detect_tile
    from ..survey.starpsf import psfex_stamp, star_locus

    report = {}
    # HSC: a grizy cube with its PSFs; g and z (indices 0 and 3)
    cube, _ = read_image(data / "real_imaging" / "hsc_cosmos_grizy_cut.fits")
    psfs, _ = read_image(data / "real_imaging" / "hsc_cosmos_grizy_psf.fits")
    g, z = cube[0], cube[3]
    n = min(g.shape) - (1 - min(g.shape) % 2)
    cut = (slice(0, n), slice(0, n))
    rows = classify_batch(g[cut][None], z[cut][None], psfs[0] / psfs[0].sum(),
                          psfs[3] / psfs[3].sum(), 0.168, settings=settings)
    report["hsc_cosmos"] = {"objects": 1, "kind": str(rows["kind"][0]),
                            "chi2": float(rows["chi2"][0]), "is_lens": bool(rows["is_lens"][0]),
                            "status": str(rows["status"][0])}
    # BASS g + MzLS z: one field, two grids; PSFEx PSFs
    src = data / "real_imaging"
    with tempfile.TemporaryDirectory() as tmp:
        t = Path(tmp)
        for band, name in (("g", "bass_g_ccd4"), ("z", "mzls_z_ccd3")):
            for suffix, new in (("_image", ""), ("_invvar", "_invvar"), ("_dq", "_dq")):
                (t / f"field_{band}{new}.fits").symlink_to((src / f"{name}{suffix}.fits").resolve())
        with open_tile(t, "field", "g") as tg, open_tile(t, "field", "z") as tz:
            det = detect_tile(tz, forced={"g": tg}, background=True)
            locus = star_locus(det)
            ext = np.asarray(det["fwhm"]) > 1.15 * locus
            c = make_cutouts(tg, tz, det["ra"][ext], det["dec"][ext], 31)
            pg = resample_psf(psfex_stamp(src / "bass_g_psfex.fits", 59, 59), tg.pixel_scale,
                              tz.pixel_scale)
            pz = psfex_stamp(src / "mzls_z_psfex.fits", 102, 104)
            sky_g, sky_z = (np.nanmedian(a) for a in (c["blue"], c["red"]))
            rows = classify_batch(c["blue"] - sky_g, c["red"] - sky_z, pg, pz,
                                  c["pixel_scale"], var_g=c["var_blue"], var_z=c["var_red"],
                                  settings=settings)
        st, counts = np.unique(rows["status"], return_counts=True)
        report["bass_mzls"] = {"detections": len(det), "extended": int(ext.sum()),
                               "classified": int(rows.size),
                               "status": {str(a): int(b) for a, b in zip(st, counts,
                                                                         strict=True)},
                               "candidates": int(np.sum(rows["is_lens"])),
                               "kinds_of_candidates": [str(k) for k in
                                                       rows["kind"][rows["is_lens"]]]}
    write_json(report, out / "real_skies.json")
    return report


def _real_lenses(data, out, settings):
    """The space-based images of ``real_lenses/`` degraded to CFHTLS-like g and z
    (:func:`chitah.evaluation.realpix.degrade_real_lens`), classified, one figure each."""
    from ..evaluation.realpix import degrade_real_lens
    from ..io.lenses import read_real_lenses

    lenses = read_real_lenses(data / "real_lenses")
    renders = [degrade_real_lens(lens, seed=i) for i, lens in enumerate(lenses)]
    ids = [lens.file.removesuffix(".fits") for lens in lenses]
    r0 = renders[0]
    rows = _classify_renders(renders, ids, settings)
    half = (r0["g"].shape[0] - 1) / 2 * r0["pixel_scale"]
    inside = [bool(np.all(np.maximum(np.abs(r["x"]), np.abs(r["y"])) < half)) for r in renders]
    sep = [_max_separation(r["x"], r["y"]) for r in renders]
    table = Table({"file": ids, "object": [lens.name for lens in lenses],
                   "true_kind": [lens.kind for lens in lenses],
                   "max_separation": sep,
                   "in_cutout": inside, "kind": rows["kind"], "case": rows["case"],
                   "chi2": rows["chi2"], "theta_e": rows["theta_e"], "q": rows["q"],
                   "is_lens": rows["is_lens"], "status": rows["status"],
                   "note": rows["note"]})
    write_table(table, out / "real_lenses.ecsv")
    figs = out / "real_lenses"
    figs.mkdir(exist_ok=True)
    for r, row in zip(renders, rows, strict=True):
        candidate_figure(figs / f"{row['id']}.png", r["g"], r["z"], row,
                         pixel_scale=r["pixel_scale"], psf_g=r["psf_g"], psf_z=r["psf_z"],
                         var_g=r["var_g"], var_z=r["var_z"], settings=settings,
                         title=f"{row['id']} (degraded to CFHTLS-like seeing)")
    summary = {"degraded_to": "CFHTLS-like g, z (0.186\"/px, 0.8\"/0.7\" Gaussian seeing); "
                              "blue band a colour-shifted copy (quasar g-z 0.3, lens 1.8)"}
    found = (table["is_lens"] & (table["kind"] == table["true_kind"]))
    for k in ("quad", "double"):
        sel = (table["true_kind"] == k) & table["in_cutout"]
        summary[k] = {"n": int(sel.sum()), "found": int(np.sum(found & sel)),
                      "missed": {str(f): f"{kind} {st} chi2 {c:.2f}" for f, kind, st, c, ok
                                 in zip(table["file"][sel], table["kind"][sel],
                                        table["status"][sel], table["chi2"][sel],
                                        found[sel], strict=True) if not ok}}
    summary["outside_cutout"] = [str(f) for f, i in zip(ids, inside, strict=True) if not i]
    write_json(summary, out / "real_lenses.json")
    return summary


def run_validation(data_dir, out_dir, *, settings=None, cosmos_cutouts=None):
    """Run every validation; returns a dict of their results (also written to files)."""
    data = Path(data_dir)
    if not (data / "lensed_quasars").is_dir():
        raise ValueError(f"{data}: not the real-data folder (no lensed_quasars/)")
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    settings = settings or Settings()
    res = {"cosmos5921": _cosmos(data, out, settings, cosmos_cutouts),
           "known_lenses": _known(data, out, settings)}
    if (data / "real_imaging").is_dir():
        res["h1413"] = _h1413(data, out)
        res["real_skies"] = _real_skies(data, out, settings)
    if (data / "real_lenses").is_dir():
        res["real_lenses"] = _real_lenses(data, out, settings)
    with open(out / "validation.json", "w") as fh:
        json.dump(res, fh, indent=1, default=float)
    return res
