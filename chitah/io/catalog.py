"""Writing and reading classification catalogues (Contract 2), streamed and atomic.

A catalogue describes itself: ``/candidates`` carries the attributes ``columns`` and
``units`` (JSON ``{column: description}``, ``{column: astropy unit string}``), and the
dataset ``/candidates.__table_column_meta__`` holds the YAML header with which astropy's
HDF5 reader (``Table.read(path, path="candidates")``) gives every column its unit and
description and the table its ``meta`` (the root attributes: provenance and settings).
"""

from __future__ import annotations

import json
from contextlib import contextmanager
from pathlib import Path

import h5py
import numpy as np

from ..columns import column_info, from_storage, to_storage
from ..provenance import provenance
from .files import AtomicOutput
from .stack import check_version

__all__ = ["META_DATASET", "CatalogError", "CatalogWriter", "describe_catalog",
           "failure_attrs", "open_catalog", "read_catalog", "read_catalog_meta", "read_rows"]

#: The dataset astropy's HDF5 reader takes the columns' units and descriptions and the
#: table's meta from (``astropy.io.misc.hdf5.meta_path("candidates")``).
META_DATASET = "candidates.__table_column_meta__"

#: The damage h5py reports as these (a KeyError for a broken B-tree, an OSError mostly).
_H5_ERRORS = (OSError, KeyError, RuntimeError, ValueError, TypeError)


class CatalogError(ValueError):
    """A catalogue file that cannot be read (the message names the file)."""


@contextmanager
def open_catalog(path):
    """The catalogue file open for reading, its format checked; h5py's errors on a
    damaged file come back as a :class:`CatalogError` naming it.

    Parameters
    ----------
    path : str or path-like

    Yields
    ------
    h5py.File
    """
    try:
        f = h5py.File(path, "r")
    except _H5_ERRORS as exc:
        raise CatalogError(f"{path}: cannot open as HDF5 ({exc})") from exc
    try:
        fmt = f.attrs.get("chitah_format")
        fmt = fmt.decode() if isinstance(fmt, bytes) else fmt
        if fmt != "candidates" or "candidates" not in f:
            raise CatalogError(f"{path}: not a chitah catalogue (chitah_format = {fmt!r}, "
                               f"expected 'candidates', and a /candidates table)")
        check_version(path, f.attrs.get("format_version"), 1, CatalogError)
        yield f
    except CatalogError:
        raise
    except _H5_ERRORS as exc:
        msg = f"{path}: cannot read the catalogue, the file may be damaged ({exc})"
        raise CatalogError(msg) from exc
    finally:
        f.close()


class CatalogWriter:
    """Append rows to ``/candidates`` of a new HDF5 file; renamed into place on success.

    Parameters
    ----------
    path : str or path-like
        Final file name; rows go to a temporary file beside it until :meth:`close`
        (:class:`chitah.io.files.AtomicOutput`).
    attrs : dict
        Root attributes (thresholds, version, settings); dicts are stored as JSON.
        ``chitah_version``, ``git_commit`` and ``created`` (UTC, ISO 8601) are added
        unless given (:func:`chitah.provenance.provenance`).

    Use as a context manager: on an exception the temporary file is removed and nothing
    is left at ``path``.
    """

    def __init__(self, path, attrs=None):
        self.path = Path(path)
        self._out = AtomicOutput(self.path)
        self.tmp = self._out.tmp
        try:
            self.file = h5py.File(self.tmp, "w")
        except BaseException as exc:
            raise self._out.failed(exc) from exc
        self.file.attrs["chitah_format"] = "candidates"
        self.file.attrs["format_version"] = 1
        for k, v in {**provenance(), **(attrs or {})}.items():
            self.file.attrs[k] = json.dumps(v) if isinstance(v, dict | list) else v
        self.dset = None
        self.n = 0

    def append(self, rows):
        """Add rows (structured array of :mod:`chitah.columns` and passthrough columns);
        an :class:`chitah.io.files.OutputError` if they would not fit on the disk."""
        stored = to_storage(rows)
        self._out.reserve(stored.nbytes + sum(len(v) for n in stored.dtype.names
                                              if stored.dtype[n].kind == "O"
                                              for v in stored[n]))
        if self.dset is None:
            self.dset = self.file.create_dataset("candidates", shape=(0,), maxshape=(None,),
                                                 dtype=stored.dtype, chunks=(1024,),
                                                 compression="gzip", compression_opts=1,
                                                 fletcher32=True)
        self.dset.resize(self.n + stored.size, axis=0)
        self.dset[self.n:] = stored
        self.n += stored.size

    def close(self):
        """Finish the file and rename it into place (an OSError names the file)."""
        try:
            if self.dset is None:  # no rows: still a valid, empty catalogue
                self.file.create_dataset("candidates", data=to_storage(_empty()))
            self.file.attrs["n_objects"] = self.n
            describe_catalog(self.file)
            self.file.close()
        except BaseException as exc:
            self.abort()
            raise self._out.failed(exc) from exc
        self._out.commit()

    def abort(self):
        """Close and remove the temporary file."""
        try:
            self.file.close()
        finally:
            self._out.abort()

    def __enter__(self):
        return self

    def __exit__(self, exc_type, exc, tb):
        if exc_type is None:
            self.close()
            return False
        self.abort()
        new = self._out.failed(exc)
        if new is not exc:
            raise new from exc
        return False


def _empty():
    from ..columns import empty_rows

    return empty_rows(0)


def read_catalog(path):
    """The ``/candidates`` table as an astropy Table with ``str`` text columns.

    Root attributes are in ``table.meta`` (JSON values decoded); every column has its
    description and, where it has one, its unit: the file's own (``/candidates``
    attributes ``columns``, ``units``), else :func:`chitah.columns.column_info`'s (a file
    written before catalogues described themselves).
    """
    from astropy.table import Table  # here: a classify job never reads a catalogue

    with open_catalog(path) as f:
        data = f["candidates"][()]
        meta = _decode_attrs(f.attrs)
        info = _stored_info(f["candidates"])
    table = Table(from_storage(data))
    table.meta.update(meta)
    for name in table.colnames:
        unit, desc = info[name]
        if unit:
            table[name].unit = unit
        table[name].description = desc
    return table


def _stored_info(dset):
    """``{column: (unit, description)}`` of an open ``/candidates``: its attributes
    ``units`` and ``columns`` where present, :func:`chitah.columns.column_info` else."""
    stored = {}
    for key in ("units", "columns"):
        v = dset.attrs.get(key)
        try:
            stored[key] = json.loads(v.decode() if isinstance(v, bytes) else v) if v else {}
        except (TypeError, json.JSONDecodeError):
            stored[key] = {}
    out = {}
    for name in dset.dtype.names:
        unit, desc = column_info(name)
        out[name] = (str(stored["units"].get(name, unit)),
                     str(stored["columns"].get(name) or desc))
    return out


def describe_catalog(f):
    """Write what the columns of ``/candidates`` are into an open catalogue file ``f``.

    Sets the attributes ``columns`` and ``units`` of ``/candidates`` (JSON) and (re)writes
    :data:`META_DATASET`: astropy's YAML table header (the ``serialize_meta=True`` form of
    ``astropy.io.misc.hdf5.write_table_hdf5``) with each column's unit and description
    (:func:`chitah.columns.column_info`) and, as ``meta``, the root attributes as they are
    now (JSON values decoded).  Call it after the last root attribute is set.

    Parameters
    ----------
    f : h5py.File
        Open for writing, with a ``/candidates`` dataset.
    """
    import yaml  # (PyYAML, astropy's dependency; astropy.table is slow to import)

    dset = f["candidates"]
    info = {name: column_info(name) for name in dset.dtype.names}
    dset.attrs["columns"] = json.dumps({k: d for k, (_, d) in info.items()})
    dset.attrs["units"] = json.dumps({k: u for k, (u, _) in info.items()})
    header = {"datatype": [_datatype(k, dset.dtype[k], *info[k]) for k in info],
              "meta": _plain(_decode_attrs(f.attrs))}
    dumper = getattr(yaml, "CSafeDumper", yaml.SafeDumper)
    text = yaml.dump(header, Dumper=dumper, sort_keys=False, allow_unicode=True)
    if META_DATASET in f:
        del f[META_DATASET]
    f.create_dataset(META_DATASET, data=np.array([ln.encode() for ln in text.splitlines()]))


def _datatype(name, t, unit, desc):
    """A column's entry of the YAML header, as ``astropy.table.meta`` writes it."""
    out = {"name": name}
    base = t.base
    text = base.kind in "SUO"
    kind = "string" if text else "bool" if base.kind == "b" else base.name
    out["datatype"] = "string" if t.shape else kind
    if unit:
        out["unit"] = unit
    out["description"] = desc
    if t.shape:  # a per-row array: ECSV's JSON-string form
        out["subtype"] = kind + json.dumps(list(t.shape), separators=(",", ":"))
    return out


def _plain(v):
    """``v`` as YAML's safe types (dict, list, str, int, float, bool, None)."""
    if isinstance(v, dict):
        return {str(k): _plain(x) for k, x in v.items()}
    if isinstance(v, list | tuple | np.ndarray):
        return [_plain(x) for x in v]
    if isinstance(v, np.generic):
        v = v.item()
    if isinstance(v, bytes):
        return v.decode("utf-8", "replace")
    return v if v is None or isinstance(v, str | int | float | bool) else str(v)


def failure_attrs(attrs):
    """``{"tile", "status", "step", "reason"}`` (those present, as ``str``) of the HDF5
    attributes ``attrs`` of a stack or catalogue recorded as a failed tile
    (``status = "failed"``, :mod:`chitah.steps.failure`), or None for any other file."""
    text = {k: (v.decode() if isinstance(v, bytes) else str(v)) for k, v in attrs.items()
            if k in ("tile", "status", "step", "reason")}
    return text if text.get("status") == "failed" else None


def read_catalog_meta(path):
    """The root attributes of a catalogue file (JSON values decoded), without its rows.

    Parameters
    ----------
    path : str or path-like

    Returns
    -------
    dict
    """
    with open_catalog(path) as f:
        return _decode_attrs(f.attrs)


def _decode_attrs(attrs):
    """HDF5 attributes as a dict: text as ``str``, JSON text decoded, numpy scalars as
    Python numbers."""
    meta = {}
    for k, v in attrs.items():
        v = v.decode() if isinstance(v, bytes) else v
        if isinstance(v, str) and v[:1] in "{[":
            try:
                v = json.loads(v)
            except json.JSONDecodeError:
                pass
        meta[k] = v.item() if isinstance(v, np.generic) else v
    return meta


def read_rows(path, start=0, stop=None):
    """Rows ``start:stop`` of ``/candidates`` as a structured array with ``str`` fields
    (the in-memory form of :mod:`chitah.columns`, each text column as wide as its longest
    value)."""
    with open_catalog(path) as f:
        data = f["candidates"][start:stop]
    return from_storage(data)
