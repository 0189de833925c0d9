"""The performance study of Section 4: TPR, FPR and ROC curves from a classified mock set.

Definitions (Eqs. 12-13 and the text after them): for quads the positives are the mock
quads and the negatives the duds plus the mock doubles; for doubles the positives are the
mock doubles and the negatives the duds plus the mock quads.  A positive is correctly
identified when it is classified as a lens of its own kind; a negative is incorrectly
identified when it is classified as a lens of that kind.  Curves are computed per
brightness group (z magnitude of the faintest image) and separation class (theta_e
above or below 1.1"); the negatives of a panel are all duds and the mock lenses of the
other kind in the same group and class.

The classification is re-decided at every threshold from both attempts stored in the
catalogue (classify with ``Settings(retry_all=True)``), exactly as ``chitah classify``
decides: sweeping the quad threshold keeps the double one at its default and vice versa.
"""

from __future__ import annotations

import json

import numpy as np

from ..method.checks import VETOES
from ..sim.simulate import BRIGHTNESS_GROUPS

__all__ = ["DEFAULT_THRESHOLDS", "TRUTH_COLUMNS", "accepted", "diagnose", "evaluate",
           "quad_over_double_of", "rates", "right_model"]

DEFAULT_THRESHOLDS = np.unique(np.concatenate([np.geomspace(0.01, 1000.0, 121), [1, 4, 7]]))
MARKED = (1.0, 4.0, 7.0)
#: Columns of the mock truth table that the evaluation reads (:func:`chitah.sim.simulate.
#: truth_table` writes them all; ``chitah evaluate`` also matches ``id``).
TRUTH_COLUMNS = ("type", "group", "sep", "theta_e", "expected_case", "n_images",
                 "img_x", "img_y", "light_x", "light_y", "dud_kind")
SEPARATIONS = ("large", "small")


def _col(cat, name):
    a = np.asarray(cat[name])
    return a.astype(str) if a.dtype.kind in ("S", "O", "U") else a


def quad_over_double_of(cat):
    """The ``quad_over_double`` rule the catalogue was classified with (False, the
    paper's rule, when its settings are not recorded).  ``read_catalog`` gives the
    settings attribute as a dict; a JSON string is accepted too."""
    d = getattr(cat, "meta", {}).get("settings")
    if isinstance(d, str):
        try:
            d = json.loads(d)
        except ValueError:
            return False
    return bool(d.get("quad_over_double", False)) if isinstance(d, dict) else False


#: The vetoes :func:`accepted` can switch off: the checks that reject an attempt before
#: its lens model (whose fit the catalogue records; a Case 3/4 double without point-like
#: red light among them, :class:`~chitah.method.checks.OneColour`) and the light limit
#: of the row; and "fifth_source", a veto removed on 2026-12-18 that catalogues made
#: before then carry.
ALLOWABLE = (*VETOES, "underluminous", "fifth_source")


def accepted(cat, chi2_quad=4.0, chi2_double=1.0, *, quad_over_double=None, allow=()):
    """Kind and lens decision of every catalogue row at the given thresholds.

    The vectorised form of :func:`chitah.method.decision.decide`, on the recorded chi2,
    kind and status of both attempts (a vetoed attempt keeps its fit); ``quad_over_double``
    defaults to the rule recorded in the catalogue's settings.

    Parameters
    ----------
    cat : astropy.table.Table
        A catalogue (:func:`chitah.io.catalog.read_catalog`).
    chi2_quad, chi2_double : float
        The thresholds.
    quad_over_double : bool, optional
    allow : sequence of str
        Vetoes (statuses of :data:`ALLOWABLE`) to switch off: an attempt with that status
        is decided by its chi2 as if it were "ok".

    Returns
    -------
    kind : ndarray of str
        The accepted attempt's kind (``"none"`` when no attempt was fitted).
    is_lens : ndarray of bool
    take2 : ndarray of bool
        Where the accepted attempt is the second.
    """
    bad = sorted(set(allow) - set(ALLOWABLE))
    if bad:
        raise ValueError(f"cannot switch off {bad}: the vetoes whose fit is recorded are "
                         f"{list(ALLOWABLE)}")
    if quad_over_double is None:
        quad_over_double = quad_over_double_of(cat)
    good = ("ok", *allow)
    out = []
    for k in (1, 2):
        kind, chi2, status = _col(cat, f"kind_{k}"), _col(cat, f"chi2_{k}"), \
            _col(cat, f"status_{k}")
        th = np.where(kind == "quad", chi2_quad, chi2_double)
        ok = np.isin(status, good) & np.isfinite(chi2)
        lens = ok & (chi2 < th)
        score = np.where(ok, chi2 / th, np.inf)
        out.append((kind, lens, score, status != ""))
    (k1, l1, s1, _), (k2, l2, s2, ran2) = out
    take2 = ran2 & ~l1 & (l2 | (s2 < s1))
    if quad_over_double:
        take2 |= ran2 & l1 & l2 & (k1 == "double") & (k2 == "quad")
    kind = np.where(take2, k2, k1)
    is_lens = np.where(take2, l2, l1)
    if "status" in cat.colnames and "underluminous" not in allow:
        is_lens &= _col(cat, "status") != "underluminous"
    return np.where(kind == "", "none", kind), is_lens, take2


def rates(truth, cat, kind, thresholds=DEFAULT_THRESHOLDS, *, other=None):
    """TPR and FPR of ``kind`` ("quad" or "double") against the threshold, per panel.

    Parameters
    ----------
    truth, cat : tables (astropy or structured), same row order
    kind : str
    thresholds : array_like
    other : float, optional
        Threshold of the other kind (default: 1 for doubles, 4 for quads).

    Returns
    -------
    dict
        ``{(group, sep): {"tpr": array, "fpr": array, "n_pos": int, "n_neg": int}}``.
    """
    ttype, group, sep = _col(truth, "type"), _col(truth, "group"), _col(truth, "sep")
    other_kind = "double" if kind == "quad" else "quad"
    other = (1.0 if kind == "quad" else 4.0) if other is None else other
    hits = []
    for t in thresholds:
        th = (t, other) if kind == "quad" else (other, t)
        k, lens, _ = accepted(cat, *th)
        hits.append(lens & (k == kind))
    hits = np.array(hits)
    out = {}
    for g in BRIGHTNESS_GROUPS:
        for s in SEPARATIONS:
            pos = (ttype == kind) & (group == g) & (sep == s)
            neg = (ttype == "dud") | ((ttype == other_kind) & (group == g) & (sep == s))
            out[(g, s)] = {
                "tpr": hits[:, pos].mean(axis=1) if pos.any() else np.full(len(hits), np.nan),
                "fpr": hits[:, neg].mean(axis=1) if neg.any() else np.full(len(hits), np.nan),
                "n_pos": int(pos.sum()), "n_neg": int(neg.sum())}
    return out


def tpr_vs_theta_e(truth, cat, kind, bins, chi2_quad=4.0, chi2_double=1.0):
    """TPR of ``kind`` in theta_e bins per brightness group, at the given thresholds."""
    ttype, group = _col(truth, "type"), _col(truth, "group")
    te = np.asarray(truth["theta_e"], dtype=float)
    k, lens, _ = accepted(cat, chi2_quad, chi2_double)
    hit = lens & (k == kind)
    out = {}
    for g in BRIGHTNESS_GROUPS:
        sel = (ttype == kind) & (group == g)
        idx = np.digitize(te[sel], bins) - 1
        n = np.bincount(idx, minlength=len(bins) - 1)[: len(bins) - 1]
        h = np.bincount(idx, weights=hit[sel], minlength=len(bins) - 1)[: len(bins) - 1]
        out[g] = {"n": n.astype(int), "tpr": np.where(n > 0, h / np.maximum(n, 1), np.nan)}
    return out


def diagnose(truth, cat, *, chi2_quad=4.0, chi2_double=1.0, match=0.2):
    """Which stage went wrong for every mock lens that is not found (paper Fig. 6).

    The attempt examined is the one of the true colour hypothesis (attempt 1 for Cases
    1/2, attempt 2 for Cases 3/4).  Stages, in the order they are tested: ``status`` (no
    fit was possible), ``case`` (the wrong case of Table 1), ``kind`` (quad taken for
    double or back), ``positions`` (a true image with no fitted point source within
    ``match`` arcsec), ``centre`` (lens-light centroid off by more than ``match``),
    ``model`` (all of that right, chi^2 still above the threshold).  Found lenses get
    ``found``, duds ``dud``.  Positions and centre are those of the accepted attempt
    when it is the examined one, else of the catalogue row (the accepted attempt).

    Returns
    -------
    ndarray of str
    """
    ttype = _col(truth, "type")
    k, lens, _ = accepted(cat, chi2_quad, chi2_double)
    out = np.full(ttype.size, "dud", dtype="U10")
    expected = np.asarray(truth["expected_case"])
    for i in np.flatnonzero(ttype != "dud"):
        if lens[i] and k[i] == ttype[i]:
            out[i] = "found"
            continue
        a = 1 if expected[i] in (1, 2) else 2
        status, case, kind = (str(cat[f"{f}_{a}"][i]) if f != "case" else int(cat[f"case_{a}"][i])
                              for f in ("status", "case", "kind"))
        n = int(truth["n_images"][i])
        tx = np.asarray(truth["img_x"][i])[:n]
        ty = np.asarray(truth["img_y"][i])[:n]
        fx, fy = np.asarray(cat["img_x"][i]), np.asarray(cat["img_y"][i])
        d = np.hypot(tx[:, None] - fx[None], ty[:, None] - fy[None]).min(axis=1) \
            if np.isfinite(fx).any() else np.full(n, np.inf)
        dc = np.hypot(cat["light_x"][i] - truth["light_x"][i], cat["light_y"][i]
                      - truth["light_y"][i])
        if status != "ok":
            out[i] = "status"
        elif case != expected[i]:
            out[i] = "case"
        elif kind != ttype[i]:
            out[i] = "kind"
        elif np.any(d > match):
            out[i] = "positions"
        elif not dc <= match:
            out[i] = "centre"
        else:
            out[i] = "model"
    return out


def right_model(truth, cat, *, theta_tol=0.3, centre_tol=0.3):
    """Which mock lenses are found, at the default thresholds, with their own lens model.

    A lens counts in the TPR when it is accepted as its kind, whatever the model: a quad
    of spurious sources about a lens mock is "found" too.  This asks also that the fitted
    circularised Einstein radius (``theta_e_circ``, else ``theta_e``) is within
    ``theta_tol`` of the truth's (relative; ``sqrt(q) theta_e`` where the truth has the
    mass's ``q``: the semi-major ``theta_e`` trades against ``q`` and an unmodelled shear,
    the equal-area radius does not) and the mass centre within ``centre_tol`` arcsec.

    Parameters
    ----------
    truth, cat : tables, same row order
        The truth needs ``theta_e``, ``mass_x``, ``mass_y`` (arcsec); the catalogue
        ``mass_x``, ``mass_y`` and ``theta_e_circ`` or ``theta_e`` (arcsec).
    theta_tol : float
        Largest relative error of the Einstein radius.
    centre_tol : float
        Largest offset of the mass centre (arcsec).

    Returns
    -------
    ndarray of bool or None
        Per row; None where a column is missing.
    """
    names = set(getattr(cat, "colnames", None) or cat.dtype.names)
    tnames = set(getattr(truth, "colnames", None) or truth.dtype.names)
    if not {"mass_x", "mass_y"} <= names or not {"mass_x", "mass_y", "theta_e"} <= tnames:
        return None
    k, lens, _ = accepted(cat)
    theta = np.asarray(cat["theta_e_circ" if "theta_e_circ" in names else "theta_e"], float)
    true = np.asarray(truth["theta_e"], float)
    if "q" in tnames:  # both circularised: sqrt(q) theta_e (the mass's axis ratio q)
        true = true * np.sqrt(np.asarray(truth["q"], float))
    off = np.hypot(np.asarray(cat["mass_x"], float) - np.asarray(truth["mass_x"], float),
                   np.asarray(cat["mass_y"], float) - np.asarray(truth["mass_y"], float))
    with np.errstate(invalid="ignore", divide="ignore"):
        close = (np.abs(theta / true - 1.0) < theta_tol) & (off < centre_tol)
    return lens & (k == _col(truth, "type")) & close


def _at(thresholds, curve, t):
    return float(curve[int(np.argmin(np.abs(np.asarray(thresholds) - t)))])


def evaluate(truth, cat, *, thresholds=DEFAULT_THRESHOLDS, theta_bins=None):
    """Every number of the study: ROC curves, marked points, TPR vs theta_e, diagnoses.

    Returns
    -------
    dict
        JSON-serialisable: ``thresholds``; ``roc[kind][group][sep]`` with ``tpr``,
        ``fpr``, ``n_pos``, ``n_neg`` and ``marked`` (TPR/FPR at chi2_th = 1, 4, 7);
        ``tpr_theta_e[kind][group]``; ``headline`` (the paper's quoted numbers, with
        ``tpr_right_model``, :func:`right_model`, where the tables have the columns);
        ``failures`` (counts per stage and kind) and ``false_positives`` per dud kind.
    """
    from ..io.files import check_columns

    check_columns(truth, TRUTH_COLUMNS, "truth table")
    theta_bins = np.arange(0.3, 2.51, 0.2) if theta_bins is None else theta_bins
    res = {"thresholds": np.asarray(thresholds).tolist(), "roc": {}, "tpr_theta_e": {},
           "theta_bins": np.asarray(theta_bins).tolist()}
    for kind in ("quad", "double"):
        r = rates(truth, cat, kind, thresholds)
        res["roc"][kind] = {}
        for (g, s), v in r.items():
            marked = {str(m): {"tpr": _at(thresholds, v["tpr"], m),
                               "fpr": _at(thresholds, v["fpr"], m)} for m in MARKED}
            res["roc"][kind].setdefault(g, {})[s] = {
                "tpr": v["tpr"].tolist(), "fpr": v["fpr"].tolist(), "n_pos": v["n_pos"],
                "n_neg": v["n_neg"], "marked": marked}
        t = tpr_vs_theta_e(truth, cat, kind, theta_bins)
        res["tpr_theta_e"][kind] = {g: {"n": v["n"].tolist(), "tpr": v["tpr"].tolist()}
                                    for g, v in t.items()}
    q = res["roc"]["quad"]["bright"]["large"]["marked"]["4.0"]
    d = res["roc"]["double"]["bright"]["large"]["marked"]["1.0"]
    res["headline"] = {"quad_bright_large_chi2_4": q, "double_bright_large_chi2_1": d}
    right = right_model(truth, cat)
    if right is not None:  # the fraction of each panel's lenses found with their own model
        ttype, group, sep = _col(truth, "type"), _col(truth, "group"), _col(truth, "sep")
        for kind, key in (("quad", "quad_bright_large_chi2_4"),
                          ("double", "double_bright_large_chi2_1")):
            pos = (ttype == kind) & (group == "bright") & (sep == "large")
            res["headline"][key]["tpr_right_model"] = \
                float(right[pos].mean()) if pos.any() else float("nan")
    stage = diagnose(truth, cat)
    ttype = _col(truth, "type")
    res["failures"] = {kind: {s: int(np.sum((stage == s) & (ttype == kind)))
                              for s in ("found", "status", "case", "kind", "positions",
                                        "centre", "model")} for kind in ("quad", "double")}
    k, lens, _ = accepted(cat)
    dk = _col(truth, "dud_kind")
    res["false_positives"] = {
        d: {"n": int(np.sum(dk == d)), "as_quad": int(np.sum((dk == d) & lens & (k == "quad"))),
            "as_double": int(np.sum((dk == d) & lens & (k == "double")))}
        for d in sorted(set(dk[ttype == "dud"]))}
    return res
