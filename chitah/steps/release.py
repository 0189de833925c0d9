"""Release-level products: the candidate catalogue, its summary, release comparisons."""

from __future__ import annotations

import json
import os
from pathlib import Path

import h5py
import numpy as np
from astropy.coordinates import SkyCoord
from astropy.io import fits
from astropy.table import Table

from ..columns import GATE_COLUMNS, describe_table, empty_rows, to_storage
from ..io.catalog import describe_catalog, failure_attrs, read_catalog, read_rows
from ..io.files import (
    AtomicOutput,
    read_truth,
    safe_filename,
    sha256,
    write_json,
    write_table,
    write_text,
)
from ..io.stack import CutoutStack
from ..provenance import provenance, utc_now

__all__ = ["CSV_PROVENANCE", "TRUTH_COLUMNS", "aggregate_release", "compare_releases",
           "concatenate_rows", "export_candidates", "failed_tiles", "gallery",
           "load_candidate", "summarize_release"]

#: Columns of a release's truth table (``truth:`` in the workflow config) that the summary
#: reads.
TRUTH_COLUMNS = ("id", "type", "group", "sep", "expected_case", "ra", "dec")

#: Root attributes of the release catalogue that the candidates' CSV repeats in its header.
CSV_PROVENANCE = ("release", "chitah_version", "git_commit", "created", "chi2_quad",
                  "chi2_double", "settings_hash", "settings", "area_deg2", "n_objects",
                  "n_candidates", "n_failed_tiles", "redecided")


def aggregate_release(catalogues, stacks, out, *, release, config, inputs=()):
    """One HDF5 catalogue for a release: every tile's rows, the candidates' cutouts.

    ``/candidates`` holds all rows (Contract 2 plus ``tile``, ``ra``, ``dec``);
    ``/cutouts/<band>`` the cutouts of the lens candidates (``is_lens``) in the order of
    ``/cutouts/ids``; root attributes the chitah version, the resolved config (JSON),
    the SHA-256 of every input file, and ``failed_tiles`` (JSON: ``tile``, ``step``,
    ``reason`` of every tile recorded as failed, :mod:`chitah.steps.failure`; their
    objects are missing and their area is not counted).
    """
    failed = failed_tiles(catalogues)
    rows = [read_rows(c) for c in catalogues]
    rows = [r for r in rows if r.size]
    with AtomicOutput(out) as target:
        target.reserve(_release_bytes(catalogues, stacks, rows))
        _write_release(target.tmp, catalogues, stacks, rows, failed, release=release,
                       config=config, inputs=inputs)
    with h5py.File(out, "r") as f:
        return int(f.attrs["n_candidates"])


def _release_bytes(catalogues, stacks, rows):
    """About what the release file takes (bytes): the tile catalogues, and of the stacks
    the share of the objects that are candidates (their cutouts are copied)."""
    n = sum(r.size for r in rows)
    n_cand = sum(int(np.sum(r["is_lens"])) for r in rows)
    size = sum(os.path.getsize(p) for p in catalogues)
    return size + (sum(os.path.getsize(p) for p in stacks) * n_cand // n if n else 0)


def _write_release(tmp, catalogues, stacks, rows, failed, *, release, config, inputs):
    with h5py.File(tmp, "w") as f:
        f.attrs["chitah_format"] = "candidates"
        f.attrs["format_version"] = 1
        f.attrs["release"] = release
        for k, v in provenance().items():  # chitah_version, git_commit, created
            f.attrs[k] = v
        f.attrs["config"] = json.dumps(config, default=str)
        f.attrs["inputs"] = json.dumps({os.path.basename(p): sha256(p) for p in inputs})
        if rows:
            all_rows = concatenate_rows(rows)
        else:  # no tile has rows: an empty catalogue of the columns
            all_rows = read_rows(catalogues[0]) if catalogues else empty_rows(0)
        all_rows = with_lens_positions(all_rows, _stack_pixel_scale(stacks))
        keep = unique_objects(all_rows)
        f.attrs["n_duplicates"] = int(all_rows.size - keep.sum())
        all_rows = all_rows[keep]
        lost = {t["tile"] for t in failed}
        f.attrs["area_deg2"] = release_area([p for p in inputs if _is_image(p)
                                             and _image_tile(p) not in lost])
        f.attrs["failed_tiles"] = json.dumps(failed)
        f.attrs["n_failed_tiles"] = len(failed)
        f.create_dataset("candidates", data=to_storage(all_rows))
        if catalogues:
            with h5py.File(catalogues[0]) as c0:
                for k in ("chi2_quad", "chi2_double", "settings", "settings_hash"):
                    if k in c0.attrs:
                        f.attrs[k] = c0.attrs[k]
        cands = [] if not all_rows.size else list(all_rows["id"][all_rows["is_lens"]])
        _write_cutouts(f, stacks, set(cands))
        f.attrs["n_objects"] = int(all_rows.size)
        f.attrs["n_candidates"] = len(cands)
        describe_catalog(f)
    return len(cands)


def failed_tiles(catalogues):
    """``[{"tile", "step", "reason"}]`` of the tile catalogues that record a failed tile
    (:mod:`chitah.steps.failure`), in the order given."""
    out = []
    for path in catalogues:
        with h5py.File(path, "r") as f:
            a = failure_attrs(f.attrs)
        if a:
            out.append({"tile": a.get("tile", Path(path).stem), "step": a.get("step", ""),
                        "reason": a.get("reason", "")})
    return out


def _image_tile(path):
    """The tile of an image ``{tile}_{band}.fits`` (bands have no ``_``)."""
    return os.path.basename(str(path))[: -len(".fits")].rsplit("_", 1)[0]


def _stack_pixel_scale(stacks):
    for path in stacks:
        with h5py.File(path, "r") as f:
            if "pixel_scale" in f.attrs and failure_attrs(f.attrs) is None:
                return float(f.attrs["pixel_scale"])
    return np.nan


def with_lens_positions(rows, pixel_scale):
    """Rows with ``ra_lens, dec_lens`` (deg): the fitted lens-light centre on the sky
    (the cutout centre ``ra, dec`` moved by ``light_x, light_y`` through the tile's CD
    matrix), or the cutout centre where no centre was measured."""
    names = rows.dtype.names or ()
    need = {"ra", "dec", "light_x", "light_y", "cd1_1", "cd1_2", "cd2_1", "cd2_2"}
    if "ra_lens" in names or not need <= set(names) or not rows.size:
        return rows
    dx = np.asarray(rows["light_x"], float) / pixel_scale
    dy = np.asarray(rows["light_y"], float) / pixel_scale
    ok = np.isfinite(dx) & np.isfinite(dy)
    dx, dy = np.where(ok, dx, 0.0), np.where(ok, dy, 0.0)
    dra_cos = rows["cd1_1"] * dx + rows["cd1_2"] * dy
    ddec = rows["cd2_1"] * dx + rows["cd2_2"] * dy
    dec = np.asarray(rows["dec"], float)
    out = np.zeros(rows.shape, dtype=[*rows.dtype.descr, ("ra_lens", "f8"), ("dec_lens", "f8")])
    for n in names:
        out[n] = rows[n]
    out["ra_lens"] = rows["ra"] + dra_cos / np.cos(np.deg2rad(dec))
    out["dec_lens"] = dec + ddec
    return out


def unique_objects(rows, *, radius=1.0, lens_radius=0.5):
    """Which rows to keep so that each sky object appears once: of the rows of different
    tiles within ``radius`` arcsec of one another (an object in a tile overlap), the one
    farthest from its tile's edge (``edge_dist``; the first on a tie); of the rows of one
    tile whose fitted lens centres lie within ``lens_radius`` arcsec (one galaxy found
    from two detections), the lens candidate, else the lower chi2.

    Returns
    -------
    ndarray of bool
    """
    n = rows.size
    keep = np.ones(n, bool)
    names = rows.dtype.names or ()
    if n < 2 or not {"ra", "dec", "tile"} <= set(names):
        return keep
    tiles = np.asarray(rows["tile"])
    score = np.asarray(rows["edge_dist"], float) if "edge_dist" in names else np.zeros(n)
    keep = _drop_the_worse(keep, rows["ra"], rows["dec"], radius, tiles, same_tile=False,
                           rank=_rank(np.where(np.isfinite(score), -score, np.inf)))
    # one galaxy analysed from two detections of a tile (a segment's centroid and its
    # own peak, :func:`chitah.survey.detect._sub_peaks`): the lens, else the lower chi2
    if {"ra_lens", "dec_lens", "is_lens", "chi2"} <= set(names):
        chi2 = np.asarray(rows["chi2"], float)
        keep = _drop_the_worse(keep, rows["ra_lens"], rows["dec_lens"], lens_radius, tiles,
                               same_tile=True,
                               rank=_rank(np.where(np.isfinite(chi2), chi2, np.inf),
                                          ~np.asarray(rows["is_lens"], bool)))
    return keep


def _rank(*keys):
    """Each row's place when sorted by ``keys`` (the last the primary, as
    :func:`numpy.lexsort`; ties in row order): lower is better."""
    order = np.empty(len(keys[0]), int)
    order[np.lexsort(keys)] = np.arange(len(keys[0]))
    return order


def _drop_the_worse(keep, ra, dec, radius, tiles, *, same_tile, rank):
    """``keep`` with, of every pair of kept rows within ``radius`` arcsec of one another
    (in one tile, or in different tiles), the one of higher ``rank`` dropped."""
    import astropy.units as u

    ra, dec = np.asarray(ra, float), np.asarray(dec, float)
    ok = keep & np.isfinite(ra) & np.isfinite(dec)
    if ok.sum() < 2:
        return keep
    idx = np.flatnonzero(ok)
    sc = SkyCoord(ra[ok], dec[ok], unit="deg")
    i, j, _, _ = sc.search_around_sky(sc, radius * u.arcsec)
    i, j = idx[i], idx[j]
    pair = (i < j) & ((tiles[i] == tiles[j]) == same_tile)
    keep = keep.copy()
    for a, b in zip(i[pair], j[pair], strict=True):
        if keep[a] and keep[b]:
            keep[b if rank[a] <= rank[b] else a] = False
    return keep


def _is_image(path):
    name = os.path.basename(str(path))
    return name.endswith(".fits") and not any(name.endswith(s + ".fits") for s in (
        "_var", "_variance", "_invvar", "_ivar", "_weight", "_wht", "_mask", "_dq", "_flags"))


def release_area(paths, *, step=5.0):
    """Sky area (deg^2) covered by the images ``paths`` (overlaps counted once), from a
    grid of ``step``-arcsec points."""
    from astropy.wcs.utils import proj_plane_pixel_scales

    from ..io.tiles import read_wcs

    if not paths:
        return 0.0
    tiles = []
    for p in paths:
        with fits.open(p) as h:
            hdu = next((x for x in h if x.is_image and x.header.get("NAXIS", 0) == 2), None)
            if hdu is None:
                continue
            tiles.append((read_wcs(hdu.header), (hdu.header["NAXIS2"], hdu.header["NAXIS1"])))
    seen = {}
    for wcs, shape in tiles:
        s = float(np.mean(proj_plane_pixel_scales(wcs))) * 3600.0
        k = max(1, int(step / s))
        ys, xs = np.mgrid[0:shape[0]:k, 0:shape[1]:k]
        ra, dec = wcs.wcs_pix2world(xs.ravel() + k / 2, ys.ravel() + k / 2, 0)
        cell = step / 3600.0
        key = zip(np.floor(dec / cell).astype(int), np.floor(
            ra * np.cos(np.deg2rad(dec)) / cell).astype(int), strict=True)
        seen.update(dict.fromkeys(key))
    return len(seen) * (step / 3600.0) ** 2


def concatenate_rows(parts):
    """The rows of several catalogues (structured arrays) one after the other: the columns
    of the first, each text column as wide as its longest value in any part (nothing cut).

    Parameters
    ----------
    parts : list of numpy structured array

    Returns
    -------
    numpy structured array
    """
    first = parts[0].dtype
    descr = []
    for name in first.names:
        t = first[name]
        if t.kind == "U":
            width = max(p.dtype[name].itemsize // 4 for p in parts if name in p.dtype.names)
            descr.append((name, f"U{max(1, width)}"))
        else:
            descr.append((name, t.base, t.shape) if t.shape else (name, t))
    out = []
    for p in parts:
        part = np.zeros(p.shape, dtype=descr)
        for name in first.names:
            if name in p.dtype.names:
                part[name] = p[name]
            elif part.dtype[name].kind == "f":  # a column an older part lacks: unknown
                part[name] = np.nan
            elif name in GATE_COLUMNS:  # a gate an older stack lacked: it let everything by
                part[name] = True
        out.append(part)
    return np.concatenate(out)


#: Stack chunk keys (:meth:`CutoutStack.chunk`) -> dataset names under ``/cutouts``.
_STORED = {"g": "blue", "z": "red", "var_g": "var_blue", "var_z": "var_red",
           "psf_g": "psf_blue", "psf_z": "psf_red"}


def _stored(arrays, name, k):
    """Stored array ``name`` of candidate ``k`` (float32), or None: not stored, or a
    variance that is NaN throughout (the candidate's tile had none)."""
    if name not in arrays:
        return None
    a = arrays[name][k]
    if name.startswith("var_") and not np.isfinite(a).any():
        return None
    return a


def _stored_cutout(arrays, k):
    """The drawing inputs (chunk keys, float) of stored candidate ``k``; ``arrays`` maps
    stored names to datasets or arrays."""
    return {key: None if (a := _stored(arrays, name, k)) is None else a.astype(float)
            for key, name in _STORED.items()}


def _write_cutouts(f, stacks, wanted):
    """``/cutouts``: ids, images, variances and PSFs of the wanted objects, and the WCS
    columns (``cd*``) of their tiles.

    Every stored array has a row per candidate: the variances of a candidate whose tile
    has none (tiles of a release may differ) are NaN, read back as None."""
    ids, data = [], {}
    for path in stacks:
        with CutoutStack(path) as s:
            idx = [i for i, v in enumerate(s.ids) if v in wanted]
            for i in idx:
                c = s.chunk(i, i + 1)
                ids.append(str(c["ids"][0]))
                for key, name in _STORED.items():
                    a = c[key]
                    if a is None:  # no variance in this tile
                        a = np.full(c["z"].shape[1:], np.nan)
                    else:
                        a = a if key.startswith("psf") and a.ndim == 2 else a[0]
                    data.setdefault(name, []).append(a.astype(np.float32))
            if failure_attrs(s.file.attrs) is None:
                f.attrs["pixel_scale"] = s.pixel_scale
                f.attrs["blue_band"], f.attrs["red_band"] = s.blue, s.red
    f.create_dataset("cutouts/ids", data=np.array(ids, dtype=object),
                     dtype=h5py.string_dtype())
    for name in ("var_blue", "var_red"):
        if name in data and not any(np.isfinite(a).any() for a in data[name]):
            del data[name]  # no tile had variances: not stored, as before
    for name, arrs in data.items():
        shapes = {a.shape for a in arrs}
        if len(shapes) == 1:
            f.create_dataset(f"cutouts/{name}", data=np.array(arrs))
        else:  # PSF stamps of different sizes across tiles: pad to the largest
            n = max(max(sh) for sh in shapes)
            out = np.zeros((len(arrs), n, n), np.float32)
            for k, a in enumerate(arrs):
                o = (n - a.shape[0]) // 2
                out[k, o:o + a.shape[0], o:o + a.shape[1]] = a
            f.create_dataset(f"cutouts/{name}", data=out)


def summarize_release(catalogue, out_json, out_table, *, truth=None, preselected=(),
                      funnel_png=None, match=1.5, page=None, links=None):
    """Counts of the release, its loss funnel, and with a truth table the fate of every
    injected object (:mod:`chitah.survey.funnel`).

    Parameters
    ----------
    catalogue : path
        The release catalogue.
    out_json, out_table : path
        The summary (JSON) and the candidates (ECSV) to write.
    truth : path, optional
        Truth table of a simulated release.
    preselected : list of path
        Every tile's preselection table (for the funnel).
    funnel_png : path, optional
        A figure of the funnel.
    match : float
        Arcsec within which a candidate is an injected object.
    page : path, optional
        The release's section of the report's front page (HTML,
        :func:`chitah.steps.report.summary_section`), linking to ``links``
        ({words: path} of report items).

    Returns
    -------
    dict
        The summary.
    """
    from astropy.table import vstack

    from ..survey.funnel import lens_fates, match_truth, release_funnel, score_release

    cat = read_catalog(catalogue)
    names, counts = np.unique(np.asarray(cat["status"]), return_counts=True)
    tables = [Table.read(p) for p in preselected]
    tables = [t for t in tables if t.meta.get("status") != "failed"]  # no rows, no columns
    failed = cat.meta.get("failed_tiles", [])
    s = {"n_objects": len(cat),
         "n_failed_tiles": len(failed), "failed_tiles": failed,
         "status": {str(k): int(v) for k, v in zip(names, counts, strict=True)},
         "quad_candidates": int(np.sum(cat["is_lens"] & (cat["kind"] == "quad"))),
         "double_candidates": int(np.sum(cat["is_lens"] & (cat["kind"] == "double"))),
         "area_deg2": float(cat.meta.get("area_deg2", np.nan)),
         "funnel": release_funnel([t.meta.get("preselection", {}).get("counts", {})
                                   for t in tables], cat)}
    a = s["area_deg2"]
    s["candidates_per_deg2"] = (s["quad_candidates"] + s["double_candidates"]) / a \
        if a > 0 else None
    cands = cat[cat["is_lens"]]
    cols = [c for c in ("id", "tile", "ra", "dec", "kind", "case", "chi2", "theta_e", "q", "pa",
                        "attempt", "status") if c in cands.colnames]
    table = cands[cols]
    fates = []
    if truth is not None:  # a truth file that is not there is an error, not "no truth"
        t = read_truth(truth, TRUTH_COLUMNS)
        pre = vstack([x[[c for c in ("ra", "dec", "ra_det", "dec_det", "cut") if c in
                         x.colnames]] for x in tables], metadata_conflicts="silent") \
            if tables else Table(names=("ra", "dec", "ra_det", "dec_det", "cut"))
        fates = lens_fates(t, pre, cat, match=match)
        score = score_release(t, cat, fates, a if a > 0 else np.nan, match=match)
        lenses = t["type"] != "dud"
        found = np.array([f["stage"] == "candidate" for f in fates], bool)
        s.update({"injected_lenses": int(lenses.sum()), "recovered": int(found[lenses].sum()),
                  "recovered_quads": int(np.sum(found & (t["type"] == "quad"))),
                  "recovered_doubles": int(np.sum(found & (t["type"] == "double"))),
                  "false_candidates": score["false_candidates"],
                  "false_per_deg2": score["false_per_deg2"], "recall": score["recall"],
                  "bright_reached_classification": score["bright_reached_classification"],
                  "lost_at": _lost_at(fates, t), "injected": [
                      {**f, "group": str(r["group"]), "sep": str(r["sep"]),
                       "case": int(r["expected_case"])} for f, r in zip(fates, t, strict=True)]})
        table["injected"] = [m["type"] in ("quad", "double")
                             for m in match_truth(cands, t, match=match)]
    write_json(s, out_json)
    write_table(describe_table(table), out_table)
    if funnel_png:
        from ..evaluation.plots import funnel_figure

        release = str(cat.meta.get("release", "") or "")
        funnel_figure(funnel_png, s["funnel"], fates,
                      title="loss funnel" + (f" of release {release}" if release else ""))
    if page:
        from .report import summary_section

        summary_section(s, cat, page, release=str(cat.meta.get("release", "")), links=links)
    return s


def _lost_at(fates, truth):
    """{type: {stage: count}} of the injected objects."""
    out = {}
    for f in fates:
        d = out.setdefault(f["type"], {})
        d[f["stage"]] = d.get(f["stage"], 0) + 1
    return out


#: Descriptions of the columns of :func:`compare_releases`'s table (``ra``, ``dec``: the
#: catalogue's).
_COMPARE_COLUMNS = {
    "change": "new (a candidate only in the new release), lost (only in the old) or "
              "changed (kind or case differ)",
    "id_new": "id in the new release", "id_old": "id in the old release",
    "kind_new": "kind in the new release", "kind_old": "kind in the old release",
    "chi2_new": "chi2 in the new release", "chi2_old": "chi2 in the old release"}


def compare_releases(old, new, out, *, match=1.0):
    """Candidates new in ``new``, lost from ``old``, and changed (kind, case or chi2 class)."""
    a, b = read_catalog(old), read_catalog(new)
    ca, cb = a[a["is_lens"]], b[b["is_lens"]]
    rows = []

    def pos(t):
        return SkyCoord(t["ra"], t["dec"], unit="deg")

    if len(cb):
        if len(a):
            idx, d, _ = pos(cb).match_to_catalog_sky(pos(a))
        for i, r in enumerate(cb):
            j = int(idx[i]) if len(a) else -1
            if j < 0 or d[i].arcsec > match or not a["is_lens"][j]:
                rows.append(("new", r["id"], "", r["ra"], r["dec"], r["kind"], "", r["chi2"],
                             np.nan))
            elif a["kind"][j] != r["kind"] or a["case"][j] != r["case"]:
                rows.append(("changed", r["id"], a["id"][j], r["ra"], r["dec"], r["kind"],
                             a["kind"][j], r["chi2"], a["chi2"][j]))
    if len(ca):
        if len(b):
            idx, d, _ = pos(ca).match_to_catalog_sky(pos(b))
        for i, r in enumerate(ca):
            j = int(idx[i]) if len(b) else -1
            if j < 0 or d[i].arcsec > match or not b["is_lens"][j]:
                rows.append(("lost", "", r["id"], r["ra"], r["dec"], "", r["kind"], np.nan,
                             r["chi2"]))
    wide = f"U{max([1] + [len(str(r[k])) for r in rows for k in (1, 2)])}"
    t = Table(rows=rows or None, names=("change", "id_new", "id_old", "ra", "dec", "kind_new",
                                         "kind_old", "chi2_new", "chi2_old"),
              dtype=("U8", wide, wide, "f8", "f8", "U6", "U6", "f8", "f8"))
    t.meta.update({"old": os.path.basename(old), "new": os.path.basename(new),
                   "n_new": int(np.sum(t["change"] == "new")),
                   "n_lost": int(np.sum(t["change"] == "lost")),
                   "n_changed": int(np.sum(t["change"] == "changed"))})
    describe_table(t)
    for name, desc in _COMPARE_COLUMNS.items():
        t[name].description = desc
    write_table(t, out)
    return t.meta



def load_candidate(catalogue, object_id, stack=None):
    """Everything needed to draw one object: its row, cutouts, PSFs, WCS.

    ``catalogue`` is a release catalogue (with ``/cutouts``) or a classify catalogue with
    its cutout ``stack``.

    Returns
    -------
    dict
        ``row`` (astropy Row), ``g``, ``z``, ``psf_g``, ``psf_z``, ``var_g``, ``var_z``,
        ``pixel_scale``, ``wcs`` (or None).
    """
    cat = read_catalog(catalogue)
    hit = np.flatnonzero(np.asarray(cat["id"]) == str(object_id))
    if not hit.size:
        raise ValueError(f"{catalogue}: no object with id {object_id!r}")
    row = cat[int(hit[0])]
    out = {"row": row, "var_g": None, "var_z": None}
    if stack is not None:
        with CutoutStack(stack) as s:
            k = int(np.flatnonzero(s.ids == str(object_id))[0]) if np.any(
                s.ids == str(object_id)) else None
            if k is None:
                raise ValueError(f"{stack}: no object with id {object_id!r}")
            c = s.chunk(k, k + 1)
            out.update({"g": c["g"][0], "z": c["z"][0], "pixel_scale": s.pixel_scale,
                        "psf_g": c["psf_g"] if c["psf_g"].ndim == 2 else c["psf_g"][0],
                        "psf_z": c["psf_z"] if c["psf_z"].ndim == 2 else c["psf_z"][0],
                        "var_g": None if c["var_g"] is None else c["var_g"][0],
                        "var_z": None if c["var_z"] is None else c["var_z"][0]})
            obj = s.objects[k]
    else:
        with h5py.File(catalogue) as f:
            if "cutouts/ids" not in f:
                raise ValueError(f"{catalogue} holds no cutouts (a tile's classify catalogue?): "
                                 f"{_give_stack(catalogue, row)}")
            ids = _cutout_ids(f)
            if str(object_id) not in ids:
                raise ValueError(f"{catalogue}: object {object_id!r} is not a candidate, and a "
                                 f"release catalogue keeps the cutouts of its candidates only: "
                                 f"{_give_stack(catalogue, row)}")
            out.update(_stored_cutout(f["cutouts"], ids.index(str(object_id))),
                       pixel_scale=float(f.attrs["pixel_scale"]))
        obj = row
    out["wcs"] = _cutout_wcs(obj, out["z"].shape)
    return out


def _give_stack(catalogue, row):
    """What to do for an object without stored cutouts: the option, and the stack of its
    tile where the workflow writes it (``results/<release>/cutouts/<tile>.h5``, beside a
    release catalogue or a ``classify/`` folder of tile catalogues)."""
    p = Path(catalogue)
    tile = str(row["tile"]) if "tile" in row.colnames else p.stem
    stack = (p.parent.parent if p.parent.name == "classify" else p.parent) / "cutouts" / \
        f"{tile}.h5"
    where = "" if stack.is_file() else " (no such file here: the cutouts rule writes it)"
    return f"give the cutout stack of its tile {tile!r}: --stack {stack}{where}"


def _cutout_ids(f):
    """The ids of ``/cutouts`` of an open release catalogue, as str."""
    return [str(v) for v in f["cutouts/ids"].asstr()[()]]


def _cutout_wcs(obj, shape):
    """A TAN WCS of a cutout from its object's ra, dec and tile CD matrix (or None)."""
    from astropy.wcs import WCS

    names = obj.dtype.names if hasattr(obj, "dtype") else obj.colnames
    if not {"ra", "dec", "cd1_1", "cd1_2", "cd2_1", "cd2_2"} <= set(names):
        return None
    w = WCS(naxis=2)
    w.wcs.ctype = ["RA---TAN", "DEC--TAN"]
    w.wcs.crval = [float(obj["ra"]), float(obj["dec"])]
    w.wcs.crpix = [(shape[1] + 1) / 2, (shape[0] + 1) / 2]
    w.wcs.cd = [[float(obj["cd1_1"]), float(obj["cd1_2"])],
                [float(obj["cd2_1"]), float(obj["cd2_2"])]]
    return w


def export_candidates(catalogue, out_csv, out_reg, *, radius=2.0):
    """The lens candidates as CSV (key columns) and as a DS9 region file (fk5 circles).

    The CSV opens with ``#`` lines (:mod:`chitah.io.commented_csv`; read it with
    ``comment="#"``): each column's unit and description, then the provenance of the
    catalogue (:data:`CSV_PROVENANCE` of its root attributes) and the export time.

    Returns
    -------
    int
        The candidates written.
    """
    from ..io.commented_csv import csv_comments, write_csv

    cat = read_catalog(catalogue)
    c = cat[cat["is_lens"]]
    cols = [k for k in ("id", "tile", "ra", "dec", "kind", "case", "chi2", "theta_e", "q",
                        "pa", "b4_b1", "theta12", "attempt") if k in c.colnames]
    t = c[cols]
    prov = {"catalogue": os.path.basename(str(catalogue)),
            **{k: cat.meta[k] for k in CSV_PROVENANCE if k in cat.meta},
            "exported": utc_now()}
    write_csv(t, out_csv, [f"chitah lens candidates of {prov['catalogue']} (read with "
                           f'comment="#")', *csv_comments(t, prov)])
    lines = ["# Region file format: DS9 version 4.1", "global color=green width=2", "fk5"]
    for r in t:
        colour = "red" if r["kind"] == "quad" else "cyan"
        lines.append(f'circle({r["ra"]:.7f},{r["dec"]:+.7f},{radius}") # color={colour} '
                     f'text={{{r["id"]} {r["kind"]} chi2={r["chi2"]:.3g}}}')
    write_text("\n".join(lines) + "\n", out_reg)
    return len(t)


def _release_candidates(catalogue):
    """(catalogue, {id: drawing inputs}) of a release, the cutouts read once (float32;
    :func:`_draw` converts)."""
    cat = read_catalog(catalogue)
    out = {}
    with h5py.File(catalogue) as f:
        if "cutouts/ids" not in f:
            return cat, out
        ids = _cutout_ids(f)
        arrays = {name: f[f"cutouts/{name}"][()] for name in _STORED.values()
                  if f"cutouts/{name}" in f}
        scale = float(f.attrs.get("pixel_scale", np.nan))
        bands = tuple(str(f.attrs.get(k, d)) for k, d in (("blue_band", "blue"),
                                                           ("red_band", "red")))
    zeropoints = _zeropoints(cat.meta, bands)
    rows = {str(r["id"]): r for r in cat}
    for k, oid in enumerate(ids):
        row = rows[oid]
        out[oid] = {**{key: _stored(arrays, name, k) for key, name in _STORED.items()},
                    "pixel_scale": scale, "row": {c: row[c] for c in cat.colnames},
                    "wcs": _cutout_wcs(row, arrays["red"][k].shape), "bands": bands,
                    "zeropoints": zeropoints}
    return cat, out


def _zeropoints(meta, bands):
    """(blue, red) zeropoints of a release from its configuration (``zeropoint:``), or None
    where not both are given (the colour composites then take them equal)."""
    config = meta.get("config") or {}
    if isinstance(config, str):
        config = json.loads(config)
    rel = (config.get("releases") or {}).get(str(meta.get("release", "")), {}) or {}
    zp = rel.get("zeropoint") or {}
    if all(b in zp for b in bands):
        return tuple(float(zp[b]) for b in bands)
    return None


def _draw(task):
    from ..evaluation.figures import candidate_figure

    path, c, settings, truth = task
    a = {k: None if c[k] is None else np.asarray(c[k], float) for k in _STORED}
    candidate_figure(path, a["g"], a["z"], c["row"], pixel_scale=c["pixel_scale"],
                     psf_g=a["psf_g"], psf_z=a["psf_z"], var_g=a["var_g"], var_z=a["var_z"],
                     wcs=c["wcs"], title=str(c["row"]["id"]), settings=settings, truth=truth,
                     bands=c["bands"], zeropoints=c["zeropoints"])


def gallery(catalogue, out_dir, sheets, chi2_png, *, top=50, settings=None, jobs=1,
            truth=None, match=1.5, page=None, index=None, progress=None):
    """Figures of every candidate in ``out_dir``, contact sheets of the best ``top`` per
    kind (``sheets``: {"quad": path, "double": path}) and the chi^2 histograms; with
    ``page`` and ``index``, the candidates' section of the report's front page (HTML) and
    their record (JSON) that labels the figures in the report (:mod:`chitah.steps.report`).

    With the ``truth`` table of a simulated release, every figure and thumbnail says whether
    the candidate is an injected lens or a false candidate
    (:func:`chitah.survey.funnel.match_truth`, within ``match`` arcsec).  The catalogue and
    its cutouts are read once; ``jobs`` processes draw the figures (~0.16 CPU-s each);
    ``progress(n_figures)``, if given, makes their progress reporter (as
    :class:`chitah.progress.Progress`; default one on stderr).  Returns the number of
    candidate figures drawn.
    """
    from concurrent.futures import ProcessPoolExecutor

    from ..evaluation.figures import chi2_figure
    from ..progress import Progress

    cat, cands = _release_candidates(catalogue)
    truths = candidate_truths(cat, truth, match=match)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    tasks = [(str(out / f"{safe_filename(oid)}.png"), c, settings, truths.get(oid))
             for oid, c in cands.items()]
    bar = progress(len(tasks)) if progress else Progress(len(tasks), "candidate figures",
                                                         unit="figures")
    if jobs > 1 and len(tasks) > 1:
        with ProcessPoolExecutor(max_workers=jobs) as ex:
            for _ in ex.map(_draw, tasks, chunksize=max(1, len(tasks) // (8 * jobs))):
                bar.update()
    else:
        for t in tasks:
            _draw(t)
            bar.update()
    bar.close()
    for kind, path in sheets.items():
        _sheet(path, cat, cands, truths, kind, top)
    meta = cat.meta
    release = str(meta.get("release", "") or "")
    chi2_figure(chi2_png, cat["chi2"], cat["kind"], float(meta.get("chi2_quad", 4.0)),
                float(meta.get("chi2_double", 1.0)), is_lens=cat["is_lens"],
                title=r"$\chi^2$ of the fitted objects" + (f" of release {release}"
                                                           if release else ""))
    if page or index:
        from ..evaluation.figures import flag_names
        from .report import candidates_section, write_candidate_index

        rows = {str(r["id"]): r for r in cat[np.asarray(cat["is_lens"], bool)]} \
            if len(cat) else {}
        entries = [{"id": oid, "figure": t[0], "kind": str(rows[oid]["kind"]),
                    "chi2": float(rows[oid]["chi2"]), "theta_e": float(rows[oid]["theta_e"]),
                    "tile": str(rows[oid]["tile"]) if "tile" in cat.colnames else "",
                    "flags": flag_names(rows[oid]["flags"]),
                    "truth": truths.get(oid) if truth is not None else None}
                   for oid, t in zip(cands, tasks, strict=True)]
        if index:
            write_candidate_index(entries, index)
        if page:
            candidates_section(entries, page, release=release, sheets=sheets,
                               chi2_png=chi2_png)
    return len(tasks)


def candidate_truths(cat, truth, *, match=1.5):
    """{id: what the truth table says of it} of a release's candidates
    (:func:`chitah.survey.funnel.match_truth`); {} without a truth table."""
    from ..survey.funnel import match_truth

    if truth is None:
        return {}
    t = read_truth(truth, TRUTH_COLUMNS)
    cands = cat[np.asarray(cat["is_lens"], bool)] if len(cat) else cat
    return {str(r["id"]): m for r, m in zip(cands, match_truth(cands, t, match=match),
                                            strict=True)}


def _sheet(path, cat, cands, truths, kind, top):
    """The contact sheet of the best ``top`` candidates of a kind by chi^2: id, chi^2, the
    truth (a frame: green an injected lens, red a false candidate) and warning flags."""
    from ..evaluation.figures import (
        FALSE_COLOUR,
        FLAG_NOTES,
        INJECTED_COLOUR,
        contact_sheet,
        flag_names,
        format_chi2,
    )

    sel = cat[cat["is_lens"] & (cat["kind"] == kind)]
    sel = sel[np.argsort(np.asarray(sel["chi2"]))][:top]
    thumbs, labels, frames = [], [], []
    bands, zps = ("blue", "red"), None
    for r in sel:
        oid = str(r["id"])
        if oid not in cands:
            continue
        c = cands[oid]
        bands, zps = c["bands"], c["zeropoints"]
        thumbs.append((np.asarray(c["g"], float), np.asarray(c["z"], float)))
        lines = [oid, f"\u03c7\u00b2 = {format_chi2(r['chi2'])}"]
        frame = None
        if truths:
            t = truths.get(oid, {"type": ""})
            injected = t["type"] in ("quad", "double")
            lines.append(f"injected {t['type']}" if injected else "false" +
                         (" (look-alike)" if t["type"] == "dud" else ""))
            frame = INJECTED_COLOUR if injected else FALSE_COLOUR
        lines += [f"WARNING {n}" for n in flag_names(r["flags"]) if FLAG_NOTES[n][0]]
        labels.append("\n".join(lines))
        frames.append(frame)
    legend = [(INJECTED_COLOUR, "injected lens"), (FALSE_COLOUR, "false candidate")] \
        if truths else []
    n_all = int(np.sum(cat["is_lens"] & (cat["kind"] == kind)))
    best = f"the best {len(thumbs)} of {n_all} by \u03c7\u00b2" if len(thumbs) < n_all else \
        f"all {n_all}, by \u03c7\u00b2"
    release = str(cat.meta.get("release", "") or "")
    contact_sheet(path, thumbs, labels, frames=frames, legend=legend, zeropoints=zps,
                  title=f"{kind} candidates" + (f" of release {release}" if release else "")
                  + f": {best} ({bands[0]}, {bands[1]} true colour)")
