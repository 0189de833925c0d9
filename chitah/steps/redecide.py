"""Re-decide a catalogue at other thresholds or with vetoes off, without re-fitting.

Every row records the chi2, kind and status of both attempts, and a vetoed attempt keeps
its fit, so the decision of Section 4 (and the Case 3/4 retry's) can be made again
(:func:`chitah.evaluation.evaluate.accepted`).  Where the accepted attempt changes, the
row's other numbers (theta_e, positions, ...) are still those of the attempt first
accepted; the column ``attempt`` and the root attribute ``redecided`` say so.
"""

from __future__ import annotations

import json
import os
import shutil
from pathlib import Path
from types import SimpleNamespace

import h5py
import numpy as np
from astropy.table import Table

from ..columns import text_values
from ..evaluation.evaluate import accepted, quad_over_double_of
from ..io.catalog import CatalogError, describe_catalog, read_catalog_meta
from ..io.files import AtomicOutput, check_not_input

__all__ = ["redecide_catalogue"]


def redecide_catalogue(path, out_path, *, chi2_quad=None, chi2_double=None, allow=(),
                       chunk=100_000):
    """Write a copy of a catalogue with ``is_lens``, ``kind`` and ``attempt`` re-decided.

    Parameters
    ----------
    path : str or path-like
        A catalogue (per tile or per release; its ``/cutouts`` are copied as they are).
    out_path : str or path-like
        Where to write the copy (atomically; may not be ``path``).
    chi2_quad, chi2_double : float, optional
        Thresholds (default: those the catalogue was decided with).
    allow : sequence of str
        Vetoes to switch off (:data:`chitah.evaluation.evaluate.ALLOWABLE`).
    chunk : int
        Rows read and written at a time (memory stays ~ chunk rows).

    Returns
    -------
    dict
        Lenses before and after, per kind, and the rows whose decision changed.
    """
    path, out_path = Path(path), Path(out_path)
    if isinstance(chunk, bool) or not isinstance(chunk, int) or chunk < 1:
        raise ValueError(f"chunk must be a positive integer, got {chunk!r}")
    check_not_input(out_path, [path])
    meta = read_catalog_meta(path)
    q = float(chi2_quad if chi2_quad is not None else meta.get("chi2_quad", 4.0))
    d = float(chi2_double if chi2_double is not None else meta.get("chi2_double", 1.0))
    rule = quad_over_double_of(SimpleNamespace(meta=meta))
    counts = {"before": dict.fromkeys(("quad", "double"), 0),
              "after": dict.fromkeys(("quad", "double"), 0), "changed": []}
    with AtomicOutput(out_path) as out:
        out.reserve(os.path.getsize(path))  # h5py can crash on a write that fails
        shutil.copyfile(path, out.tmp)
        with h5py.File(out.tmp, "r+") as f:
            dset = f["candidates"]
            for start in range(0, dset.shape[0], chunk):
                rows = _read(dset, start, chunk, path)
                _redecide_rows(rows, q, d, rule, tuple(allow), counts)
                dset[start:start + chunk] = rows
            f.attrs["chi2_quad"], f.attrs["chi2_double"] = q, d
            f.attrs["redecided"] = json.dumps({"from": os.path.basename(path), "chi2_quad": q,
                                               "chi2_double": d, "allow": list(allow)})
            describe_catalog(f)  # the astropy header's meta: these attributes
    return counts


def _read(dset, start, chunk, path):
    """Rows ``start:start + chunk`` of the copy of ``path`` (a CatalogError naming
    ``path`` where HDF5 cannot read them)."""
    try:
        return dset[start:start + chunk]
    except (OSError, KeyError, RuntimeError) as exc:
        msg = (f"{path}: cannot read rows {start}:{start + chunk}, the file may be damaged "
               f"({exc})")
        raise CatalogError(msg) from exc


def _text(col):
    """A stored text column (variable-length UTF-8, or older files' bytes) as ``str``."""
    return np.asarray(text_values(col, "text"), dtype=str) if col.dtype.kind in "SO" \
        else col.astype(str)


def _redecide_rows(rows, q, d, rule, allow, counts):
    """Re-decide the stored rows ``rows`` (a structured array) in place; add to ``counts``."""
    names = ("kind_1", "chi2_1", "status_1", "kind_2", "chi2_2", "status_2", "status")
    cat = Table({n: _text(rows[n]) if rows[n].dtype.kind in "SU" else rows[n] for n in names})
    kind, is_lens, take2 = accepted(cat, q, d, quad_over_double=rule, allow=allow)
    before, old_kind = rows["is_lens"].astype(bool), _text(rows["kind"])
    ran = rows["attempt"] > 0  # (0: no attempt: left as it is)
    rows["is_lens"] = is_lens
    new_kind = kind[ran].astype(str)
    rows["kind"][ran] = np.char.encode(new_kind, "ascii") if rows["kind"].dtype.kind == "S" \
        else new_kind.astype(object)
    rows["attempt"][ran] = np.where(take2, 2, 1)[ran]
    for k in ("quad", "double"):
        counts["before"][k] += int(np.sum(before & (old_kind == k)))
        counts["after"][k] += int(np.sum(is_lens & (kind == k)))
    counts["changed"] += [str(i) for i in _text(rows["id"])[before != is_lens]]
