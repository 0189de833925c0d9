"""Survey tiles: one FITS image per tile and band, with a celestial WCS.

A tile of band ``b`` is ``{release}/{tile}_{b}.fits``.  The image is the primary HDU or
the first image extension named ``IMAGE``/``SCI``/``SCIENCE`` (or the first image HDU with
data).  Its noise may come as an extension ``VARIANCE``/``VAR`` (variance),
``WEIGHT``/``WHT``/``IVAR``/``INVVAR`` (inverse variance), or as a sibling file
``{tile}_{b}_var.fits`` / ``_variance`` / ``_invvar`` / ``_ivar`` / ``_weight``; a mask
(non-zero = bad) as an extension ``MASK``/``DQ``/``FLAGS`` or sibling ``_mask`` / ``_dq``
/ ``_flags``.  Compressed image HDUs are read section by section; plain ones are
memory-mapped, so reading a cutout never loads the whole tile.
"""

from __future__ import annotations

import os
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from astropy.io import fits
from astropy.wcs import WCS, FITSFixedWarning

from ..bounds import PIXEL_SCALE_RANGE

__all__ = ["SIBLING_SUFFIXES", "TILE_NAME_CHARACTERS", "TILE_NAME_PATTERN", "Tile",
           "TileError", "check_tile_names", "find_tiles", "folder_names", "open_tile",
           "read_image", "read_wcs", "sibling_files"]

#: The characters of a tile name the workflow accepts (its ``tile`` wildcard): file names
#: with others (spaces, commas as in HSC's ``9813-4,4``) must be renamed.
TILE_NAME_CHARACTERS = "letters, digits, '_', '+', '-'"
TILE_NAME_PATTERN = r"[A-Za-z0-9_+-]+"

_IMAGE_NAMES = ("IMAGE", "SCI", "SCIENCE")
_VAR_NAMES = ("VARIANCE", "VAR")
_IVAR_NAMES = ("WEIGHT", "WHT", "IVAR", "INVVAR")
_MASK_NAMES = ("MASK", "DQ", "FLAGS", "BPM")
_VAR_SUFFIX = ("_var", "_variance")
_IVAR_SUFFIX = ("_invvar", "_ivar", "_weight", "_wht")
_MASK_SUFFIX = ("_mask", "_dq", "_flags")
#: The suffixes of a tile image's sibling files (noise, then mask), in the order searched.
SIBLING_SUFFIXES = _VAR_SUFFIX + _IVAR_SUFFIX + _MASK_SUFFIX
_SIBLING_EXTENSIONS = (".fits", ".fits.fz", ".fits.gz")


class TileError(ValueError):
    """A tile that cannot be used (the message names the file)."""


class _File:
    """An open FITS file and the file object under it (both closed together)."""

    def __init__(self, path):
        self.fobj = open(path, "rb")
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", fits.verify.VerifyWarning)
                warnings.filterwarnings("error", message=".*truncated.*")
                self.hdul = fits.open(self.fobj, memmap=False)  # pixels by .section only
                self.hdul.verify("silentfix")
                for h in self.hdul:  # touch every header and size: truncation shows here
                    _ = h.header, h.size
        except (OSError, ValueError, TypeError, KeyError, UserWarning) as exc:
            self.fobj.close()
            raise TileError(f"{path}: cannot read as FITS ({exc}); is the file truncated?") \
                from exc

    def close(self):
        self.hdul.close()
        self.fobj.close()


def _open(path):
    return _File(path)


def _image_hdu(hdul, names, path, what):
    for h in hdul:
        if h.name.upper() in names and h.is_image and h.header.get("NAXIS", 0) >= 2:
            return h
    return None


def _first_image(hdul, path):
    h = _image_hdu(hdul, _IMAGE_NAMES, path, "image")
    if h is not None:
        return h
    for h in hdul:
        if h.is_image and h.header.get("NAXIS", 0) == 2:
            return h
    raise TileError(f"{path}: no 2-D image HDU")


def _sibling(path, suffixes):
    found = _siblings(path, suffixes)
    return found[0] if found else None


def _siblings(path, suffixes, names=None):
    stem = path.name[: -len(".fits")] if path.name.endswith(".fits") else path.stem
    if names is not None:
        return [path.with_name(n) for s in suffixes for ext in _SIBLING_EXTENSIONS
                if (n := stem + s + ext) in names]
    return [p for s in suffixes for ext in _SIBLING_EXTENSIONS
            if (p := path.with_name(stem + s + ext)).exists()]


def sibling_files(path, names=None):
    """The sibling noise and mask files of a tile image that exist (what a reader of
    the tile may open; the workflow's rules list them as inputs).

    Parameters
    ----------
    path : str or path-like
        The tile image ``{tile}_{band}.fits``.
    names : set of str, optional
        The names that exist in the image's folder (:func:`folder_names`, listed once):
        looked up instead of asking the file system for each of the 27 possible
        siblings (the workflow plans every tile and band with one listing).

    Returns
    -------
    list of pathlib.Path
    """
    return _siblings(Path(path), SIBLING_SUFFIXES, names)


def folder_names(folder):
    """The names in ``folder`` that exist (as :meth:`pathlib.Path.exists` sees them: a
    broken symbolic link does not), as a frozenset; empty if there is no such folder."""
    try:
        with os.scandir(folder) as it:
            return frozenset(e.name for e in it
                             if not e.is_symlink() or os.path.exists(e.path))
    except (FileNotFoundError, NotADirectoryError):
        return frozenset()


@dataclass
class _Plane:
    hdu: object
    path: Path

    def read(self, y0, y1, x0, x1):
        try:
            # .section reads just these rows from the file; slicing .data would memory-map
            # the whole plane and keep every page touched so far resident
            data = self.hdu.section[y0:y1, x0:x1]
        except (OSError, ValueError, TypeError, IndexError) as exc:
            raise TileError(f"{self.path}: cannot read pixels [{y0}:{y1}, {x0}:{x1}] "
                            f"({exc}); is the file truncated?") from exc
        return np.asarray(data, dtype=np.float64)


class Tile:
    """One band of one tile: pixels read by section, WCS, noise and mask planes.

    Attributes
    ----------
    path : Path
    band : str
    shape : (int, int)
    wcs : astropy.wcs.WCS
        The celestial WCS of the image.
    pixel_scale : float
        Mean pixel side (arcsec), from the WCS.
    noise : {"variance", "invvar", None}
    """

    def __init__(self, path, band):
        self.path, self.band = Path(path), band
        if not self.path.exists():
            raise TileError(f"{self.path}: no such tile file (band {band!r})")
        self._files = [_open(self.path)]
        try:
            self._setup(self._files[0].hdul)
        except Exception:
            self.close()
            raise

    def _setup(self, hdul):
        img = _first_image(hdul, self.path)
        self.shape = tuple(img.shape)
        if len(self.shape) != 2:
            raise TileError(f"{self.path}: the image must be 2-D, got {self.shape}")
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", FITSFixedWarning)
            try:
                wcs = WCS(img.header)
            except Exception as exc:  # astropy raises many kinds for broken WCS
                raise TileError(f"{self.path}: unusable WCS ({exc})") from exc
        if not wcs.has_celestial or wcs.celestial.naxis != 2:
            raise TileError(f"{self.path}: no celestial WCS (CTYPE = "
                            f"{img.header.get('CTYPE1')!r}, {img.header.get('CTYPE2')!r})")
        self.wcs = wcs.celestial
        scales = np.abs(np.linalg.det(self.wcs.pixel_scale_matrix)) ** 0.5 * 3600.0
        self.pixel_scale = float(scales)
        if not (np.isfinite(self.pixel_scale) and self.pixel_scale > 0):
            raise TileError(f"{self.path}: the WCS has no pixel scale")
        lo, hi = PIXEL_SCALE_RANGE
        if not lo <= self.pixel_scale <= hi:
            raise TileError(f"{self.path}: the WCS gives {self.pixel_scale:.4g} arcsec per "
                            f"pixel, outside {lo}-{hi} (CD/CDELT in degrees?)")
        self.header = img.header
        self._image = _Plane(img, self.path)
        self._noise, self.noise = self._find_noise(hdul)
        self._mask = self._find_mask(hdul)

    def _plane_from(self, hdu, path, what):
        if tuple(hdu.shape) != self.shape:
            raise TileError(f"{path}: {what} has shape {tuple(hdu.shape)}, "
                            f"the image {self.shape}")
        return _Plane(hdu, path)

    def _find_noise(self, hdul):
        for names, kind in ((_VAR_NAMES, "variance"), (_IVAR_NAMES, "invvar")):
            h = _image_hdu(hdul, names, self.path, kind)
            if h is not None:
                return self._plane_from(h, self.path, kind), kind
        for suffixes, kind in ((_VAR_SUFFIX, "variance"), (_IVAR_SUFFIX, "invvar")):
            p = _sibling(self.path, suffixes)
            if p is not None:
                f = _open(p)
                self._files.append(f)
                return self._plane_from(_first_image(f.hdul, p), p, kind), kind
        return None, None

    def _find_mask(self, hdul):
        h = _image_hdu(hdul, _MASK_NAMES, self.path, "mask")
        if h is not None:
            return self._plane_from(h, self.path, "mask")
        p = _sibling(self.path, _MASK_SUFFIX)
        if p is not None:
            f = _open(p)
            self._files.append(f)
            return self._plane_from(_first_image(f.hdul, p), p, "mask")
        return None

    def read(self, y0, y1, x0, x1):
        """Image, variance (or None) and bad-pixel mask of a section (clipped to the tile).

        Pixels are bad where the mask is non-zero, the image or noise non-finite, or the
        inverse variance zero.
        """
        ny, nx = self.shape
        y0, y1, x0, x1 = max(y0, 0), min(y1, ny), max(x0, 0), min(x1, nx)
        # a window off the tile is empty (not a slice counted from the far end)
        y1, x1 = max(y1, y0), max(x1, x0)
        img = self._image.read(y0, y1, x0, x1)
        bad = ~np.isfinite(img)
        var = None
        if self._noise is not None:
            n = self._noise.read(y0, y1, x0, x1)
            if self.noise == "invvar":
                with np.errstate(divide="ignore", invalid="ignore"):
                    var = np.where(n > 0, 1.0 / n, np.inf)
            else:
                var = np.where(n > 0, n, np.inf)
            bad |= ~np.isfinite(var)
        if self._mask is not None:
            bad |= self._mask.read(y0, y1, x0, x1) != 0
        return img, var, bad

    def strips(self, rows=256):
        """A reader of small sections (:meth:`read`'s values, bit for bit) that reads the
        tile in strips of ``rows`` full-width rows, each once while requests stay in it.

        Reading a stamp by ``.section`` costs a file read per row and plane (~2 ms for a
        13 x 13 stamp of three planes); stamps of sources sorted by ``y`` cut from strips
        cost almost nothing.  Memory: one strip (``rows`` x width x 3 planes).
        """
        return _Strips(self, rows)

    def close(self):
        for f in self._files:
            f.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


class _Strips:
    """:meth:`Tile.strips`."""

    def __init__(self, tile, rows):
        self.tile, self.rows = tile, int(rows)
        self.y0 = self.y1 = 0
        self.planes = None

    def read(self, y0, y1, x0, x1):
        ny, nx = self.tile.shape
        y0, y1, x0, x1 = max(y0, 0), min(y1, ny), max(x0, 0), min(x1, nx)
        if y1 - y0 > self.rows or y1 <= y0 or x1 <= x0:  # taller than a strip, or empty
            return self.tile.read(y0, y1, x0, x1)
        if self.planes is None or y0 < self.y0 or y1 > self.y1:
            self.y0, self.y1 = y0, min(y0 + self.rows, ny)
            self.planes = self.tile.read(self.y0, self.y1, 0, nx)
        img, var, bad = self.planes
        sl = (slice(y0 - self.y0, y1 - self.y0), slice(x0, x1))
        return img[sl].copy(), None if var is None else var[sl].copy(), bad[sl].copy()


def open_tile(release_dir, tile, band):
    """The :class:`Tile` ``{release_dir}/{tile}_{band}.fits``."""
    return Tile(Path(release_dir) / f"{tile}_{band}.fits", band)


def find_tiles(release_dir, bands):
    """Tile names with an image in every band, sorted; a missing band raises TileError."""
    release_dir = Path(release_dir)
    found = {}
    skip = _VAR_SUFFIX + _IVAR_SUFFIX + _MASK_SUFFIX
    for band in bands:
        for p in release_dir.glob(f"*_{band}.fits"):
            tile = p.name[: -len(f"_{band}.fits")]
            if not tile.endswith(skip):
                found.setdefault(tile, set()).add(band)
    missing = {t: sorted(set(bands) - b) for t, b in found.items() if set(b) != set(bands)}
    if missing:
        t, b = next(iter(sorted(missing.items())))
        raise TileError(f"{release_dir}: tile {t!r} has no image in band(s) {b} "
                        f"(expected {release_dir / f'{t}_{b[0]}.fits'})")
    return sorted(found)


def check_tile_names(tiles, where, *, file_of=None):
    """Raise TileError naming the first tile name with characters outside
    :data:`TILE_NAME_CHARACTERS`, ``where`` it comes from (its folder or config key) and,
    with ``file_of`` (a function of the name), its file."""
    import re

    bad = [t for t in tiles if not re.fullmatch(TILE_NAME_PATTERN, t)]
    if bad:
        file = f" (file {file_of(bad[0])})" if file_of else ""
        more = f"; {len(bad) - 1} more such tile(s)" if len(bad) > 1 else ""
        raise TileError(f"{where}: tile name {bad[0]!r}{file} has characters other than "
                        f"{TILE_NAME_CHARACTERS} (the workflow's tile wildcard does not "
                        f"allow them); rename its files, e.g. to {_renamed(bad[0])!r}{more}")


def _renamed(name):
    import re

    return re.sub(r"[^A-Za-z0-9_+-]", "_", name)


def read_image(path, hdu=0):
    """``(data, header)`` of one FITS HDU, read fully, with astropy's header-fix warnings
    (invalid ``BLANK`` and the like) silenced."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", fits.verify.VerifyWarning)
        with fits.open(path, memmap=False) as h:
            return np.asarray(h[hdu].data, dtype=float), h[hdu].header.copy()


def read_wcs(header):
    """The celestial WCS of a header, with astropy's FITSFixedWarning silenced."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", FITSFixedWarning)
        return WCS(header).celestial
