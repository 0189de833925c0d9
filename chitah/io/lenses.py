"""Readers of published lensed-quasar astrometry (CASTLES, Anguita et al. 2009) and of
space-based images of known lenses (``real_lenses/``).

Positions are converted to the frame used throughout chitah: ``x = -dRA`` (arcsec, West,
i.e. to the right on a North-up East-left image) and ``y = dDec`` (arcsec, North).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from astropy.table import Table

__all__ = ["KnownLens", "RealLensImage", "read_known_lenses", "read_real_lenses"]


@dataclass(frozen=True)
class KnownLens:
    """One lens system of a published table.

    Attributes
    ----------
    name : str
    image_names : list of str
    x, y : ndarray
        Quasar image positions (arcsec, x = -dRA, y = dDec), relative to the table origin.
    image_mags : dict of str -> ndarray
        Image magnitudes per band column (NaN where missing).
    lens_names : list of str
    lens_x, lens_y : ndarray
        Lens galaxy positions (same frame); the main lens is ``G`` when present.
    lens_mags : dict of str -> ndarray
    photometric_system : str
    """

    name: str
    image_names: list
    x: np.ndarray
    y: np.ndarray
    image_mags: dict
    lens_names: list
    lens_x: np.ndarray
    lens_y: np.ndarray
    lens_mags: dict
    photometric_system: str

    @property
    def n_images(self):
        return self.x.size

    def main_lens(self):
        """``(x, y)`` of the main lens galaxy ``G`` (or the first lens listed), or None."""
        if not self.lens_names:
            return None
        i = self.lens_names.index("G") if "G" in self.lens_names else 0
        return np.array([self.lens_x[i], self.lens_y[i]])


def _mag_columns(table):
    return [c for c in table.colnames if c.startswith("band_")]


def read_known_lenses(path):
    """Read a CASTLES-style CSV (``name, component, IS, RA, DEC, band_*`` columns).

    Parameters
    ----------
    path : str or path-like
        The CSV file (e.g. ``castles.csv`` or ``anguita2009_cosmos5921_0638.csv``).

    Returns
    -------
    dict of str -> KnownLens
        In file order.
    """
    try:
        table = Table.read(path, format="ascii.csv")
    except Exception as exc:  # astropy raises several types for a bad CSV
        msg = f"cannot read lens table {path}: {exc}"
        raise ValueError(msg) from exc
    missing = {"name", "component", "IS", "RA", "DEC"} - set(table.colnames)
    if missing:
        msg = f"lens table {path} lacks column(s) {sorted(missing)}"
        raise ValueError(msg)
    bands = _mag_columns(table)
    out = {}
    for name in dict.fromkeys(str(n) for n in table["name"]):
        rows = table[table["name"] == name]
        kinds = np.array([str(k) for k in rows["IS"]])
        ima, lens = rows[kinds == "ima"], rows[kinds == "lens"]

        def mags(sub):
            return {b[5:]: np.array([float(v) if v is not np.ma.masked else np.nan
                                     for v in sub[b]]) for b in bands}

        system = rows["photometric_system"][0] if "photometric_system" in rows.colnames else ""
        out[name] = KnownLens(
            name=name, image_names=[str(c) for c in ima["component"]],
            x=-np.asarray(ima["RA"], dtype=float), y=np.asarray(ima["DEC"], dtype=float),
            image_mags=mags(ima), lens_names=[str(c) for c in lens["component"]],
            lens_x=-np.asarray(lens["RA"], dtype=float),
            lens_y=np.asarray(lens["DEC"], dtype=float),
            lens_mags=mags(lens), photometric_system=str(system),
        )
    return out


@dataclass(frozen=True)
class RealLensImage:
    """A space-based image of a known lensed quasar with its lens and image pixels.

    Attributes
    ----------
    file : str
        File name (in the folder read).
    name : str
        The lens system.
    kind : str
        "quad" or "double".
    image : ndarray, (ny, nx)
        The science image (NaN where not finite).
    pixel_scale : float
        Arcsec per pixel.
    lens_xy : tuple of float
        Pixel (x = column, y = row, 0-based) of the main lens galaxy.
    images_xy : ndarray, (n, 2)
        Pixels of the quasar images.
    """

    file: str
    name: str
    kind: str
    image: np.ndarray
    pixel_scale: float
    lens_xy: tuple
    images_xy: np.ndarray


def _pixel_scale(hdul):
    import warnings

    from astropy.wcs import WCS, FITSFixedWarning
    from astropy.wcs.utils import proj_plane_pixel_scales

    for h in (hdul[0], hdul["SCI"]):
        if h.header.get("PIXSCALE"):
            return float(h.header["PIXSCALE"])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", FITSFixedWarning)
        w = WCS(hdul["SCI"].header)
    if not w.has_celestial:
        return None
    return float(np.mean(proj_plane_pixel_scales(w.celestial)) * 3600.0)


def read_real_lenses(folder):
    """The images of ``folder/positions.csv`` (one per file) as :class:`RealLensImage`.

    The kind of a system is "quad" with four images listed, "double" with two; the main
    lens is the first lens row of the file.

    Parameters
    ----------
    folder : str or path-like
        ``real_lenses/`` of the real-data folder.

    Returns
    -------
    list of RealLensImage

    Raises
    ------
    ValueError
        Naming the file whose positions or pixel scale are missing.
    """
    from pathlib import Path

    from astropy.io import fits

    folder = Path(folder)
    table = Table.read(folder / "positions.csv", format="ascii.csv")
    out = []
    for file in dict.fromkeys(str(f) for f in table["file"]):
        rows = table[table["file"] == file]
        lens = rows[rows["type"] == "lens"]
        ima = rows[rows["type"] == "ima"]
        if not len(lens) or len(ima) not in (2, 4):
            raise ValueError(f"{folder / 'positions.csv'}: {file} needs a lens and 2 or 4 "
                             f"images, has {len(lens)} and {len(ima)}")
        with fits.open(folder / file) as hdul:
            image = np.asarray(hdul["SCI"].data, dtype=float)
            scale = _pixel_scale(hdul)
        if scale is None:
            raise ValueError(f"{folder / file}: no PIXSCALE and no celestial WCS")
        out.append(RealLensImage(file, str(rows["object"][0]),
                                 "quad" if len(ima) == 4 else "double",
                                 np.where(np.isfinite(image), image, np.nan), scale,
                                 (float(lens["x_pix"][0]), float(lens["y_pix"][0])),
                                 np.column_stack([np.asarray(ima["x_pix"], float),
                                                  np.asarray(ima["y_pix"], float)])))
    return out
