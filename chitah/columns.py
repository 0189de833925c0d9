"""The classification catalogue (Contract 2): columns, flags and row helpers.

Positions are arcsec relative to the cutout's centre pixel, x to the right (+column) and
y up (+row); on a North-up, East-left cutout that is x = West, y = North.
"""

from __future__ import annotations

import numpy as np

__all__ = ["COLUMNS", "DESCRIPTIONS", "EXTRA_COLUMNS", "FLAGS", "UNITS", "column_info",
           "columns_markdown", "describe_table", "empty_rows", "from_storage", "text_values",
           "to_storage"]

#: Bit flags of the ``flags`` column.
FLAGS = {
    "masked": 1,            # some pixels were masked (non-finite, zero variance, mask)
    "edge": 2,              # the cutout crossed a tile edge and was padded
    "ps_unconverged": 4,    # the point-source fit hit its iteration limit
    "lens_unconverged": 8,  # the lens fit hit its iteration limit
    "templates": 16,        # the accepted attempt fitted lens-residual templates
    "off_centre": 32,       # a point source on the lens centre was refitted as lens light
    "outlier": 64,          # a point source far out of the configuration was refitted
    "other_case": 128,      # (no longer set: the other-case retry was removed 2026-12-18)
    "quad_of_double": 256,  # a potential double by the Section 2.3 rule, fitted as a quad
    "refit_at_model": 512,  # point sources restarted at the model's image positions
    "theta_e_beyond": 1024,  # theta_e beyond the cutout's half-side: not a lens it shows
    "at_bound": 2048,       # the mass model at a bound of q (q_min) or shear (gamma_max)
    "spike": 4096,          # isolated pixels sharper than the PSF (cosmic ray, hot pixel,
                            # a 1e30) were masked (counted in n_masked)
    "recentred": 8192,      # the lens centroid measured again with the images masked
    "merged_double": 16384,  # a potential quad's sources on one image merged: a double
}

_F = "f8"
#: (name, dtype, unit, description) of every column the classifier writes; the unit is an
#: astropy unit string, "" where there is none (counts, ratios, text, flags).
COLUMNS = [
    ("id", "U64", "", "input object id"),
    ("kind", "U6", "", "quad, double or none (no fit possible)"),
    ("case", "i1", "", "Table 1 case (1-4) of the accepted attempt, 0 if none"),
    ("chi2", _F, "", "Eq. (10) chi^2 of the accepted attempt"),
    ("is_lens", "?", "", "chi2 below the threshold of its kind"),
    ("theta_e", _F, "arcsec", "Einstein radius of Eq. (6)"),
    ("status", "U16", "", "ok, or why the object could not be classified"),
    ("attempt", "i1", "", "accepted attempt: 1 quasar bluer (cases 1/2), 2 redder (3/4)"),
    ("chi2_1", _F, "", "chi^2 of attempt 1 (NaN if it failed)"),
    ("chi2_2", _F, "", "chi^2 of attempt 2 (NaN if not run or failed)"),
    ("kind_1", "U6", "", "kind of attempt 1"),
    ("kind_2", "U6", "", "kind of attempt 2"),
    ("case_1", "i1", "", "case of attempt 1"),
    ("case_2", "i1", "", "case of attempt 2"),
    ("status_1", "U16", "", "status of attempt 1"),
    ("status_2", "U16", "", "status of attempt 2"),
    ("chi2_src", _F, "", "source-plane chi^2, Eq. (7)"),
    ("chi2_c", _F, "", "lens-centre prior, Eq. (9)"),
    ("chi2_source_fit", _F, "", "Eq. (10) of the source-plane fit (= chi2 unless "
                                "image_plane)"),
    ("chi2_image", _F, "", "image-plane chi^2 + Eq. (9) (NaN unless refined; inf: no fit)"),
    ("chi2_flux", _F, "", "image magnitudes vs model magnifications (flux_sigma > 0 only)"),
    ("ext_frac", _F, "", "quads: light the four point sources leave unexplained in the "
                         "quasar image, in a disc about the lens reaching 1.5 FWHM past the "
                         "farthest image (less 2 sigma of its noise, with variances), over "
                         "the images' summed flux; high for rings, arms, colour gradients "
                         "(the 'extended' veto: above max_extended)"),
    ("flux_excess", _F, "mag", "doubles of Cases 1 and 3: how much brighter the inner "
                               "image (nearer the lens-light centre) is, relative to the "
                               "outer, than an SIS allows: 2.5 log10 of the observed "
                               "flux ratio over r_in / r_out; large when the galaxy's own "
                               "centre was taken for the inner image (the 'flux_excess' "
                               "veto: above max_flux_excess; NaN where an earlier veto "
                               "removed the double)"),
    ("n_model_images", "i1", "", "images of the best model (image-plane refinement only)"),
    ("theta_e_circ", _F, "arcsec", "circularised Einstein radius sqrt(q) theta_e"),
    ("q", _F, "", "axis ratio of the mass (1 for the SIS)"),
    ("pa", _F, "deg", "mass position angle, counter-clockwise from +x"),
    ("gamma1", _F, "", "external shear (sie_shear model)"),
    ("gamma2", _F, "", "external shear (sie_shear model)"),
    ("mass_x", _F, "arcsec", "lens mass centre x"),
    ("mass_y", _F, "arcsec", "lens mass centre y"),
    ("source_x", _F, "arcsec", "model source position x"),
    ("source_y", _F, "arcsec", "model source position y"),
    ("light_x", _F, "arcsec", "lens-light centroid x"),
    ("light_y", _F, "arcsec", "lens-light centroid y"),
    ("img_x", (_F, 4), "arcsec", "point-source x, brightest first"),
    ("img_y", (_F, 4), "arcsec", "point-source y, brightest first"),
    ("img_flux", (_F, 4), "", "point-source brightness B1..B4, brightest first (flux units "
                              "of the quasar image)"),
    ("img_snr", (_F, 4), "", "point-source flux signal-to-noise ratio"),
    ("img_mu", (_F, 4), "", "model magnification at the fitted images (NaN where unused)"),
    ("b4_b1", _F, "", "brightness of the faintest of the four point sources over the "
                      "brightest's, B4/B1; below double_ratio (0.2) with theta12 above "
                      "double_angle (120 deg) the object is a potential double (Section "
                      "2.3), else a potential quad"),
    ("theta12", _F, "deg", "angle between the two brightest point sources B1 and B2 as "
                           "seen from the lens-light centroid (0-180; a double's two images "
                           "lie on opposite sides, near 180)"),
    ("alpha", _F, "", "scale factor of Eq. (3)"),
    ("beta", _F, "", "scale factor of Eq. (4)"),
    ("fwhm_blue", _F, "pix", "measured PSF FWHM of the blue band"),
    ("fwhm_red", _F, "pix", "measured PSF FWHM of the red band"),
    ("n_masked", "i4", "", "masked pixels after PSF matching"),
    ("flags", "u4", "", "bit flags: " + ", ".join(f"{v}={k}" for k, v in FLAGS.items())),
    ("time_ms", _F, "ms", "classification time of the object"),
    ("note", "U80", "", "why it is not a lens: the check that vetoed it (its measurement and "
                        "limit) or the failure"),
]

#: The stack's bool columns from the preselection's decomposition that gate the colour
#: hypotheses; True (no gate) where a stack or an older tile catalogue lacks them.
GATE_COLUMNS = ("two_colour", "red_point", "colour_in_range")

#: (name, dtype, unit, description) of the columns the workflow's cutout stacks carry
#: over into the catalogue (``/objects``), and of those the release and its summary add.
EXTRA_COLUMNS = [
    ("tile", "U", "", "tile the object was cut from"),
    ("ra", _F, "deg", "right ascension of the cutout centre (the preselected galaxy "
                      "centre; the frame of the tile's WCS)"),
    ("dec", _F, "deg", "declination of the cutout centre"),
    ("x", _F, "pix", "cutout centre in the red tile, column (0-based)"),
    ("y", _F, "pix", "cutout centre in the red tile, row (0-based)"),
    ("mag", _F, "mag", "red-band AB magnitude of the detection (for the light limit)"),
    ("edge", "?", "", "the cutout crossed the tile's edge and was padded"),
    ("edge_dist", _F, "pix", "distance of the cutout centre from the nearest tile edge"),
    ("colour_gal", _F, "mag", "blue minus red AB colour of the galaxy (the preselection's "
                              "decomposition)"),
    ("composite", "?", "", "the decomposition found extended red light beside blue point "
                           "sources"),
    ("two_colour", "?", "", "the decomposition found light of a second colour: 7 sigma of "
                            "blue light the red band's light and a smooth gradient do not "
                            "explain (`colour_residual`); only then is it classified; True "
                            "without a decomposition"),
    ("colour_in_range", "?", "", "the galaxy's colour is within the preselection's colour "
                                 "cut (False: it passed as a two-coloured object only, and "
                                 "is tried as Cases 1/2 only, with the two_colour "
                                 "gate); True without a "
                                 "decomposition"),
    ("red_point", "?", "", "the peaks found the second colour's light point-like and "
                           "redder, or found none (its sign then unknown): a Case 3/4 "
                           "double is allowed; True without a decomposition"),
    ("cd1_1", _F, "deg / pix", "CD matrix of the red tile's WCS at the cutout: "
                               "d(ra cos dec) / d(column)"),
    ("cd1_2", _F, "deg / pix", "CD matrix: d(ra cos dec) / d(row)"),
    ("cd2_1", _F, "deg / pix", "CD matrix: d(dec) / d(column)"),
    ("cd2_2", _F, "deg / pix", "CD matrix: d(dec) / d(row)"),
    ("ra_lens", _F, "deg", "release: right ascension of the lens-light centroid (the "
                           "cutout centre where none was measured)"),
    ("dec_lens", _F, "deg", "release: declination of the lens-light centroid"),
    ("injected", "?", "", "summary of a simulated release: within the match radius of an "
                          "injected lens of the truth table"),
]

_INFO = {name: (unit, desc) for name, _, unit, desc in COLUMNS}
_INFO.update({name: (unit, desc) for name, _, unit, desc in EXTRA_COLUMNS})
#: Description of every known column (:data:`COLUMNS`, :data:`EXTRA_COLUMNS`).
DESCRIPTIONS = {name: desc for name, (_, desc) in _INFO.items()}
#: Astropy unit string of every known column ("" for none).
UNITS = {name: unit for name, (unit, _) in _INFO.items()}
DTYPE = np.dtype([(name, t) for name, t, _, _ in COLUMNS])


def empty_rows(n, *, id_width=None):
    """n rows with NaN numbers, empty strings and zero integers.

    Parameters
    ----------
    n : int
    id_width : int, optional
        Characters of the ``id`` column (default that of :data:`COLUMNS`); give the longest
        id so that none is cut.
    """
    dtype = DTYPE
    if id_width is not None:
        dtype = np.dtype([(name, f"U{max(1, int(id_width), DTYPE['id'].itemsize // 4)}")
                          if name == "id" else (name, DTYPE[name]) for name in DTYPE.names])
    rows = np.zeros(n, dtype=dtype)
    for name in dtype.names:
        if dtype[name].kind == "f" or (dtype[name].subdtype and dtype[name].base.kind == "f"):
            rows[name] = np.nan
    rows["kind"] = "none"
    rows["kind_1"] = rows["kind_2"] = "none"
    return rows


def to_storage(rows):
    """Rows as HDF5 stores them: text columns as variable-length UTF-8 (full length,
    any character), numbers and per-row arrays as they are.

    Parameters
    ----------
    rows : numpy structured array
        Text columns ``U``, ``S`` (UTF-8 bytes) or object (str).

    Returns
    -------
    numpy structured array
        Text fields of ``h5py.string_dtype()`` (str objects).

    Raises
    ------
    ValueError
        Naming a column of per-row text arrays (not stored) or of non-text objects.
    """
    import h5py

    descr = []
    for name in rows.dtype.names:
        t = rows.dtype[name]
        if t.base.kind in "SUO" and t.shape:
            msg = f"column {name!r}: a {t.shape} array of text per row cannot be stored"
            raise ValueError(msg)
        if t.kind in "SUO":
            descr.append((name, h5py.string_dtype()))
        else:
            descr.append((name, t.base, t.shape) if t.shape else (name, t))
    out = np.zeros(rows.shape, dtype=descr)
    for name in rows.dtype.names:
        out[name] = text_values(rows[name], name) if rows.dtype[name].kind in "SUO" \
            else rows[name]
    return out


def text_values(col, name):
    """The values of a text column as an object array of str (UTF-8 bytes decoded).

    Raises
    ------
    ValueError
        Naming the column and the value that is not text (or not UTF-8).
    """
    out = np.empty(len(col), dtype=object)
    for k, v in enumerate(col):
        if isinstance(v, bytes | np.bytes_):
            try:
                v = bytes(v).decode("utf-8")
            except UnicodeDecodeError as exc:
                msg = f"column {name!r}: row {k} is not UTF-8 text ({bytes(v)[:40]!r})"
                raise ValueError(msg) from exc
        elif not isinstance(v, str):
            msg = f"column {name!r}: row {k} is {type(v).__name__} {v!r}, not text"
            raise ValueError(msg)
        out[k] = str(v)
    return out


def from_storage(data):
    """Stored rows (:func:`to_storage`, or older files' fixed-width bytes) in memory form:
    text columns as ``U`` of the longest value's width, numbers as they are.

    Parameters
    ----------
    data : numpy structured array

    Returns
    -------
    numpy structured array
    """
    texts = {name: text_values(data[name], name) for name in data.dtype.names
             if data.dtype[name].kind in "SO"}
    descr = []
    for name in data.dtype.names:
        t = data.dtype[name]
        if name in texts:
            width = max((len(v) for v in texts[name]), default=1)
            descr.append((name, f"U{max(1, width)}"))
        else:
            descr.append((name, t.base, t.shape) if t.shape else (name, t))
    out = np.zeros(data.shape, dtype=descr)
    for name in data.dtype.names:
        out[name] = texts[name] if name in texts else data[name]
    return out


def column_info(name):
    """The unit and description of a catalogue column.

    Parameters
    ----------
    name : str
        A column of :data:`COLUMNS` or :data:`EXTRA_COLUMNS`, a stack column renamed
        ``in_<name>`` (it clashed with one of :data:`COLUMNS`), or any other passthrough
        column of a cutout stack.

    Returns
    -------
    unit : str
        Astropy unit string, "" for none (also for an unknown column).
    description : str
        Never empty: "input column" for an unknown one.
    """
    if name in _INFO:
        return _INFO[name]
    if name.startswith("in_") and name[3:] in _INFO:
        unit, desc = _INFO[name[3:]]
        return unit, f"the cutout stack's {name[3:]!r}: {desc}"
    return "", "input column"


def describe_table(table, *, overwrite=False):
    """Give the columns of an astropy Table their units and descriptions
    (:func:`column_info`), in place.

    Parameters
    ----------
    table : astropy.table.Table
    overwrite : bool
        Replace a unit or description a column has already (default: keep it).

    Returns
    -------
    astropy.table.Table
        ``table``.
    """
    for name in table.colnames:
        col, (unit, desc) = table[name], column_info(name)
        if unit and (overwrite or col.unit is None):
            col.unit = unit
        if overwrite or not col.description:
            col.description = desc
    return table


def _row(name, kind, unit, desc):
    return f"| `{name}` | {kind} | {unit} | {desc.replace('|', '/')} |"


def columns_markdown():
    """The catalogue's columns as Markdown tables (name, type, unit, meaning), as
    ``docs/formats.md`` lists them (``python -m chitah.columns``): :data:`COLUMNS`, then
    :data:`EXTRA_COLUMNS`.

    Returns
    -------
    str
    """
    kinds = {"U": "string", "f": "float", "i": "integer", "u": "integer", "b": "bool"}
    head = ["| column | type | unit | meaning |", "|---|---|---|---|"]
    lines = list(head)
    for k, columns in enumerate((COLUMNS, EXTRA_COLUMNS)):
        if k:
            lines += ["", "Columns of the workflow's cutout stacks (copied into the "
                      "catalogue), and those the release and its summary add:", "", *head]
        for name, t, unit, desc in columns:
            dt = np.dtype(t)
            kind = kinds[dt.base.kind] + (f" [{dt.shape[0]}]" if dt.shape else "")
            lines.append(_row(name, kind, unit, desc))
    return "\n".join(lines) + "\n"


if __name__ == "__main__":  # the tables of docs/formats.md
    print(columns_markdown(), end="")
