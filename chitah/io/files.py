"""Files written atomically (to a temporary file beside the target, then renamed, so that
an interrupted step never leaves a file that looks complete), output paths checked against
the inputs, safe file names of object ids, and a user's external object catalogue."""

from __future__ import annotations

import errno
import glob
import hashlib
import json
import os
import shutil
import stat
import tempfile
from pathlib import Path

import numpy as np

# astropy is imported where it is used: a classify job never needs it (1 s of start-up)

__all__ = ["CATALOGUE_COLUMNS", "AtomicOutput", "OutputError", "check_columns",
           "check_not_input", "read_catalogue", "read_truth", "safe_filename", "sha256",
           "write_image", "write_json", "write_table", "write_text"]


def check_target(path):
    """Raise a ValueError if ``path`` exists and is not a regular file (a directory, a
    device such as ``/dev/null``, a FIFO, a socket): writing would replace it."""
    try:
        mode = os.stat(path).st_mode
    except FileNotFoundError:
        return
    if not stat.S_ISREG(mode):
        kind = "a directory" if stat.S_ISDIR(mode) else "not a regular file"
        msg = f"{path}: the output exists and is {kind}; give a file name to write"
        raise ValueError(msg)


class OutputError(OSError):
    """An output that cannot be written (the message names it; nothing was left)."""


#: HDF5 and FITS bookkeeping beyond the data (bytes), asked for with :meth:`reserve`.
_OVERHEAD = 1 << 16


def _fsize_limit():
    """The process's file-size limit (``ulimit -f``, bytes), or None."""
    try:
        import resource
    except ImportError:  # not POSIX
        return None
    soft = resource.getrlimit(resource.RLIMIT_FSIZE)[0]
    return None if soft == resource.RLIM_INFINITY else soft


class AtomicOutput:
    """A temporary file beside ``path``, renamed over it on success, removed on failure.

    Parameters
    ----------
    path : str or path-like
        The file to write.  Refused (ValueError) if it exists and is not a regular file.

    Attributes
    ----------
    path : Path
        The final name.
    tmp : Path
        Where to write: a new file in the folder of ``path`` (so the rename is atomic).

    Notes
    -----
    Use as a context manager, or call :meth:`commit` / :meth:`abort`.  Temporaries of the
    same target left by a writer that was killed are removed (one writer per target: the
    workflow's rules never share one).  An OSError while
    writing (a full disk, a file-size limit) is raised again naming ``path``; nothing is left
    under either name.  HDF5 (h5py 3.16) can crash the process instead when a write fails
    while it closes a file, so HDF5 writers call :meth:`reserve` before writing.
    """

    def __init__(self, path):
        self.path = Path(path)
        check_target(self.path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        for stale in self.path.parent.glob(f".{glob.escape(self.path.name)}.*.tmp"):
            stale.unlink(missing_ok=True)  # left by a writer that was killed (SIGKILL)
        fd, tmp = tempfile.mkstemp(dir=self.path.parent, prefix=f".{self.path.name}.",
                                   suffix=".tmp")
        os.close(fd)
        self.tmp = Path(tmp)
        os.chmod(self.tmp, 0o666 & ~_umask())  # mkstemp's 0600 would stay on the output

    def commit(self):
        """Rename the temporary file to the final name (the target checked again)."""
        try:
            check_target(self.path)
            os.replace(self.tmp, self.path)
        except BaseException:
            self.abort()
            raise

    def abort(self):
        """Remove the temporary file."""
        self.tmp.unlink(missing_ok=True)

    def reserve(self, nbytes):
        """Raise an :class:`OutputError` (ENOSPC, EFBIG) if ``nbytes`` more bytes (plus some
        bookkeeping) would not fit on the disk or under the file-size limit.

        Parameters
        ----------
        nbytes : int
            Bytes about to be written to :attr:`tmp` (bytes).
        """
        need = int(nbytes) + _OVERHEAD
        free = shutil.disk_usage(self.tmp.parent).free
        if need > free:
            msg = (f"{self.path}: cannot write the output (No space left on device: needs "
                   f"about {need} bytes, {free} free); nothing was written")
            raise OutputError(errno.ENOSPC, msg)
        limit = _fsize_limit()
        size = self.tmp.stat().st_size if self.tmp.exists() else 0
        if limit is not None and size + need > limit:
            msg = (f"{self.path}: cannot write the output (File too large: about "
                   f"{size + need} bytes, the file-size limit is {limit}); nothing was written")
            raise OutputError(errno.EFBIG, msg)

    def failed(self, exc):
        """Remove the temporary file; an OSError ``exc`` comes back as an
        :class:`OutputError` naming the output (to raise ``from exc``), anything else (and
        an OutputError) as it is."""
        self.abort()
        if isinstance(exc, OSError) and not isinstance(exc, OutputError | FileNotFoundError):
            code = exc.errno or errno.EIO
            return OutputError(code, f"{self.path}: cannot write the output "
                                     f"({exc.strerror or exc}); nothing was written")
        return exc

    def __enter__(self):
        return self

    def __exit__(self, exc_type, exc, tb):
        if exc is None:
            self.commit()
            return False
        new = self.failed(exc)
        if new is not exc:
            raise new from exc
        return False


def _umask():
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def _same(a, b):
    try:
        return os.path.samefile(a, b)
    except OSError:
        return Path(a).resolve() == Path(b).resolve()


def check_not_input(output, inputs, *, what="-o/--output"):
    """Raise a ValueError if ``output`` is the same file as one of ``inputs``.

    Parameters
    ----------
    output : str or path-like
        A file to be written (for a folder of outputs, call it once per file).
    inputs : iterable of str or path-like (None skipped)
    what : str
        How the output is named to the user (the option).
    """
    for p in inputs:
        if p is not None and os.path.exists(p) and _same(output, p):
            msg = f"{what} {output} is the input {p}: write to another file"
            raise ValueError(msg)


_SAFE = frozenset("abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789-_+.,=@")


def safe_filename(name, *, max_bytes=200):
    """A file name (no folder) for an object id: the id where it is plain, other
    characters as ``%XX`` (their UTF-8 bytes), so that two ids never share a name.

    Parameters
    ----------
    name : str
        The id.
    max_bytes : int
        Longer names keep their start and end a SHA-256 digest of the whole id.

    Returns
    -------
    str
        Never empty, never ``.``/``..``, no ``/``; ``a/b`` -> ``a%2Fb``, ``..`` -> ``%2E.``.

    Examples
    --------
    >>> safe_filename("T1-00042"), safe_filename("../../evil"), safe_filename("a%2Fb")
    ('T1-00042', '%2E.%2F..%2Fevil', 'a%252Fb')
    """
    name = str(name)
    out = "".join(c if c in _SAFE else "".join(f"%{b:02X}" for b in c.encode())
                  for c in name)
    if out.startswith("."):  # no hidden files, no '.' or '..'
        out = "%2E" + out[1:]
    if not out:
        out = "%"  # the empty id (no other id gives a lone '%')
    if len(out) > max_bytes:
        out = out[:max_bytes - 65] + "~" + hashlib.sha256(name.encode()).hexdigest()
    return out


def _table():
    from astropy.table import Table

    return Table


def write_table(table, path):
    """Write an astropy Table as ECSV (or FITS by extension) atomically."""
    fmt = "fits" if str(path).endswith(".fits") else "ascii.ecsv"
    with AtomicOutput(path) as out:
        table.write(out.tmp, format=fmt, overwrite=True)


def write_text(text, path):
    """Write a string to ``path`` atomically (UTF-8)."""
    with AtomicOutput(path) as out:
        out.tmp.write_text(text, encoding="utf-8")


def write_json(obj, path):
    """Write ``obj`` as JSON (numbers that JSON lacks as floats) atomically."""
    with AtomicOutput(path) as out, open(out.tmp, "w") as fh:
        json.dump(obj, fh, indent=1, default=float)


def write_image(path, data, header=None, extra=None):
    """A FITS image (primary HDU) with optional extensions ``{name: array}``, atomically."""
    from astropy.io import fits

    hdus = [fits.PrimaryHDU(np.asarray(data, dtype=np.float32), header=header)]
    for name, arr in (extra or {}).items():
        arr = np.asarray(arr)
        arr = arr if arr.dtype.kind in "iub" else arr.astype(np.float32)
        hdus.append(fits.ImageHDU(arr.astype(np.uint8) if arr.dtype.kind == "b" else arr,
                                  header=header, name=name))
    with AtomicOutput(path) as out:
        fits.HDUList(hdus).writeto(out.tmp, overwrite=True)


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
        table = _table().read(path)
    except Exception as exc:  # astropy raises many kinds for a bad table
        raise ValueError(f"{path}: cannot read the catalogue ({exc})") from exc
    for name in CATALOGUE_COLUMNS:
        if name not in table.colnames:
            raise ValueError(f"{path}: the catalogue has no column {name!r} (needs "
                             f"{', '.join(CATALOGUE_COLUMNS)}; has {', '.join(table.colnames)})")
        if table[name].dtype.kind not in "iuf":
            raise ValueError(f"{path}: catalogue column {name!r} must be numeric, got "
                             f"{table[name].dtype}")
    out = _table()({k: np.asarray(table[k], dtype=float) for k in CATALOGUE_COLUMNS})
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
        table = _table().read(path)
    except Exception as exc:  # astropy raises many kinds for a bad table
        raise ValueError(f"{path}: cannot read the truth table ({exc})") from exc
    check_columns(table, columns, f"{path}: truth table")
    return table
