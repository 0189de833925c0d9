"""The catalogue's columns (chitah.columns) and the table of docs/formats.md."""

from pathlib import Path

import numpy as np

from chitah.columns import COLUMNS, FLAGS, columns_markdown, empty_rows

DOC = Path(__file__).resolve().parents[1] / "docs" / "formats.md"


def test_the_documented_columns_are_the_generated_ones():
    text = DOC.read_text()
    start = text.index("<!-- columns: generated")
    table = text[text.index("\n", start) + 1:text.index("<!-- end columns -->")]
    assert table == columns_markdown(), "run `python -m chitah.columns` into docs/formats.md"


def test_every_column_is_listed_once_with_its_flags():
    names = [c[0] for c in COLUMNS]
    assert len(names) == len(set(names))
    md = columns_markdown()
    assert all(f"| `{n}` |" in md for n in names)
    assert all(f"{v}={k}" in md for k, v in FLAGS.items())
    rows = empty_rows(2)
    assert np.all(np.isnan(rows["chi2"])) and np.all(rows["kind"] == "none")
    assert np.all(np.isnan(rows["img_x"])) and rows["img_x"].shape == (2, 4)
