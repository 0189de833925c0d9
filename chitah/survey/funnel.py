"""Where objects, and injected lenses, are lost between detection and the candidate list.

The funnel of a release counts the objects left after each step: detected, after each
preselection cut (:data:`chitah.survey.preselect.CUTS`), cut out (the preselected objects),
classified (a fit ran: ``kind != "none"``), candidates (``is_lens``).  For a simulated
release, :func:`lens_fates` follows every injected object to the step where it was lost.
"""

from __future__ import annotations

import astropy.units as u
import numpy as np
from astropy.coordinates import SkyCoord

from .preselect import CUTS

__all__ = ["STAGES", "catalogue_positions", "lens_fates", "match_truth", "release_funnel",
           "score_release"]

#: Where an injected object can end, in the order of the pipeline.
STAGES = ("tile failed", "not detected", *CUTS, "not classified", "rejected", "candidate")


def release_funnel(preselect_counts, catalogue):
    """Counts after each step of the whole release.

    Parameters
    ----------
    preselect_counts : list of dict
        The ``counts`` of every tile's preselection (``detected`` and one per cut).
    catalogue : astropy.table.Table
        The release catalogue (each sky object once).

    Returns
    -------
    dict
        ``detected``, one entry per cut, ``cut out``, ``classified``, ``candidates``
        (and ``in release catalogue``: the cut-out objects less the copies in tile
        overlaps).
    """
    out = {"detected": int(sum(c.get("detected", 0) for c in preselect_counts))}
    for cut in CUTS:
        out[f"after {cut}"] = int(sum(c.get(cut, 0) for c in preselect_counts))
    out["cut out"] = out[f"after {CUTS[-1]}"]
    out["in release catalogue"] = len(catalogue)
    out["classified"] = int(np.sum(np.asarray(catalogue["kind"]) != "none")) if len(
        catalogue) else 0
    out["candidates"] = int(np.sum(catalogue["is_lens"])) if len(catalogue) else 0
    return out


def lens_fates(truth, preselected, catalogue, *, match=1.5, failed_tiles=None):
    """The step at which every injected object was lost (or ``candidate``).

    Parameters
    ----------
    truth : astropy.table.Table
        Injected objects: ``id``, ``type``, ``ra``, ``dec`` (of the lens light).
    preselected : astropy.table.Table
        Every tile's preselection table stacked (``ra_det``, ``dec_det``, ``ra``, ``dec``,
        ``cut``, ``tile``, ``number``).
    catalogue : astropy.table.Table
        The release catalogue (``id``, ``ra``, ``dec``, ``kind``, ``is_lens``; the fitted
        lens centre ``ra_lens``, ``dec_lens`` where present).
    match : float
        Arcsec: a detection (its own position or its galaxy's) or a candidate this close
        to an injected object is that object.
    failed_tiles : sequence of str, optional
        Tiles that failed at a step (default: those of the release catalogue's meta,
        ``failed_tiles``): an object the truth table puts on one (its ``tile`` column) and
        nothing found is "tile failed", not "not detected".

    Returns
    -------
    list of dict
        Per injected object: ``id``, ``type``, ``stage`` (one of :data:`STAGES`),
        ``kind`` (as classified, "" before), ``status``.
    """
    n = len(truth)
    if n == 0:
        return []
    pos = SkyCoord(truth["ra"], truth["dec"], unit="deg")
    stage = np.full(n, STAGES.index("not detected"))
    if failed_tiles is None:
        failed_tiles = [str(f.get("tile", "")) for f in
                        getattr(catalogue, "meta", {}).get("failed_tiles", [])]
    if len(failed_tiles) and "tile" in truth.colnames:
        on_failed = np.isin(np.asarray(truth["tile"]).astype(str), list(failed_tiles))
        stage[on_failed] = STAGES.index("tile failed")
    kind = np.full(n, "", dtype="U8")
    status = np.full(n, "", dtype="U24")
    if len(preselected):
        for ra, dec in (("ra_det", "dec_det"), ("ra", "dec")):
            ok = np.isfinite(np.asarray(preselected[ra], float))
            if not ok.any():
                continue
            p = preselected[ok]
            cuts = np.ma.filled(np.ma.asarray(p["cut"]).astype(str), "")
            sc = SkyCoord(p[ra], p[dec], unit="deg")
            it, ip, _, _ = sc.search_around_sky(pos, match * u.arcsec)
            for i, j in zip(it, ip, strict=True):
                cut = str(cuts[j])
                s = STAGES.index(cut) if cut in CUTS else STAGES.index("not classified")
                stage[i] = max(stage[i], s)
    if len(catalogue):
        sc = catalogue_positions(catalogue)
        lens = np.asarray(catalogue["is_lens"], bool)
        it, ic, sep, _ = sc.search_around_sky(pos, match * u.arcsec)
        for i in np.unique(it):
            near, d = ic[it == i], np.full(len(catalogue), np.inf)
            d[near] = sep[it == i].arcsec
            hit = near[lens[near]]
            j = hit[np.argmin(d[hit])] if hit.size else near[np.argmin(d[near])]
            kind[i], status[i] = str(catalogue["kind"][j]), str(catalogue["status"][j])
            stage[i] = STAGES.index("candidate") if lens[j] else max(
                stage[i], STAGES.index("rejected"))
    return [{"id": str(truth["id"][i]), "type": str(truth["type"][i]),
             "stage": STAGES[stage[i]], "kind": str(kind[i]), "status": str(status[i])}
            for i in range(n)]


def catalogue_positions(catalogue):
    """Sky positions of catalogue rows: the fitted lens centre where there is one."""
    if "ra_lens" in catalogue.colnames:
        return SkyCoord(catalogue["ra_lens"], catalogue["dec_lens"], unit="deg")
    return SkyCoord(catalogue["ra"], catalogue["dec"], unit="deg")


def match_truth(rows, truth, *, match=1.5):
    """What a simulated release's truth table says of each catalogue row: the injected lens
    within ``match`` arcsec of its lens position (:func:`catalogue_positions`), else the
    injected look-alike (``dud``) there, else nothing -- a false candidate, as
    :func:`score_release` counts them.

    Parameters
    ----------
    rows : astropy.table.Table
        Catalogue rows (``ra``, ``dec``; ``ra_lens``, ``dec_lens`` where present).
    truth : astropy.table.Table
        Injected objects: ``id``, ``type``, ``ra``, ``dec``.

    Returns
    -------
    list of dict
        Per row: ``type`` ("quad", "double", "dud", or "" for none) and ``id`` of the
        injected object.
    """
    out = [{"type": "", "id": ""} for _ in range(len(rows))]
    if not len(rows) or not len(truth):
        return out
    pos = catalogue_positions(rows)
    types = np.asarray(truth["type"]).astype(str)
    ids = np.asarray(truth["id"]).astype(str)
    sky = SkyCoord(truth["ra"], truth["dec"], unit="deg")
    lens = np.isin(types, ("quad", "double"))
    for sel in (lens, ~lens):  # an injected lens first, then a look-alike
        if not sel.any():
            continue
        which = np.flatnonzero(sel)
        idx, d, _ = pos.match_to_catalog_sky(sky[which])
        for i in range(len(rows)):
            if not out[i]["type"] and d[i].arcsec <= match:
                j = which[idx[i]]
                out[i] = {"type": str(types[j]), "id": str(ids[j])}
    return out


def score_release(truth, catalogue, fates, area_deg2, *, match=1.5):
    """Recall by class and false candidates per deg^2.

    Returns
    -------
    dict
        ``recall``: {class: [found, injected]} for ``quad``/``double`` x
        ``bright``/``faint`` x ``large``/``small``; ``false_candidates``; per deg^2;
        ``reached_classification`` of the bright lenses.
    """
    out = {"recall": {}, "area_deg2": float(area_deg2)}
    t = truth
    found = np.array([f["stage"] == "candidate" for f in fates], bool)
    reached = np.array([STAGES.index(f["stage"]) >= STAGES.index("not classified")
                        for f in fates], bool)
    lens = np.isin(np.asarray(t["type"]), ("quad", "double"))
    for kind in ("quad", "double"):
        for group in ("bright", "faint"):
            for sep in ("large", "small"):
                sel = lens & (np.asarray(t["type"]) == kind) & (np.asarray(t["group"]) == group) \
                    & (np.asarray(t["sep"]) == sep)
                out["recall"][f"{kind} {group} {sep}"] = [int(found[sel].sum()), int(sel.sum())]
    bright = lens & (np.asarray(t["group"]) == "bright")
    out["bright_reached_classification"] = [int(reached[bright].sum()), int(bright.sum())]
    cands = catalogue[np.asarray(catalogue["is_lens"], bool)] if len(catalogue) else catalogue
    false = 0
    if len(cands):
        sc = catalogue_positions(cands)
        if lens.any():
            d = sc.match_to_catalog_sky(SkyCoord(t["ra"][lens], t["dec"][lens],
                                                 unit="deg"))[1].arcsec
            false = int(np.sum(d > match))
        else:
            false = len(cands)
    out["false_candidates"] = false
    out["false_per_deg2"] = false / area_deg2 if area_deg2 > 0 else float("nan")
    return out
