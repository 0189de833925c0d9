"""The diagnostic figure of one object (the views of the paper's Figures 2, 4, 6 and 12),
contact sheets of candidates and the chi^2 histograms of a release.

The figure of an object, two rows of panels under a heading: the g, z true-colour composite
(:func:`true_colour`), the blue and red cutouts, the separated lens light ``L`` with its
centroid; the quasar image ``Q`` with the fitted point sources (area ~ flux), the best
model's critical curve, caustic and cut, the images mapped to the source plane and the
model's images of its source; ``Q`` less the point sources (and whatever else the
classification fitted to it: the figure replays its image stage), smoothed by the PSF, with
a colour bar and the brightest point source left about a quad lens
(:func:`chitah.method.pointsources.fifth_source`); the numbers, and a legend of every
marker.  The heading says what the object is (its kind, chi^2 against the threshold, or why
it is not a lens), what it is in a simulated release's truth table (an injected lens or a
false candidate) and, in red, the flags that put the fit in doubt (:data:`FLAG_NOTES`).
Single-band images use an asinh stretch; with a WCS, North and East arrows; a 1" scale
bar.
"""

from __future__ import annotations

import textwrap

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from matplotlib.lines import Line2D
from matplotlib.ticker import MaxNLocator

from ..columns import FLAGS
from ..lensmodel.critical import caustics, critical_curve
from ..lensmodel.solve import lens_map, solve_lens_equation
from ..method.classify import replay_image_stage
from ..method.fftconv import fftconvolve
from ..method.pointsources import fifth_source, point_model
from .canvas import FIGSIZE as CANDIDATE_FIGSIZE
from .canvas import frame as candidate_frame

__all__ = ["CANDIDATE_FIGSIZE", "FLAG_NOTES", "candidate_figure", "chi2_figure",
           "contact_sheet", "flag_names", "format_chi2", "separated_images", "true_colour",
           "truth_words", "verdict"]

#: What each flag of the ``flags`` column (:data:`chitah.columns.FLAGS`) means on a figure:
#: ``(warning, words)``.  A warning is a reason to doubt the fit, shown in red under the
#: figure's heading and marked on the contact sheets; the others say how it was fitted.
FLAG_NOTES = {
    "masked": (True, "some pixels were masked (non-finite, zero variance or the mask)"),
    "edge": (True, "the cutout crosses a tile edge and was padded"),
    "ps_unconverged": (True, "the point-source fit hit its iteration limit"),
    "lens_unconverged": (True, "the lens fit hit its iteration limit"),
    "templates": (False, "lens-residual templates were fitted"),
    "off_centre": (False, "a point source on the lens centre was refitted as lens light"),
    "outlier": (False, "a point source far out of the configuration was refitted"),
    "other_case": (False, "accepted with the other case of its hypothesis"),
    "quad_of_double": (False, "a potential double by the Section 2.3 rule, fitted as a quad"),
    "refit_at_model": (False, "point sources restarted at the model's image positions"),
    "theta_e_beyond": (True, "the Einstein radius is beyond the cutout's half-side: not a lens "
                             "this cutout shows"),
    "at_bound": (True, "the mass model is at a bound of q (q_min) or of the shear "
                       "(gamma_max)"),
    "spike": (True, "isolated pixels sharper than the PSF (a cosmic ray, a hot pixel) were "
                    "masked"),
    "recentred": (False, "the lens centroid was measured again with the images masked"),
    "merged_double": (False, "point sources on one image merged: fitted as a double"),
}

#: Colours of what a simulated release's truth table says of a candidate.
INJECTED_COLOUR, FALSE_COLOUR, WARNING_COLOUR = "#1a7f37", "#c62828", "#c62828"


def format_chi2(v):
    """chi^2 to three significant figures (``5.24e-08``, ``0.36``, ``12.3``), never
    ``0.00`` for a small one."""
    try:
        v = float(v)
    except (TypeError, ValueError):
        return str(v)
    return f"{v:.3g}" if np.isfinite(v) else str(v)


def flag_names(flags):
    """The names of the bits set in a ``flags`` value, in the order of
    :data:`chitah.columns.FLAGS`."""
    flags = int(flags or 0)
    return [name for name, bit in FLAGS.items() if flags & bit]


def truth_words(truth, *, candidate=True):
    """``(words, colour)`` of what a simulated release's truth table says of an object, or
    None without one.

    ``truth`` is ``{"type": "quad" | "double" | "dud" | "", "id": ...}``: the injected
    object within the match radius ("" for none)."""
    if truth is None:
        return None
    kind, tid = str(truth.get("type", "")), str(truth.get("id", ""))
    false = "false candidate" if candidate else "not a lens"
    if kind in ("quad", "double"):
        return f"injected {kind} lens ({tid})", INJECTED_COLOUR
    if kind == "dud":
        return f"{false}: an injected look-alike ({tid})", FALSE_COLOUR
    return f"{false}: no injected lens here", FALSE_COLOUR


def verdict(row, settings=None):
    """One line on what the classification made of a row: its kind and chi^2 against the
    threshold of its kind, or why it is not a lens."""
    from ..method.settings import Settings

    settings = settings or Settings()
    kind = str(_value(row, "kind", "") or "")
    status, note = (str(_value(row, k, "") or "").replace("$", r"\$") for k in ("status", "note"))
    if kind not in ("quad", "double"):
        return f"not classified: {status}" + (f" ({note})" if note else "")
    th = settings.chi2_quad if kind == "quad" else settings.chi2_double
    chi2 = format_chi2(_value(row, "chi2"))
    if bool(_value(row, "is_lens", False)):
        return rf"{kind} lens candidate: $\chi^2$ = {chi2}, below the threshold {th:g}"
    why = f": {status}" + (f" ({note})" if note else "") if status not in ("", "ok") else ""
    return rf"not a lens{why}; {kind} fit $\chi^2$ = {chi2} (threshold {th:g})"


def separated_images(g, z, psf_g, psf_z, case, *, var_g=None, var_z=None, settings=None,
                     pixel_scale=0.2):
    """``(Q, L)`` of an object as the classification separated it under ``case`` (1/2
    bluer, 3/4 redder): :func:`chitah.method.classify.replay_image_stage` (None, None
    where the separation fails)."""
    a = replay_image_stage(g, z, psf_g, psf_z, pixel_scale, {"case": case, "flags": 0},
                           var_g=var_g, var_z=var_z, settings=settings)
    return (None, None) if a is None or a.separated is None else a.separated


def _residual(quasar, row, fwhm, pixel_scale):
    """``Q`` less everything the classification fitted to it (templates, nuisance
    sources) and the row's point sources, and the brightest point source left about a
    quad lens (arcsec, cutout frame; None unless a quad;
    :func:`chitah.method.pointsources.fifth_source`: a lens has four bright images, a ring
    of knots more, for the eye to judge)."""
    q_img = quasar.points_only()
    ny, nx = q_img.shape
    cx, cy = (nx - 1) / 2, (ny - 1) / 2
    ix, iy = (np.asarray(_value(row, k, []), dtype=float) for k in ("img_x", "img_y"))
    flux = np.asarray(_value(row, "img_flux", []), dtype=float)
    good = np.isfinite(ix) & np.isfinite(iy) & np.isfinite(flux)
    if not good.any():
        return q_img, None
    x, y = ix[good] / pixel_scale + cx, iy[good] / pixel_scale + cy
    res = q_img - point_model(quasar.psf, x, y, flux[good], q_img.shape)
    lx, ly = _value(row, "light_x"), _value(row, "light_y")
    if _value(row, "kind", "") != "quad" or good.sum() < 4 or not np.isfinite(lx):
        return res, None
    f, _, (px, py) = fifth_source(res, quasar.weights, quasar.psf, x, y,
                                  lx / pixel_scale + cx, ly / pixel_scale + cy, fwhm)
    if not np.isfinite(f):
        return res, None
    return res, ((px - cx) * pixel_scale, (py - cy) * pixel_scale, f)


def _stretch(img):
    v = np.asarray(img, float)
    fin = v[np.isfinite(v)]
    if fin.size == 0:
        return np.zeros_like(v)
    med = np.median(fin)
    noise = 1.4826 * np.median(np.abs(fin - med)) or 1.0
    return np.arcsinh((v - med) / (3 * noise))


def _value(row, key, default=np.nan):
    try:
        v = row[key]
    except (KeyError, ValueError, IndexError):
        return default
    return v.item() if hasattr(v, "item") and np.ndim(v) == 0 else v


def candidate_figure(path, g, z, row, *, pixel_scale, psf_g, psf_z, var_g=None, var_z=None,
                     wcs=None, title=None, settings=None, truth=None, bands=("blue", "red"),
                     zeropoints=None, dpi=100):
    """Draw the diagnostic figure of one catalogue row to ``path`` (PNG).

    Parameters
    ----------
    path : str or path-like
    g, z : ndarray
        The object's cutouts (blue, red), as classified.
    row : mapping
        Its catalogue row (a table row or a dict of the columns of chitah.columns).
    pixel_scale : float
        Arcsec per pixel.
    psf_g, psf_z : ndarray
        The cutouts' PSFs.
    var_g, var_z : ndarray, optional
    wcs : astropy.wcs.WCS, optional
        The cutout's WCS, for the North/East arrows.
    title : str, optional
        The heading (the row's id without).
    settings : Settings, optional
        Those the object was classified with (and its chi^2 thresholds).
    truth : dict, optional
        What a simulated release's truth table says of it (:func:`truth_words`).
    bands : (str, str)
        Names of the blue and red bands.
    zeropoints : (float, float), optional
        Of the blue and red bands, for the colour composite (equal without).

    Returns
    -------
    dict
        What was drawn (arcsec, cutout frame): ``images`` (x, y), ``center``, ``critical``,
        ``sources`` (mapped), ``model_images`` (x, y), ``residual`` (Q less the point
        sources, pixels), ``fifth`` (x, y, flux of the brightest point source left about a
        quad), ``legend`` (the labels of the legend) and ``heading`` (its lines), for tests
        and for reuse.
    """
    ny, nx = np.shape(z)
    half = np.array([(nx - 1) / 2, (ny - 1) / 2]) * pixel_scale
    ext = [-half[0] - pixel_scale / 2, half[0] + pixel_scale / 2,
           -half[1] - pixel_scale / 2, half[1] + pixel_scale / 2]
    case = int(_value(row, "case", 0) or 0)
    drawn = {"images": None, "center": None, "critical": None, "sources": None,
             "model_images": None, "residual": None, "fifth": None, "legend": [],
             "heading": []}
    q_img = l_img = r_img = None
    replayed = replay_image_stage(g, z, psf_g, psf_z, pixel_scale,
                                  {"case": case, "flags": int(_value(row, "flags", 0) or 0)},
                                  var_g=var_g, var_z=var_z, settings=settings) if case else None
    if replayed is not None and replayed.separated is not None:
        q_img, l_img = replayed.separated
    if replayed is not None and replayed.phot is not None:
        quasar = replayed.phot
        psf = quasar.psf
        r_img, drawn["fifth"] = _residual(quasar, row, replayed.fwhm / pixel_scale,
                                          pixel_scale)
        drawn["residual"] = r_img
    blue, red = bands
    names = (f"{blue}, {red} true colour" if tuple(bands) != ("blue", "red") else "true colour",
             *(f"{b} ({which} band)" if b != which else f"{which} band"
               for b, which in zip(bands, ("blue", "red"), strict=True)),
             "lens light L", "quasar images Q and the best model",
             "Q - point sources (PSF-smoothed)")
    canvas = candidate_frame((ny, nx), pixel_scale, names)
    fig, axes = canvas.fig, canvas.axes
    canvas.reset()
    drawn["heading"], below = _heading(fig, row, title, settings, truth)
    canvas.place(top=below - 0.4 / fig.get_figheight())
    legend = []  # (handle, label) of every marker drawn

    def mark(handle, label):
        if label not in [lab for _, lab in legend]:
            legend.append((handle, label))

    canvas.show(0, true_colour(g, z, zeropoints))
    for k, img in ((1, g), (2, z), (3, l_img), (4, q_img)):
        canvas.show(k, None if img is None else _stretch(img))
    if r_img is None:
        canvas.show(5, None)
    else:  # smoothed by the PSF (what the fifth-source search sees)
        sm = fftconvolve(np.nan_to_num(r_img), psf.flip, mode="same")
        canvas.show(5, sm, vmax=float(np.nanpercentile(np.abs(sm), 99.5)) or 1.0)
    lx, ly = _value(row, "light_x"), _value(row, "light_y")
    if np.isfinite(lx):
        h = axes[3].plot(lx, ly, "+", color="red", ms=14, mew=2)[0]
        mark(h, "lens-light centroid")
        drawn["center"] = (float(lx), float(ly))
    ix, iy = np.asarray(_value(row, "img_x", [])), np.asarray(_value(row, "img_y", []))
    flux = np.asarray(_value(row, "img_flux", []), dtype=float)
    ax = axes[4]
    if ix.size and np.isfinite(ix).any():
        size = 20 + 180 * np.clip(flux / np.nanmax(np.abs(flux)), 0.05, 1)
        used = _value(row, "kind", "") != "double"  # a double's model takes the first two
        used = np.arange(ix.size) < (ix.size if used else 2)
        ax.scatter(ix[used], iy[used], s=size[used], c="tab:blue", edgecolors="white",
                   linewidths=0.8, zorder=3)
        mark(Line2D([], [], ls="none", marker="o", ms=8, mfc="tab:blue", mec="white"),
             "fitted point sources (area ~ flux)")
        if np.isfinite(ix[~used]).any():
            ax.scatter(ix[~used], iy[~used], s=size[~used], facecolors="none",
                       edgecolors="tab:cyan", linewidths=1.2, zorder=3)
            mark(Line2D([], [], ls="none", marker="o", ms=8, mfc="none", mec="tab:cyan",
                        mew=1.2), "other point sources (not in the model)")
        drawn["images"] = (ix, iy)
    te = _value(row, "theta_e")
    if np.isfinite(te):
        _draw_model(ax, row, te, ix, iy, drawn, mark)
    if drawn["images"] is not None and r_img is not None:
        axes[5].scatter(*drawn["images"], s=60, facecolors="none", edgecolors="lime",
                        linewidths=1.2, zorder=3)
        mark(Line2D([], [], ls="none", marker="o", ms=8, mfc="none", mec="lime", mew=1.2),
             "point sources (on the residual)")
    if drawn["fifth"] is not None:
        h = axes[5].plot(*drawn["fifth"][:2], "x", color="magenta", ms=12, mew=2)[0]
        mark(h, "brightest point source left")
    for a in axes[:6]:  # (markers beyond the cutout must not move its limits)
        a.set_xlim(ext[0], ext[1])
        a.set_ylim(ext[2], ext[3])
    _scale_bar(axes[1], ext)
    if wcs is not None:
        _compass(axes[2], wcs, ext, pixel_scale, (nx, ny))
    _text(axes[6], row)
    ax = canvas.legend_ax
    if legend:
        leg = ax.legend(*zip(*legend, strict=True), loc="upper left", fontsize=9,
                        title="markers", title_fontsize=10, facecolor="0.2", framealpha=1,
                        labelcolor="white", borderaxespad=0.0)
        leg.get_title().set_color("white")
    drawn["legend"] = [lab for _, lab in legend]
    canvas.save(path, dpi)
    return drawn


def _draw_model(ax, row, te, ix, iy, drawn, mark):
    """The best model on the Q panel: critical curve, caustic and cut, the images mapped to
    the source plane, the model's images of its source, the mass centre."""
    kind = _value(row, "kind", "")
    q, pa = float(_value(row, "q", 1.0)), float(_value(row, "pa", 0.0))
    cen = (float(_value(row, "mass_x", 0.0)), float(_value(row, "mass_y", 0.0)))
    g1, g2 = float(_value(row, "gamma1", 0.0) or 0.0), float(_value(row, "gamma2", 0.0) or 0.0)
    g1, g2 = (0.0 if not np.isfinite(g1) else g1), (0.0 if not np.isfinite(g2) else g2)
    phi = np.deg2rad(pa)
    cx, cy = critical_curve(te, q, phi, cen, g1, g2)
    (kx, ky), (ux, uy) = caustics(te, q, phi, cen, g1, g2)
    mark(ax.plot(cx, cy, "r-", lw=1.4)[0], "critical curve")
    mark(ax.plot(kx, ky, "-", color="orange", lw=1.0)[0], "caustic (source plane)")
    if q < 0.999:
        mark(ax.plot(ux, uy, "--", color="orange", lw=0.8)[0], "cut (source plane)")
    drawn["critical"] = (cx, cy)
    h = ax.plot(*cen, "x", color="red", ms=7, mew=1.5)[0]
    mark(h, "mass centre")
    k = 4 if kind == "quad" else 2
    good = np.isfinite(ix[:k])
    bx, by, *_ = lens_map(ix[:k][good], iy[:k][good], te, q, phi, cen, g1, g2)
    h = ax.plot(bx, by, "s", mfc="none", mec="lime", ms=7, mew=1.5)[0]
    mark(h, "images mapped to the source plane")
    drawn["sources"] = (bx, by)
    sx, sy = float(_value(row, "source_x")), float(_value(row, "source_y"))
    if np.isfinite(sx) and np.isfinite(sy):
        try:
            m = solve_lens_equation(sx, sy, te, q, phi, cen, g1, g2)
        except (ValueError, FloatingPointError, np.linalg.LinAlgError):
            m = None
        if m is not None and len(m):
            h = ax.plot(m.x, m.y, "D", mfc="none", mec="yellow", ms=9, mew=1.3, zorder=4)[0]
            mark(h, "model images of its source")
            drawn["model_images"] = (m.x, m.y)


def _heading(fig, row, title, settings, truth):
    """The figure's heading: the title, the verdict, the truth, the warning flags (red).
    Returns its lines and where it ends (figure fraction)."""
    oid = str(_value(row, "id", "") or "")
    lines = [(title or oid, "black", 14, "bold"), (verdict(row, settings), "black", 11.5,
                                                   "normal")]
    words = truth_words(truth, candidate=bool(_value(row, "is_lens", False)))
    if words:
        lines.append((words[0], words[1], 11.5, "bold"))
    warn = [f"{n}: {FLAG_NOTES[n][1]}" for n in flag_names(_value(row, "flags", 0))
            if FLAG_NOTES.get(n, (False,))[0]]
    for w in warn:
        lines.append(("WARNING " + w, WARNING_COLOUR, 10.5, "bold"))
    y = 0.985
    for text, colour, size, weight in lines:
        fig.text(0.5, y, text, ha="center", va="top", color=colour, fontsize=size,
                 fontweight=weight)
        y -= (size + 4.5) / 72 / fig.get_figheight()
    return [t for t, *_ in lines], y


def _scale_bar(ax, ext):
    x0, y0 = ext[0] + 0.08 * (ext[1] - ext[0]), ext[2] + 0.08 * (ext[3] - ext[2])
    ax.plot([x0, x0 + 1.0], [y0, y0], color="yellow", lw=3)
    ax.text(x0 + 0.5, y0 + 0.15, '1"', color="yellow", ha="center", va="bottom", fontsize=9)


def _compass(ax, wcs, ext, scale, shape):
    nx, ny = shape
    c = np.array([(nx - 1) / 2, (ny - 1) / 2])
    ra, dec = wcs.wcs_pix2world([c[0]], [c[1]], 0)
    base = np.array([ext[1] - 0.18 * (ext[1] - ext[0]), ext[2] + 0.18 * (ext[3] - ext[2])])
    for dra, ddec, label in ((0.0, 1.0, "N"), (1.0, 0.0, "E")):
        x, y = wcs.wcs_world2pix(ra + dra / 3600 / np.cos(np.deg2rad(dec)), dec + ddec / 3600, 0)
        d = (np.array([x[0], y[0]]) - c) * scale
        d = d / np.hypot(*d) * 1.0
        ax.annotate("", xy=base + d, xytext=base, arrowprops={"arrowstyle": "->",
                                                              "color": "cyan"})
        ax.text(*(base + 1.3 * d), label, color="cyan", ha="center", va="center", fontsize=9)


def _text(ax, row):
    ax.axis("off")
    fmt = [("id", "{}"), ("kind", "{}"), ("case", "{}"), ("status", "{}"), ("chi2", None),
           ("chi2_src", None), ("chi2_c", None), ("theta_e", '{:.3f}"'), ("q", "{:.2f}"),
           ("pa", "{:.0f} deg"), ("b4_b1", "{:.2f}"), ("theta12", "{:.0f} deg"),
           ("ext_frac", "{:.2f}"), ("is_lens", "{}")]
    lines = []
    for key, f in fmt:
        v = _value(row, key, None)
        if v is None:
            continue
        try:
            lines.append(f"{key:10s} {format_chi2(v) if f is None else f.format(v)}")
        except (TypeError, ValueError):
            lines.append(f"{key:10s} {v}")
    names = flag_names(_value(row, "flags", 0))
    if names:
        wrapped = textwrap.wrap(", ".join(names), 30)
        lines += [f"{'flags' if i == 0 else '':10s} {w}" for i, w in enumerate(wrapped)]
    ax.text(0.1, 1.0, "\n".join(lines), va="top", ha="left", family="monospace", fontsize=9.5,
            transform=ax.transAxes)


def contact_sheet(path, cutouts, labels, *, ncol=8, title="", dpi=100, frames=None,
                  legend=(), zeropoints=None):
    """A grid of true-colour thumbnails (:func:`true_colour`) with labels, as PNG.

    Parameters
    ----------
    path : str or path-like
    cutouts : list of (ndarray, ndarray)
        Blue and red cutouts.
    labels : list of str
        Under each thumbnail (9 pt; lines with ``WARNING`` in red).
    frames : list of str or None, optional
        A frame colour per thumbnail (None: no frame), e.g. injected lens / false candidate.
    legend : list of (colour, words)
        What the frame colours mean, under the grid.
    zeropoints : (float, float), optional
        Of the blue and red bands.
    """
    n = len(cutouts)
    ncol = max(1, min(ncol, n))
    nrow = max(1, int(np.ceil(n / ncol)))
    lines = max([1] + [sum(not p.startswith("WARNING") for p in str(lab).split("\n"))
                       for lab in labels])
    thumb, gap = 1.7, 0.2  # inches
    label_h = 0.17 * lines + 0.06
    head, foot = (0.5 if title else 0.15), (0.45 if legend else 0.1)
    width = max(ncol * (thumb + gap) + gap, 6.0)
    height = head + nrow * (label_h + thumb + gap) + foot
    fig = plt.figure(figsize=(width, height))
    x0 = (width - ncol * (thumb + gap) + gap) / 2
    frames = list(frames) if frames is not None else [None] * n
    for k, ((g, z), label, frame) in enumerate(zip(cutouts, labels, frames, strict=False)):
        row, col = divmod(k, ncol)
        top = height - head - row * (label_h + thumb + gap) - label_h
        ax = fig.add_axes([(x0 + col * (thumb + gap)) / width, (top - thumb) / height,
                           thumb / width, thumb / height])
        ax.set_xticks([])
        ax.set_yticks([])
        ax.imshow(true_colour(g, z, zeropoints), origin="lower", interpolation="nearest")
        for sp in ax.spines.values():
            sp.set_visible(frame is not None)
            if frame is not None:
                sp.set_color(frame)
                sp.set_linewidth(4)
        parts = str(label).split("\n")
        ax.set_title("\n".join(p for p in parts if not p.startswith("WARNING")), fontsize=9,
                     pad=4, color=frame if frame is not None else "black", linespacing=1.1,
                     y=1.0)
        warn = [p for p in parts if p.startswith("WARNING")]
        if warn:
            ax.text(0.5, 0.04, "\n".join(w.replace("WARNING ", "! ") for w in warn),
                    transform=ax.transAxes, ha="center", va="bottom", fontsize=9,
                    color="white", fontweight="bold",
                    bbox={"facecolor": WARNING_COLOUR, "edgecolor": "none", "pad": 1.5})
    if not n:
        fig.text(0.5, 0.5, "no candidates", ha="center", va="center", fontsize=12)
    if title:
        fig.text(0.5, 1 - 0.12 / height, title, ha="center", va="top", fontsize=12)
    for k, (colour, words) in enumerate(legend):
        fig.text(0.5 + (k - (len(legend) - 1) / 2) * 1.8 / width, 0.12 / height, words,
                 ha="center", va="bottom", fontsize=10, color="white", fontweight="bold",
                 bbox={"facecolor": colour, "edgecolor": "none", "pad": 3})
    fig.savefig(path, dpi=dpi)
    plt.close(fig)


def true_colour(g, z, zeropoints=None, *, stretch=7.0, Q=8.0):
    """A true-colour RGB image (floats in 0-1) of a blue and a red cutout:
    :func:`astropy.visualization.make_lupton_rgb` with red = z, green = the mean of the two,
    blue = g, on one common asinh stretch (``stretch`` times the noise of the mean image,
    softening ``Q``): the colour is the object's g - z, not each band's signal-to-noise.

    ``zeropoints`` (blue, red) put the bands on one flux scale (taken equal without); each
    band's sky (its median) is taken off first.
    """
    from astropy.visualization import ManualInterval, make_lupton_rgb

    g = np.nan_to_num(np.asarray(g, float))
    z = np.nan_to_num(np.asarray(z, float))
    if zeropoints is not None and all(np.isfinite(zeropoints)):
        zp_g, zp_z = (float(v) for v in zeropoints)
        g = g * 10 ** (-0.4 * (zp_g - zp_z))
    g, z = g - np.median(g), z - np.median(z)
    mean = 0.5 * (g + z)
    noise = 1.4826 * np.median(np.abs(mean - np.median(mean)))
    if not noise > 0:
        noise = float(np.max(np.abs(mean))) / 100 or 1.0
    with np.errstate(invalid="ignore", divide="ignore"):  # 0/0 where the sky is zero
        return make_lupton_rgb(z, mean, g, interval=ManualInterval(vmin=0, vmax=None),
                               stretch=stretch * noise, Q=Q, output_dtype=np.float64)


def chi2_figure(path, chi2, kind, chi2_quad=4.0, chi2_double=1.0, title="", is_lens=None):
    """Histograms of chi^2 of the potential quads and doubles, the lens candidates among
    them (``is_lens``, those that passed every check too) and the thresholds marked."""
    chi2 = np.asarray(chi2, float)
    kind = np.asarray(kind).astype(str)
    lens = np.zeros(chi2.shape, bool) if is_lens is None else np.asarray(is_lens, bool)
    lo, hi = 1e-3, 1e3
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2))
    bins = np.geomspace(lo, hi, 49)
    low = high = False
    for ax, k, th in ((axes[0], "quad", chi2_quad), (axes[1], "double", chi2_double)):
        sel = (kind == k) & np.isfinite(chi2)
        v = chi2[sel]
        low, high = low or bool(np.any(v < lo)), high or bool(np.any(v > hi))
        colour = "tab:red" if k == "quad" else "tab:blue"
        ax.hist(np.clip(v, lo, hi), bins=bins, color=colour, alpha=0.35,
                label=f"every {k} fit ({len(v)})")
        if is_lens is not None:
            c = chi2[sel & lens]
            ax.hist(np.clip(c, lo, hi), bins=bins, color=colour, alpha=0.95,
                    label=f"lens candidates ({len(c)})")
        ax.axvline(th, color="k", ls="--", label=rf"threshold $\chi^2_{{th}} = {th:g}$")
        ax.set_xscale("log")
        ax.set_xlabel(r"$\chi^2$ (Eq. 10)")
        below = int(np.sum(v < th))
        sub = f"potential {k}s: {below} of {len(v)} below the threshold"
        if is_lens is not None:
            sub += f",\n{int(np.sum(sel & lens))} lens candidates after the checks"
        ax.set_title(sub, fontsize=10.5)
        ax.legend(fontsize=9)
        ax.yaxis.set_major_locator(MaxNLocator(integer=True))
    axes[0].set_ylabel("objects")
    heading = title or r"$\chi^2$ of the fitted objects"
    edges = [f"below {lo:g} drawn at {lo:g}"] * low + [f"above {hi:g} at {hi:g}"] * high
    if edges:
        heading += r" ($\chi^2$ " + ", ".join(edges) + ")"
    fig.suptitle(heading, fontsize=12)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
