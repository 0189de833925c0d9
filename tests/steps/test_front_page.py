"""The sections of the report's front page and the labels of its figures
(chitah.steps.report), without Snakemake."""

import html
import json

import numpy as np
from astropy.table import Table

from chitah.steps.report import (
    candidates_section,
    figure_labels,
    figure_subcategory,
    item_link,
    summary_section,
    write_candidate_index,
)


def _entries():
    return [
        {"id": "t0-1", "figure": "results/r/figures/t0-1.png", "kind": "quad", "chi2": 0.36,
         "theta_e": 1.2, "tile": "t0", "flags": ["refit_at_model"],
         "truth": {"type": "quad", "id": "inj1"}},
        {"id": "t0-2", "figure": "results/r/figures/t0-2.png", "kind": "double",
         "chi2": 5.24e-8, "theta_e": 2.5, "tile": "t0", "flags": ["at_bound"],
         "truth": {"type": "dud", "id": "inj9"}},
        {"id": "t1-3", "figure": "results/r/figures/t1-3.png", "kind": "double", "chi2": 0.002,
         "theta_e": np.nan, "tile": "t1", "flags": [], "truth": {"type": "", "id": ""}},
        {"id": "t1-4", "figure": "results/r/figures/t1-4.png", "kind": "double", "chi2": 0.5,
         "theta_e": 1.0, "tile": "t1", "flags": [], "truth": {"type": "", "id": ""}},
    ]


def test_the_candidates_section_lists_each_kind_by_chi2(tmp_path):
    candidates_section(_entries(), tmp_path / "c.html", release="r",
                       chi2_png="results/r/chi2.png")
    text = (tmp_path / "c.html").read_text()
    assert "Candidates of release r" in text and 'data-kind="quad"' in text
    assert "5.24e-08" in text and "0.00" not in text.replace("0.002", "")  # 3 s.f., no 0.00
    # doubles by chi^2: t0-2 (5e-8), t1-3 (0.002), t1-4 (0.5)
    doubles = text[text.index('data-kind="double"'):]
    assert doubles.index(">t0-2<") < doubles.index(">t1-3<") < doubles.index(">t1-4<")
    assert 'class="warning" title="the mass model' in text  # a doubtful flag in red
    assert 'class="note" title="point sources restarted' in text
    assert "injected quad" in text and "false: a look-alike" in text


def test_links_open_report_items_and_escape_what_they_name():
    a = item_link('results/r/figures/a"b%2F.png', "<id>")
    assert "&lt;id&gt;" in a and 'a"b' not in a
    js = html.unescape(a.split('onclick="')[1].split('"')[0])
    assert js.startswith('var p = "results/r/figures/a\\"b%2F.png";')
    assert "content: 'img'" in js  # a figure is shown in the page
    assert "showResultInfo" in item_link("results/r/summary.json", "summary")


def test_the_figures_are_labelled_by_rank_without_two_valued_columns(tmp_path):
    write_candidate_index(_entries(), tmp_path / "index.json")
    index = json.loads((tmp_path / "index.json").read_text())["candidates"]
    assert [(e["id"], e["rank"]) for e in index] == [("t0-2", 1), ("t1-3", 2), ("t1-4", 3),
                                                   ("t0-1", 1)]
    labels = {s: figure_labels(tmp_path / "index.json", s) for s in ("t0-1", "t0-2", "t1-3")}
    assert labels["t0-2"] == {"rank": "001", "candidate": "t0-2", "chi2": "5.24e-08",
                              "theta_E": '2.50"', "truth": "false: a look-alike (inj9)"}
    assert labels["t0-1"]["truth"] == "injected quad (inj1)" and labels["t1-3"]["theta_E"] == ""
    assert figure_subcategory(tmp_path / "index.json", "t1-3", "r") == "r: doubles"


def test_the_summary_section_says_what_ran_and_the_funnel(tmp_path):
    cat = Table({"id": ["a"], "kind": ["quad"], "is_lens": [True]})
    cat.meta.update({"release": "r", "blue_band": "g", "red_band": "z",
                     "chitah_version": "9.9", "settings_hash": "abc",
                     "settings": {"chi2_quad": 3.0, "chi2_double": 1.0, "q_min": 0.3},
                     "inputs": {"t0_g.fits": "x", "t0_z.fits": "x", "t0_z_var.fits": "x",
                                "t1_g.fits": "x", "t1_z.fits": "x"},
                     "config": {"releases": {"r": {"path": "data/r", "zeropoint": {"g": 30}}},
                                "classify": {"preset": "default", "chi2_quad": 3.0,
                                             "q_min": 0.3},
                                "preselect": {"mag_max": 23.0}}})
    s = {"n_objects": 10, "quad_candidates": 1, "double_candidates": 0, "area_deg2": 0.5,
         "candidates_per_deg2": 2.0, "failed_tiles": [{"tile": "t2", "step": "psf",
                                                        "reason": "too few stars"}],
         "funnel": {"detected": 100, "after magnitude": 40, "cut out": 12, "candidates": 1}}
    summary_section(s, cat, tmp_path / "s.html", release="r",
                    links={"the funnel": "results/r/funnel.png"})
    text = (tmp_path / "s.html").read_text()
    for words in ("Release r", "1 lens candidates", "2: t0, t1", "data/r",
                  "galaxy magnitude 16 to 23", "quads 3", "q_min = 0.3", "version 9.9",
                  "Tile t2 failed at psf: too few stars", ">the funnel</a>"):
        assert words in text, words
    assert "chi2_quad = " not in text  # the thresholds are said once
    assert '<td class="n">100</td><td class="n"></td>' in text  # detected, nothing lost yet
    assert '<td class="n">40</td><td class="n">60</td>' in text
    assert "Simulated release" not in text and "Where the injected" not in text
