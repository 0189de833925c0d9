"""Files written atomically (to ``*.tmp``, then renamed, so that an interrupted step never
leaves a file that looks complete), and a user's external object catalogue."""

from __future__ import annotations

import hashlib
import json
import os
from pathlib import Path

import numpy as np
from astropy.io import fits
from astropy.table import Table

__all__ = ["CATALOGUE_COLUMNS", "check_columns", "read_catalogue", "read_truth", "sha256",
           "write_image", "write_json", "write_table"]


def _tmp(path):
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    return path.with_name(path.name + ".tmp")


def _replace(write, tmp, path):
    """``write(tmp)``, then ``tmp`` renamed to ``path``; on an error nothing is left."""
    try:
        write(tmp)
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)


def write_table(table, path):
    """Write an astropy Table as ECSV (or FITS by extension) atomically."""
    fmt = "fits" if str(path).endswith(".fits") else "ascii.ecsv"
    _replace(lambda tmp: table.write(tmp, format=fmt, overwrite=True), _tmp(path), path)


def write_json(obj, path):
    def write(tmp):
        with open(tmp, "w") as fh:
            json.dump(obj, fh, indent=1, default=float)

    _replace(write, _tmp(path), path)


def write_image(path, data, header=None, extra=None):
    """A FITS image (primary HDU) with optional extensions ``{name: array}``, atomically."""
    hdus = [fits.PrimaryHDU(np.asarray(data, dtype=np.float32), header=header)]
    for name, arr in (extra or {}).items():
        arr = np.asarray(arr)
        arr = arr if arr.dtype.kind in "iub" else arr.astype(np.float32)
        hdus.append(fits.ImageHDU(arr.astype(np.uint8) if arr.dtype.kind == "b" else arr,
                                  header=header, name=name))
    _replace(lambda tmp: fits.HDUList(hdus).writeto(tmp, overwrite=True), _tmp(path), path)


def sha256(path, chunk=1 << 20):
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        while b := fh.read(chunk):
            h.update(b)
    return h.hexdigest()


#: Columns an external catalogue must have (red-band magnitude ``mag``, AB).
CATALOGUE_COLUMNS = ("ra", "dec", "mag")


def read_catalogue(path):
    """A user's catalogue of objects to consider (FITS or ECSV) with ``ra``, ``dec``
    (deg) and ``mag`` (red band, AB); a missing or non-numeric column raises a
    ValueError naming the file and the column."""
    try:
        table = Table.read(path)
    except Exception as exc:  # astropy raises many kinds for a bad table
        raise ValueError(f"{path}: cannot read the catalogue ({exc})") from exc
    for name in CATALOGUE_COLUMNS:
        if name not in table.colnames:
            raise ValueError(f"{path}: the catalogue has no column {name!r} (needs "
                             f"{', '.join(CATALOGUE_COLUMNS)}; has {', '.join(table.colnames)})")
        if table[name].dtype.kind not in "iuf":
            raise ValueError(f"{path}: catalogue column {name!r} must be numeric, got "
                             f"{table[name].dtype}")
    out = Table({k: np.asarray(table[k], dtype=float) for k in CATALOGUE_COLUMNS})
    bad = ~(np.isfinite(out["ra"]) & np.isfinite(out["dec"]))
    if bad.any():
        raise ValueError(f"{path}: {int(bad.sum())} row(s) have no finite ra/dec (first: row "
                         f"{int(np.flatnonzero(bad)[0])})")
    return out


def check_columns(table, columns, what):
    """Raise a ValueError naming ``what`` (a file, or "truth table") and every one of
    ``columns`` that ``table`` lacks."""
    missing = [c for c in columns if c not in table.colnames]
    if missing:
        raise ValueError(f"{what}: no column(s) {', '.join(map(repr, missing))} (needs "
                         f"{', '.join(columns)}; has {', '.join(table.colnames) or 'none'})")


def read_truth(path, columns):
    """A truth table of injected or mock objects (ECSV or FITS) with at least ``columns``;
    an unreadable file or a missing column raises a ValueError naming the file and the
    column(s)."""
    try:
        table = Table.read(path)
    except Exception as exc:  # astropy raises many kinds for a bad table
        raise ValueError(f"{path}: cannot read the truth table ({exc})") from exc
    check_columns(table, columns, f"{path}: truth table")
    return table
