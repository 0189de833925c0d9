"""The HTML report of the demo run as a reader sees it, in a real headless browser (Debian's
chromium driven by playwright): it opens on the results, its candidate tables have a row
per candidate, and its figures load.  Skips without playwright or chromium (.ci/run
installs both; a plain pytest installs nothing)."""

import json
import os
import shutil

import pytest

try:
    from playwright.sync_api import sync_playwright
except ImportError:  # skipped below
    sync_playwright = None

#: chromium as Debian installs it, run without a sandbox, a GPU or any network of its own
CHROMIUM = shutil.which("chromium") or ("/usr/bin/chromium"
                                         if os.path.exists("/usr/bin/chromium") else None)
ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
        "--disable-background-networking", "--disable-component-update", "--disable-sync"]

# (marks, not a fixture's skip: a skip must come before the demo run the report needs)
pytestmark = [
    pytest.mark.slow,
    pytest.mark.skipif(sync_playwright is None, reason=(
        "the report test needs the playwright package (pip install playwright; .ci/run "
        "installs it; not `playwright install`: it uses Debian's chromium)")),
    pytest.mark.skipif(CHROMIUM is None, reason=(
        "the report test needs chromium (Debian: apt-get install chromium; .ci/run installs "
        "it when run as root)")),
]


@pytest.fixture(scope="module")
def browser():
    with sync_playwright() as p:
        b = p.chromium.launch(executable_path=CHROMIUM, args=ARGS)
        yield b
        b.close()


@pytest.fixture
def page(browser, demo_report):
    pg = browser.new_page(viewport={"width": 1400, "height": 1000})
    errors = []
    pg.on("pageerror", errors.append)
    pg.goto(demo_report.as_uri())
    pg.wait_for_selector(".chitah-front", timeout=60000)
    yield pg
    pg.close()
    assert not errors, errors


def _summary(demo_report):
    return json.loads((demo_report.parent / "results/demo/summary.json").read_text())


def test_the_report_opens_on_what_ran_and_the_funnel(page, demo_report):
    s = _summary(demo_report)
    heading = page.get_by_role("heading", name="Release demo", exact=True)
    box = heading.bounding_box()
    assert box is not None and 0 <= box["y"] < 1000  # on the first screen, not cut off
    text = page.inner_text("body")
    for words in ("chitah: lensed-quasar candidates", "What ran, on what", "demo00", "demo01",
                  "preset default", "Loss funnel", "detected (red-band segmentation)",
                  f"{s['recovered']} of {s['injected_lenses']} injected lenses found",
                  f"{s['false_candidates']} false candidates"):
        assert words in text, words
    funnel = page.locator("table.chitah-funnel tr")
    assert funnel.count() == len(s["funnel"]) + 1
    assert f"{s['funnel']['detected']:,}" in funnel.nth(1).inner_text()


def test_the_candidate_tables_have_a_row_per_candidate(page, demo_report):
    s = _summary(demo_report)
    rows = {k: page.locator(f'table.chitah-candidates[data-kind="{k}"] tr:has(td)')
            for k in ("quad", "double")}
    assert rows["quad"].count() == s["quad_candidates"]
    assert rows["double"].count() == s["double_candidates"]
    assert s["quad_candidates"] + s["double_candidates"] > 0
    truth = [r.inner_text() for k in rows for r in rows[k].all()]
    assert sum("false" in t for t in truth) == s["false_candidates"]
    assert sum("injected" in t for t in truth) == len(truth) - s["false_candidates"]


def test_the_figures_load(page):
    # the galleries on the front page
    sizes = page.eval_on_selector_all(".chitah-front img", "els => els.map(e => e.naturalWidth)")
    assert sizes and all(w > 0 for w in sizes)
    # an id opens its figure
    link = page.locator("table.chitah-candidates a").first
    name = link.inner_text()
    link.click()
    figure = page.locator('img[src^="data:image/png"]').last
    figure.wait_for(timeout=10000)
    assert page.evaluate("e => e.naturalWidth", figure.element_handle()) == 1400
    assert name in page.inner_text("body")  # its labels in the side panel
    # the report's own table of the figures, by release and kind, labelled
    page.goto(page.url)
    page.wait_for_selector(".chitah-front")
    page.get_by_text("Candidates", exact=True).first.click()
    page.get_by_text("demo: doubles", exact=True).or_(
        page.get_by_text("demo: quads", exact=True)).first.click()
    header = page.locator("th").all_inner_texts()
    assert {"RANK", "CANDIDATE", "CHI2", "THETA_E", "TRUTH"} <= {h.strip().upper()
                                                                 for h in header}
