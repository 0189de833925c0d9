"""Catalogue preselection of potential lens galaxies (the first stage of a survey search)."""

from __future__ import annotations

import numpy as np

__all__ = ["DEFAULT_CUTS", "preselect", "star_locus"]

#: Default cuts: red-band magnitude, blue - red colour (lenses are red early types), size
#: (FWHM relative to the stellar locus: extended), distance to the tile edge (pixels).
DEFAULT_CUTS = {"mag_min": 16.0, "mag_max": 22.5, "colour_min": 0.8, "colour_max": 3.5,
                "size_min": 1.15, "edge_min": 0.0}


def star_locus(table, *, snr_min=30.0):
    """Median FWHM (pixels) of bright compact sources: the stellar locus of the tile."""
    snr = np.asarray(table["flux"]) / np.maximum(np.asarray(table["flux_err"]), 1e-300)
    f = np.asarray(table["fwhm"], dtype=float)
    sel = (snr > snr_min) & np.isfinite(f) & (f > 0)
    if sel.sum() < 3:
        return float(np.nanmedian(f)) if np.isfinite(f).any() else np.nan
    low = f[sel] <= np.percentile(f[sel], 40)  # stars: the compact end
    return float(np.median(f[sel][low]))


def preselect(table, blue, red, cuts=None):
    """Which detected sources could be lens galaxies.

    Parameters
    ----------
    table : astropy.table.Table
        Output of :func:`chitah.detect.detect_tile` (with ``apmag_<band>`` columns) or a
        survey catalogue with columns ``mag`` (red band), ``apmag_<blue>``,
        ``apmag_<red>`` (or ``colour``) and ``fwhm`` (pixels).
    blue, red : str
        Band names.
    cuts : dict, optional
        Overrides of :data:`DEFAULT_CUTS`.

    Returns
    -------
    keep : ndarray of bool
    record : dict
        The cuts used, the stellar locus and the number of sources left after each cut.
    """
    c = {**DEFAULT_CUTS, **(cuts or {})}
    unknown = set(c) - set(DEFAULT_CUTS)
    if unknown:
        msg = f"unknown preselection cut(s) {sorted(unknown)}; known: {sorted(DEFAULT_CUTS)}"
        raise ValueError(msg)
    n = len(table)
    mag = np.asarray(table["mag"], dtype=float)
    if "colour" in table.colnames:
        colour = np.asarray(table["colour"], dtype=float)
    else:
        colour = np.asarray(table[f"apmag_{blue}"], dtype=float) - np.asarray(
            table[f"apmag_{red}"], dtype=float)
    locus = star_locus(table) if n else np.nan
    size = np.asarray(table["fwhm"], dtype=float) / locus if np.isfinite(locus) else \
        np.full(n, np.inf)
    steps = [("detected", np.ones(n, bool)),
             ("magnitude", (mag >= c["mag_min"]) & (mag <= c["mag_max"])),
             ("colour", (colour >= c["colour_min"]) & (colour <= c["colour_max"])),
             ("extended", size >= c["size_min"])]
    if "edge_dist" in table.colnames:
        steps.append(("edge", np.asarray(table["edge_dist"]) >= c["edge_min"]))
    keep = np.ones(n, bool)
    counts = {}
    for name, sel in steps:
        keep &= np.where(np.isfinite(sel), sel, False).astype(bool)
        counts[name] = int(keep.sum())
    return keep, {"cuts": c, "star_fwhm_pix": locus, "counts": counts}
