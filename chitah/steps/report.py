"""The front page of the workflow's HTML report (``snakemake --report report.html``).

``workflow/report/workflow.rst`` is the page the report opens on; for every release it
takes in two HTML sections written next to the results:

* :func:`summary_section` (rule ``summary``): what ran and on what (the release, its tiles
  and area, the bands, the preselection cuts, the classification settings), the result in a
  sentence (for a simulated release: injected lenses found, false candidates), the loss
  funnel and, with a truth table, where the injected objects were lost;
* :func:`candidates_section` (rule ``gallery``): the galleries, and a table of the
  candidates of each kind by chi^2 (truth, warning flags) whose ids open each figure.

:func:`write_candidate_index` records the candidates drawn (id, figure, kind, chi^2...) for
the report's table of figures (:func:`figure_labels`, :func:`figure_subcategory`).

Links open the report's own items: the report keeps every item in the page's ``results``
object (by path) and shows one with ``app.setView`` -- what its own result buttons do.
"""

from __future__ import annotations

import base64
import functools
import html
import json
import os
from pathlib import Path

import numpy as np

from .. import __version__
from ..io.files import write_json, write_text

__all__ = ["candidates_section", "figure_labels", "figure_subcategory", "item_link",
           "summary_section", "write_candidate_index"]

#: The steps of the loss funnel (:func:`chitah.survey.funnel.release_funnel`) in words.
FUNNEL_WORDS = {
    "detected": "detected (red-band segmentation)",
    "after magnitude": "galaxy magnitude {mag_min:g} to {mag_max:g}",
    "after masked": "not masked",
    "after colour": "galaxy colour {colour_min:g} to {colour_max:g}, or two colours",
    "after extended": "extended (spread above {spread_min:g})",
    "after duplicate": "not a second detection of one object",
    "cut out": "cut out (the preselected objects)",
    "in release catalogue": "in the release catalogue (each sky object once)",
    "classified": "classified (a lens model was fitted)",
    "candidates": "lens candidates",
}

#: Where an injected object was lost (:data:`chitah.survey.funnel.STAGES`) in words.
STAGE_WORDS = {"tile failed": "its tile failed (see failed tiles)",
               "not detected": "not detected", "magnitude": "cut: galaxy magnitude",
               "masked": "cut: masked", "colour": "cut: galaxy colour",
               "extended": "cut: not extended", "duplicate": "cut: duplicate",
               "not classified": "cut out, not classified",
               "rejected": "classified, not a lens", "candidate": "found: a candidate"}

_STYLE = """<style>
/* the report's front page: its description column widened for the tables (it is 32rem),
   the page from its top (the report centres it, cutting off the top of a long one), the
   rule graph below when it does not fit beside */
.max-w-lg:has(.chitah-front) { max-width: 64rem; }
.items-center:has(.chitah-front) { align-items: flex-start; justify-content: flex-start; }
.items-start:has(.chitah-front) { flex-wrap: wrap; }
.chitah-front { font-size: 14px; line-height: 1.45; margin-bottom: 1.5em; }
.chitah-front h2 { font-size: 1.35em; font-weight: 700; margin: 0.8em 0 0.3em; }
.chitah-front h3 { font-size: 1.1em; font-weight: 700; margin: 1em 0 0.3em; }
.chitah-front p { margin: 0.3em 0; }
.chitah-front table { border-collapse: collapse; margin: 0.3em 0 0.8em; width: auto; }
.chitah-front code::before, .chitah-front code::after { content: none; }
.chitah-front th, .chitah-front td { border-bottom: 1px solid #ddd; padding: 2px 8px;
  text-align: left; vertical-align: top; }
.chitah-front th { background: #f1f3f5; font-weight: 600; }
.chitah-front td.n { text-align: right; font-variant-numeric: tabular-nums; }
.chitah-front a { color: #0b57d0; text-decoration: underline; cursor: pointer; }
.chitah-front .injected { color: #1a7f37; font-weight: 600; }
.chitah-front .false { color: #c62828; font-weight: 600; }
.chitah-front .warning { color: #c62828; font-weight: 600; }
.chitah-front .note { color: #666; }
.chitah-front img.gallery { max-width: 100%; border: 1px solid #ccc; margin: 0.3em 0; }
</style>
"""


def item_link(path, text):
    """An ``<a>`` that shows the report item of ``path`` (an output marked for the report,
    as the workflow names it): a figure in the page, anything else in the side panel."""
    p = json.dumps(str(path))
    if str(path).lower().endswith((".png", ".jpg", ".jpeg", ".svg")):
        show = ("app.setView({navbarMode: 'resultinfo', resultPath: p, content: 'img', "
                "contentPath: results[p].data_uri})")
    else:
        show = "app.showResultInfo(p)"
    js = f"var p = {p}; if (window.results && results[p]) {{ {show}; }} return false;"
    return (f'<a href="#" data-item="{html.escape(str(path))}" onclick="{html.escape(js)}">'
            f"{html.escape(str(text))}</a>")


def _sig(v):
    """Three significant figures, without an exponent from 1,000 up."""
    v = float(v)
    return f"{v:,.0f}" if abs(v) >= 1000 else f"{v:.3g}"


def summary_section(summary, catalogue, out, *, release, links=None):
    """Write the front-page section of a release (HTML): what ran, the result, the funnel.

    Parameters
    ----------
    summary : dict
        The release summary (:func:`chitah.steps.release.summarize_release`).
    catalogue : astropy.table.Table
        The release catalogue (its ``meta``: configuration, settings, inputs).
    out : path
    release : str
    links : dict, optional
        ``{words: path}`` of the release's report items to link to.
    """
    from ..survey.preselect import DEFAULT_CUTS

    meta = catalogue.meta
    config = meta.get("config") or {}
    if isinstance(config, str):
        config = json.loads(config)
    rel = (config.get("releases") or {}).get(release, {}) or {}
    cuts = {**DEFAULT_CUTS, **(config.get("preselect") or {})}
    h = [_STYLE, f'<section class="chitah-front" data-release="{html.escape(release)}">',
         f"<h2>Release {html.escape(release)}</h2>"]
    s = summary
    n_c = s.get("quad_candidates", 0) + s.get("double_candidates", 0)
    area = s.get("area_deg2") or 0.0
    tiles = _tiles(meta)
    lead = (f"<b>{n_c} lens candidates</b>: {s.get('quad_candidates', 0)} quads and "
            f"{s.get('double_candidates', 0)} doubles, of {s.get('n_objects', 0):,} objects "
            f"classified on {area:.4g} deg&sup2; ({len(tiles)} tiles)")
    if s.get("candidates_per_deg2"):
        lead += f", {_sig(s['candidates_per_deg2'])} per deg&sup2;"
    h.append(f"<p>{lead}.</p>")
    if "injected_lenses" in s:
        dud = (s.get("lost_at", {}).get("dud") or {}).get("candidate", 0)
        h.append(f'<p>Simulated release: <span class="injected">{s["recovered"]} of '
                 f'{s["injected_lenses"]} injected lenses found</span> '
                 f'({s.get("recovered_quads", 0)} quads, {s.get("recovered_doubles", 0)} '
                 f'doubles); <span class="false">{s["false_candidates"]} false '
                 f'candidates</span> ({dud} on injected look-alikes, '
                 f'{s["false_candidates"] - dud} on field objects'
                 + (f", {_sig(s['false_per_deg2'])} per deg&sup2;" if s.get("false_per_deg2")
                    else "") + ").</p>")
    for t in s.get("failed_tiles", []):
        h.append(f'<p class="warning">Tile {html.escape(str(t["tile"]))} failed at '
                 f'{html.escape(str(t["step"]))}: {html.escape(str(t["reason"]))} (its objects '
                 "are missing).</p>")
    h.append("<h3>What ran, on what</h3>")
    blue, red = meta.get("blue_band", "blue"), meta.get("red_band", "red")
    zp = rel.get("zeropoint") or {}
    where = html.escape(str(rel.get("path", "")))
    kind = "simulated (the embedded demo, chitah.sim.demo)" if rel.get("simulate") else \
        "survey images"
    rows = [("release", f"{html.escape(release)}: {kind}, folder <code>{where}</code>"),
            ("tiles", f"{len(tiles)}: " + ", ".join(html.escape(t) for t in tiles[:12])
             + (f", ... ({len(tiles) - 12} more)" if len(tiles) > 12 else "")
             + f"; {area:.4g} deg&sup2; (overlaps once)"
             + (f"; {len(s.get('failed_tiles', []))} failed" if s.get("failed_tiles") else "")),
            ("bands", f"blue {html.escape(str(blue))}, red {html.escape(str(red))}"
             + (f" (zeropoints {zp.get(blue, '?')}, {zp.get(red, '?')})" if zp else "")),
            ("preselection", f"galaxy magnitude {cuts['mag_min']:g} to {cuts['mag_max']:g}, "
             f"colour {cuts['colour_min']:g} to {cuts['colour_max']:g} (or two colours), "
             f"extended (spread above {cuts['spread_min']:g})"),
            ("classification", _settings_words(meta, config)),
            ("chitah", f"version {html.escape(str(meta.get('chitah_version', __version__)))}"
             f"; settings {html.escape(str(meta.get('settings_hash', '')))}")]
    h.append("<table>" + "".join(f"<tr><th>{k}</th><td>{v}</td></tr>" for k, v in rows)
             + "</table>")
    h.append("<h3>Loss funnel: objects left after each step</h3>")
    h.append(_funnel_table(s.get("funnel", {}), cuts))
    if s.get("lost_at"):
        h.append("<h3>Where the injected objects ended</h3>")
        h.append(_fates_table(s["lost_at"]))
    if links:
        h.append("<p>" + " &middot; ".join(item_link(p, w) for w, p in links.items()) + "</p>")
    h.append("</section>")
    write_text("\n".join(h) + "\n", out)


def _tiles(meta):
    """The tiles of a release catalogue (from its inputs' names, ``{tile}_{band}.fits``)."""
    inputs = meta.get("inputs") or {}
    if isinstance(inputs, str):
        inputs = json.loads(inputs)
    bands = {b for b in (meta.get("blue_band"), meta.get("red_band")) if b}
    out = set()
    for name in inputs:  # (noise and mask files are {tile}_{band}_var.fits ...: not a band)
        stem, ext = os.path.splitext(os.path.basename(name))
        tile, _, band = stem.rpartition("_")
        if ext == ".fits" and tile and (not bands or band in bands):
            out.add(tile)
    return sorted(out)


def _settings_words(meta, config):
    from ..method.settings import Settings

    block = dict(config.get("classify") or {})
    preset = block.get("preset", "default")
    used = meta.get("settings") or {}
    if isinstance(used, str):
        used = json.loads(used)
    base = (Settings.paper() if preset == "paper" else Settings()).to_dict()
    changed = {k: v for k, v in used.items() if k in base and base[k] != v}
    words = {"default": "default (the recommended method)",
             "paper": "paper (Chan et al. 2015 as published)"}.get(preset, preset)
    th = (f"&chi;&sup2; thresholds: quads {used.get('chi2_quad', '?'):g}, doubles "
          f"{used.get('chi2_double', '?'):g}" if used else "")
    other = {k: v for k, v in changed.items() if k not in ("chi2_quad", "chi2_double")}
    return (f"preset {html.escape(words)}; {th}"
            + ("; changed from the preset: " + ", ".join(
                f"{html.escape(k)} = {html.escape(str(v))}" for k, v in other.items())
               if other else "; nothing else changed from the preset"))


def _funnel_table(funnel, cuts):
    rows, prev = [], None
    for k, v in funnel.items():
        words = FUNNEL_WORDS.get(k, k)
        try:
            words = words.format(**cuts)
        except (KeyError, IndexError, ValueError):
            pass
        lost = "" if prev is None else f"{prev - v:,}"
        rows.append(f'<tr><td>{html.escape(words)}</td><td class="n">{v:,}</td>'
                    f'<td class="n">{lost}</td></tr>')
        prev = v
    return ('<table class="chitah-funnel"><tr><th>step</th><th>objects left</th>'
            "<th>lost at this step</th></tr>" + "".join(rows) + "</table>")


def _fates_table(lost_at):
    from ..survey.funnel import STAGES

    kinds = [k for k in ("quad", "double", "dud") if k in lost_at]
    names = {"quad": "quads", "double": "doubles", "dud": "look-alikes"}
    head = "".join(f"<th>injected {names[k]} ({sum(lost_at[k].values())})</th>"
                   for k in kinds)
    rows = []
    for st in STAGES:
        counts = [lost_at[k].get(st, 0) for k in kinds]
        if not any(counts):
            continue
        rows.append(f"<tr><td>{html.escape(STAGE_WORDS.get(st, st))}</td>"
                    + "".join(f'<td class="n">{c}</td>' for c in counts) + "</tr>")
    return f"<table><tr><th>ended</th>{head}</tr>" + "".join(rows) + "</table>"


def write_candidate_index(entries, out):
    """Record the candidates drawn (``entries``: dicts of ``id``, ``figure``, ``kind``,
    ``chi2``, ``theta_e``, ``tile``, ``flags``, ``truth``), ranked by chi^2 in their kind,
    as JSON: what the report's table of figures is labelled with."""
    by_kind = {}
    for e in sorted(entries, key=lambda e: (e["kind"], _chi2_key(e["chi2"]), e["id"])):
        e = {**e, "rank": len(by_kind.setdefault(e["kind"], [])) + 1}
        by_kind[e["kind"]].append(e)
    write_json({"candidates": [e for k in sorted(by_kind) for e in by_kind[k]]}, out)


def _chi2_key(v):
    v = float(v)
    return v if np.isfinite(v) else np.inf


def candidates_section(entries, out, *, release, sheets=None, chi2_png=None):
    """Write the front-page section of a release's candidates (HTML): the galleries
    (``sheets``: {kind: path}, embedded) and a table per kind by chi^2 whose ids open each
    figure; the truth and the flags (warnings in red)."""
    from ..evaluation.figures import FLAG_NOTES, format_chi2

    h = [_STYLE, f'<section class="chitah-front" data-release="{html.escape(release)}">',
         f"<h2>Candidates of release {html.escape(release)}</h2>"]
    links = [item_link(p, f"{k} gallery") for k, p in (sheets or {}).items()]
    if chi2_png:
        links.append(item_link(chi2_png, "\u03c7\u00b2 of every fit"))
    h.append("<p>Click a candidate for its figure. " + " &middot; ".join(links) + "</p>")
    truth = any(e.get("truth") is not None for e in entries)
    for kind in ("quad", "double"):
        rows = sorted((e for e in entries if e["kind"] == kind),
                      key=lambda e: (_chi2_key(e["chi2"]), e["id"]))
        h.append(f"<h3>{len(rows)} {kind} candidates, by &chi;&sup2;</h3>")
        if not rows:
            h.append(f"<p>No {kind} candidates.</p>")
        else:
            head = ["#", "candidate", "&chi;&sup2;", "&theta;<sub>E</sub> (&Prime;)", "tile"] \
                + (["truth"] if truth else []) + ["flags"]
            body = []
            for k, e in enumerate(rows, 1):
                cells = [f'<td class="n">{k}</td>', f"<td>{item_link(e['figure'], e['id'])}</td>",
                         f'<td class="n">{html.escape(format_chi2(e["chi2"]))}</td>',
                         f'<td class="n">{_num(e.get("theta_e"), "{:.2f}")}</td>',
                         f"<td>{html.escape(str(e.get('tile', '')))}</td>"]
                if truth:
                    cells.append(f"<td>{_truth_cell(e.get('truth'))}</td>")
                cells.append(f"<td>{_flags_cell(e.get('flags', []), FLAG_NOTES)}</td>")
                body.append("<tr>" + "".join(cells) + "</tr>")
            h.append(f'<table class="chitah-candidates" data-kind="{kind}"><tr>'
                     + "".join(f"<th>{c}</th>" for c in head) + "</tr>" + "".join(body)
                     + "</table>")
        sheet = (sheets or {}).get(kind)
        if sheet and os.path.exists(sheet) and rows:
            data = base64.b64encode(Path(sheet).read_bytes()).decode()
            h.append(f'<img class="gallery" alt="{kind} gallery of release '
                     f'{html.escape(release)}" src="data:image/png;base64,{data}">')
    h.append("</section>")
    write_text("\n".join(h) + "\n", out)


def _num(v, fmt):
    try:
        v = float(v)
    except (TypeError, ValueError):
        return ""
    return fmt.format(v) if np.isfinite(v) else ""


def _truth_cell(t):
    if t is None:
        return ""
    if t.get("type") in ("quad", "double"):
        return (f'<span class="injected">injected {html.escape(t["type"])}</span> '
                f'<span class="note">{html.escape(t.get("id", ""))}</span>')
    if t.get("type") == "dud":
        return (f'<span class="false">false: a look-alike</span> '
                f'<span class="note">{html.escape(t.get("id", ""))}</span>')
    return '<span class="false">false</span>'


def _flags_cell(names, notes):
    out = []
    for n in names:
        warn, words = notes.get(n, (False, n))
        cls = "warning" if warn else "note"
        out.append(f'<span class="{cls}" title="{html.escape(words)}">{html.escape(n)}</span>')
    return ", ".join(out)


@functools.lru_cache(maxsize=16)
def _index(path, mtime):
    with open(path) as fh:
        return {Path(e["figure"]).stem: e for e in json.load(fh)["candidates"]}


def _entry(index_path, stem):
    path = str(index_path)
    return _index(path, os.path.getmtime(path)).get(str(stem))


def figure_labels(index_path, stem):
    """The labels of a candidate's figure in the report's table (rank by chi^2 in its kind,
    id, chi^2, theta_E, and the truth where there is one); ``stem`` is the figure's file
    name without ``.png``."""
    from ..evaluation.figures import format_chi2

    e = _entry(index_path, stem)
    if e is None:
        return {"candidate": str(stem)}
    out = {"rank": f"{e['rank']:03d}", "candidate": e["id"], "chi2": format_chi2(e["chi2"]),
           "theta_E": _num(e.get("theta_e"), '{:.2f}"')}
    t = e.get("truth")
    if t is not None:  # with the truth id: no two-valued column (the report would make
        # it a toggle and hide half the rows)
        out["truth"] = f"injected {t['type']} ({t['id']})" if t["type"] in ("quad", "double") \
            else (f"false: a look-alike ({t['id']})" if t["type"] == "dud" else "false")
    return out


def figure_subcategory(index_path, stem, release):
    """The report's subcategory of a candidate's figure: ``"<release>: quads"`` or
    ``"<release>: doubles"``."""
    e = _entry(index_path, stem)
    return f"{release}: {e['kind']}s" if e is not None else str(release)
