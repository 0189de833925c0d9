"""Cutout stacks (Contract 1 of the design): an HDF5 file holding N objects in two bands.

Layout::

    attrs: chitah_format="cutouts", format_version=1, pixel_scale, blue_band, red_band
    /objects           structured (N,): id (required), ra, dec, tile, x, y, ... (optional)
    /images/<band>     float32 (N, ny, nx), sky-subtracted, object at the centre pixel
    /variance/<band>   optional float32 (N, ny, nx); non-finite or <= 0 = masked
    /psf/<band>        float32 (py, px) shared, or (N, py, px) per object
"""

from __future__ import annotations

import warnings
from pathlib import Path

import h5py
import numpy as np

from ..bounds import check_pixel_scale, check_psf
from ..columns import from_storage, text_values, to_storage
from .files import AtomicOutput

__all__ = ["FORMAT", "VERSION", "CutoutStack", "StackError", "check_version", "write_stack"]

FORMAT = "cutouts"
VERSION = 1


class StackError(ValueError):
    """A cutout stack that does not follow Contract 1 (the message names file and part)."""


def check_version(path, value, expected, error):
    """Raise ``error`` naming ``path`` unless ``value`` (the root attribute
    ``format_version``) is the integer ``expected``."""
    if value is None:
        raise error(f"{path}: root attribute 'format_version' is missing")
    ok = isinstance(value, int | np.integer) and not isinstance(value, bool | np.bool_)
    if not ok or int(value) != expected:
        what = "is not an integer" if not ok else "is not supported"
        raise error(f"{path}: format_version {value!r} {what} (this chitah reads "
                    f"format_version {expected})")


def _check_ids(where, ids):
    """A StackError unless ``ids`` are unique, non-empty text values (naming the first
    that is not)."""
    if ids.dtype.kind not in "SUO":
        msg = f"{where}: object ids must be text, the 'id' column is {ids.dtype}"
        raise StackError(msg)
    try:
        text = text_values(ids, "id")
    except ValueError as exc:
        raise StackError(f"{where}: {exc}") from exc
    seen = set()
    for k, v in enumerate(text):
        if not v.strip():
            msg = f"{where}: object id of row {k} is empty"
            raise StackError(msg)
        if v in seen:
            msg = f"{where}: object id {v!r} appears more than once (ids must be unique)"
            raise StackError(msg)
        seen.add(v)
    return text


def _encode_table(where, objects):
    """The objects table as stored: text as variable-length UTF-8, numbers as they are;
    a StackError naming a column that cannot be stored."""
    try:
        return to_storage(objects)
    except ValueError as exc:
        raise StackError(f"{where}: /objects {exc}") from exc


def write_stack(path, objects, images, psfs, pixel_scale, blue_band, red_band, *,
                variances=None, attrs=None):
    """Write a cutout stack atomically (:class:`chitah.io.files.AtomicOutput`).

    Parameters
    ----------
    path : str or path-like
    objects : numpy structured array or astropy Table, (N,)
        Must have an ``id`` column of unique values.
    images : dict of str -> ndarray (N, ny, nx)
        The two bands' cutouts, keyed by band name.
    psfs : dict of str -> ndarray (py, px) or (N, py, px)
    pixel_scale : float
        Arcsec per pixel.
    blue_band, red_band : str
        Keys of ``images`` for the blue (e.g. "g") and red (e.g. "z") band.
    variances : dict of str -> ndarray, optional
    attrs : dict, optional
        Extra root attributes (provenance).
    """
    objects = np.asarray(objects) if not hasattr(objects, "as_array") else objects.as_array()
    if objects.dtype.names is None or "id" not in objects.dtype.names:
        msg = f"{path}: the objects table needs an 'id' column"
        raise StackError(msg)
    n = len(_check_ids(path, objects["id"]))
    pixel_scale = check_pixel_scale(pixel_scale)
    table = _encode_table(path, objects)
    arrays = {(group, band): np.asarray(arr, dtype=np.float32)
              for group, data in (("images", images), ("variance", variances or {}),
                                  ("psf", psfs)) for band, arr in data.items()}
    with AtomicOutput(path) as out:
        out.reserve(table.nbytes + sum(a.nbytes for a in arrays.values()))
        _write_stack_file(out.tmp, table, arrays, n, pixel_scale, blue_band, red_band, attrs)


def _write_stack_file(path, table, arrays, n, pixel_scale, blue_band, red_band, attrs):
    """The HDF5 file of :func:`write_stack` (``arrays``: {(group, band): float32 array})."""
    with h5py.File(path, "w") as f:
        f.attrs["chitah_format"] = FORMAT
        f.attrs["format_version"] = VERSION
        f.attrs["pixel_scale"] = float(pixel_scale)
        f.attrs["blue_band"] = blue_band
        f.attrs["red_band"] = red_band
        for k, v in (attrs or {}).items():
            f.attrs[k] = v
        f.create_dataset("objects", data=table, fletcher32=True)
        for (group, band), arr in arrays.items():
            per_object = arr.ndim == 3 and arr.shape[0] == n and n > 0
            f.create_dataset(f"{group}/{band}", data=arr,
                             chunks=(1, *arr.shape[1:]) if per_object else None,
                             fletcher32=True)  # checksums: damage is found, not classified


class CutoutStack:
    """Reader of a cutout stack, checking Contract 1 on open.

    Parameters
    ----------
    path : str or path-like

    Attributes
    ----------
    n : int
    ids : ndarray of str
    objects : numpy structured array (string fields decoded)
    pixel_scale : float
    blue, red : str
        Band names.
    shape : (int, int)
        Cutout shape.
    has_variance : bool

    Raises
    ------
    StackError
        Naming the file and the part that breaks the contract.
    """

    def __init__(self, path):
        self.path = Path(path)
        try:
            self.file = h5py.File(self.path, "r")
        except (OSError, FileNotFoundError) as exc:
            msg = f"{self.path}: cannot open as HDF5 ({exc})"
            raise StackError(msg) from exc
        try:
            self._check()
        except StackError:
            self.file.close()
            raise
        except (OSError, KeyError, RuntimeError, ValueError, TypeError) as exc:
            self.file.close()  # h5py's errors on a damaged file
            msg = f"{self.path}: cannot read the stack, the file may be damaged ({exc})"
            raise StackError(msg) from exc

    def _fail(self, what):
        raise StackError(f"{self.path}: {what}")

    def _check(self):
        f = self.file
        fmt = f.attrs.get("chitah_format")
        fmt = fmt.decode() if isinstance(fmt, bytes) else fmt
        if fmt != FORMAT:
            self._fail(f"not a cutout stack (chitah_format = {fmt!r}, expected {FORMAT!r})")
        check_version(self.path, f.attrs.get("format_version"), VERSION, StackError)
        for key in ("pixel_scale", "blue_band", "red_band"):
            if key not in f.attrs:
                self._fail(f"root attribute {key!r} is missing")
        try:
            self.pixel_scale = check_pixel_scale(f.attrs["pixel_scale"], "root attribute "
                                                 "pixel_scale")
        except (TypeError, ValueError) as exc:
            self._fail(str(exc))
        self.blue, self.red = (str(v.decode() if isinstance(v, bytes) else v)
                               for v in (f.attrs["blue_band"], f.attrs["red_band"]))
        if "objects" not in f:
            self._fail("dataset /objects is missing")
        obj = f["objects"][()]
        if obj.dtype.names is None or "id" not in obj.dtype.names:
            self._fail("/objects has no 'id' column")
        _check_ids(f"{self.path}: /objects", obj["id"])
        try:
            self.objects = from_storage(obj)
        except ValueError as exc:
            self._fail(f"/objects {exc}")
        self.ids = self.objects["id"]
        self.n = self.ids.size
        shapes = {}
        for band in (self.blue, self.red):
            key = f"images/{band}"
            if key not in f:
                self._fail(f"band {band!r} is missing (no /{key}; has "
                           f"{sorted(f['images']) if 'images' in f else 'no /images'})")
            shapes[band] = f[key].shape
            if f"psf/{band}" not in f:
                self._fail(f"PSF of band {band!r} is missing (no /psf/{band})")
        s = shapes[self.blue]
        if len(s) != 3 or s[0] != self.n or shapes[self.red] != s:
            self._fail(f"images must be (N={self.n}, ny, nx) in both bands, got {shapes}")
        if s[1] % 2 == 0 or s[2] % 2 == 0:
            self._fail(f"cutouts must have odd sides (object on the centre pixel), got {s[1:]}")
        self.shape = s[1:]
        present = [b for b in (self.blue, self.red) if f"variance/{b}" in f]
        self.has_variance = len(present) == 2
        if len(present) == 1:
            other = self.red if present[0] == self.blue else self.blue
            warnings.warn(f"{self.path}: /variance/{present[0]} is given but /variance/"
                          f"{other} is not: no variance is used for either band (the quasar "
                          f"image mixes both), the point-source fit weights pixels "
                          f"uniformly", UserWarning, stacklevel=3)
        if self.has_variance:
            for b in (self.blue, self.red):
                if f[f"variance/{b}"].shape != s:
                    self._fail(f"/variance/{b} has shape {f[f'variance/{b}'].shape}, not {s}")
        for b in (self.blue, self.red):
            ps = f[f"psf/{b}"].shape
            if not (len(ps) == 2 or (len(ps) == 3 and ps[0] == self.n)):
                self._fail(f"/psf/{b} must be (py, px) or (N, py, px), got {ps}")
            if ps[-1] % 2 == 0 or ps[-2] % 2 == 0:
                self._fail(f"/psf/{b} must have odd sides, got {ps[-2:]}")
            if len(ps) == 2:
                total = float(np.sum(f[f"psf/{b}"][()], dtype=float))
                if abs(total - 1.0) > 1e-3:
                    self._fail(f"/psf/{b} must sum to 1, sums to {total:.6g}")
                try:  # a shared PSF: checked here, the file and band named
                    check_psf(f[f"psf/{b}"][()], f"/psf/{b} (band {b})")
                except ValueError as exc:
                    self._fail(str(exc))

    def chunk(self, start, stop):
        """Arrays of objects ``start:stop``: g, z, var_g, var_z, psf_g, psf_z, ids.

        Raises
        ------
        StackError
            Naming the file and the objects where HDF5 cannot read it (damage; the
            checksums of the per-object datasets catch changed pixels).
        """
        try:
            return self._chunk(start, stop)
        except (OSError, KeyError, RuntimeError) as exc:
            msg = (f"{self.path}: cannot read objects {start}:{stop}, the file may be "
                   f"damaged ({exc})")
            raise StackError(msg) from exc

    def _chunk(self, start, stop):
        f = self.file
        sl = slice(start, stop)

        def psf(b):
            d = f[f"psf/{b}"]
            return d[()] if d.ndim == 2 else d[sl]

        out = {"g": f[f"images/{self.blue}"][sl].astype(float),
               "z": f[f"images/{self.red}"][sl].astype(float),
               "psf_g": psf(self.blue).astype(float), "psf_z": psf(self.red).astype(float),
               "ids": self.ids[sl], "var_g": None, "var_z": None}
        if self.has_variance:
            out["var_g"] = f[f"variance/{self.blue}"][sl].astype(float)
            out["var_z"] = f[f"variance/{self.red}"][sl].astype(float)
        return out

    def close(self):
        self.file.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
