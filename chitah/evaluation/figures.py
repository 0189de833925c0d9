"""The diagnostic figure of one object (the views of the paper's Figures 2, 4, 6 and 12).

Panels: the blue and red cutouts; the separated lens light ``L`` with its centroid (red
cross); the quasar image ``Q`` with the fitted point sources (blue dots, area ~ flux), the
best model's critical curve and caustics (red, analytic) and the images mapped to the
source plane (green squares); ``Q`` less the point sources (and whatever else the
classification fitted to it: the figure replays its image stage), smoothed by the PSF, with the
brightest point source left about a quad lens (magenta cross,
:func:`chitah.method.pointsources.fifth_source`); and the numbers.  Images use an asinh
stretch; with a WCS, North and East arrows; a 1" scale bar.
"""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from ..lensmodel.critical import caustics, critical_curve
from ..lensmodel.solve import lens_map
from ..method.classify import replay_image_stage
from ..method.fftconv import fftconvolve
from ..method.pointsources import fifth_source, point_model

__all__ = ["candidate_figure", "chi2_figure", "contact_sheet", "separated_images"]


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
    quad lens (arcsec, cutout frame; None unless a quad), as
    :class:`chitah.method.checks.FifthSource` measures it."""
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
                     wcs=None, title=None, settings=None, dpi=100):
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
    settings : Settings, optional
        Those the object was classified with.

    Returns
    -------
    dict
        What was drawn (arcsec, cutout frame): ``images`` (x, y), ``center``, ``critical``,
        ``sources`` (mapped), ``residual`` (Q less the point sources, pixels) and
        ``fifth`` (x, y, flux of the brightest point source left about a quad), for tests
        and for reuse.
    """
    ny, nx = np.shape(z)
    half = np.array([(nx - 1) / 2, (ny - 1) / 2]) * pixel_scale
    ext = [-half[0] - pixel_scale / 2, half[0] + pixel_scale / 2,
           -half[1] - pixel_scale / 2, half[1] + pixel_scale / 2]
    case = int(_value(row, "case", 0) or 0)
    drawn = {"images": None, "center": None, "critical": None, "sources": None,
             "residual": None, "fifth": None}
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
    fig, axes = plt.subplots(1, 6, figsize=(20, 3.8),
                             gridspec_kw={"width_ratios": [1, 1, 1, 1, 1, 0.9]})
    names = ("blue", "red", "lens light L", "quasar images Q", "Q - point sources (smoothed)")
    for k, (ax, img, name) in enumerate(zip(axes[:5], (g, z, l_img, q_img, r_img), names,
                                            strict=True)):
        if img is None:
            ax.text(0.5, 0.5, "no separation", ha="center", va="center",
                    transform=ax.transAxes)
        elif k == 4:  # smoothed by the PSF (what the fifth-source search sees)
            sm = fftconvolve(np.nan_to_num(img), psf.flip, mode="same")
            v = float(np.nanpercentile(np.abs(sm), 99.5)) or 1.0
            ax.imshow(sm, origin="lower", cmap="RdBu_r", extent=ext, interpolation="nearest",
                      vmin=-v, vmax=v)
        else:
            ax.imshow(_stretch(img), origin="lower", cmap="gray", extent=ext,
                      interpolation="nearest")
        ax.set_title(name, fontsize=10)
        ax.set_xlabel('x (")')
    if drawn["fifth"] is not None:
        axes[4].plot(*drawn["fifth"][:2], "x", color="magenta", ms=12, mew=2)
    axes[0].set_ylabel('y (")')
    lx, ly = _value(row, "light_x"), _value(row, "light_y")
    if np.isfinite(lx):
        axes[2].plot(lx, ly, "r+", ms=14, mew=2)
        drawn["center"] = (float(lx), float(ly))
    ix, iy = np.asarray(_value(row, "img_x", [])), np.asarray(_value(row, "img_y", []))
    flux = np.asarray(_value(row, "img_flux", []), dtype=float)
    ax = axes[3]
    if ix.size and np.isfinite(ix).any():
        size = 20 + 180 * np.clip(flux / np.nanmax(np.abs(flux)), 0.05, 1)
        ax.scatter(ix, iy, s=size, c="tab:blue", edgecolors="white", linewidths=0.8, zorder=3)
        drawn["images"] = (ix, iy)
    te = _value(row, "theta_e")
    if np.isfinite(te):
        kind = _value(row, "kind", "")
        q, pa = float(_value(row, "q", 1.0)), float(_value(row, "pa", 0.0))
        cen = (float(_value(row, "mass_x", 0.0)), float(_value(row, "mass_y", 0.0)))
        g1, g2 = float(_value(row, "gamma1", 0.0) or 0.0), float(_value(row, "gamma2", 0.0) or 0.0)
        g1, g2 = (0.0 if not np.isfinite(g1) else g1), (0.0 if not np.isfinite(g2) else g2)
        phi = np.deg2rad(pa)
        cx, cy = critical_curve(te, q, phi, cen, g1, g2)
        (kx, ky), (ux, uy) = caustics(te, q, phi, cen, g1, g2)
        ax.plot(cx, cy, "r-", lw=1.2)
        ax.plot(kx, ky, "r-", lw=0.8)
        if q < 0.999:
            ax.plot(ux, uy, "r--", lw=0.6)
        drawn["critical"] = (cx, cy)
        k = 4 if kind == "quad" else 2
        good = np.isfinite(ix[:k])
        bx, by, *_ = lens_map(ix[:k][good], iy[:k][good], te, q, phi, cen, g1, g2)
        ax.plot(bx, by, "s", mfc="none", mec="lime", ms=7, mew=1.5)
        drawn["sources"] = (bx, by)
    if drawn["images"] is not None:
        axes[4].scatter(*drawn["images"], s=60, facecolors="none", edgecolors="lime",
                        linewidths=0.8, zorder=3)
    for a in axes[:5]:
        a.set_xlim(ext[0], ext[1])
        a.set_ylim(ext[2], ext[3])
    _scale_bar(axes[0], ext)
    if wcs is not None:
        _compass(axes[1], wcs, ext, pixel_scale, (nx, ny))
    _text(axes[5], row)
    if title:
        fig.suptitle(title, fontsize=11)
    # fixed margins: tight_layout costs a third of the drawing time of a figure
    fig.subplots_adjust(left=0.04, right=0.995, bottom=0.14, top=0.85, wspace=0.22)
    fig.savefig(path, dpi=dpi)
    plt.close(fig)
    return drawn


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
    fmt = [("id", "{}"), ("kind", "{}"), ("case", "{}"), ("status", "{}"), ("chi2", "{:.3f}"),
           ("chi2_src", "{:.3f}"), ("chi2_c", "{:.3f}"), ("theta_e", '{:.3f}"'), ("q", "{:.2f}"),
           ("pa", "{:.0f} deg"), ("b4_b1", "{:.2f}"), ("theta12", "{:.0f} deg"),
           ("ext_frac", "{:.2f}"), ("fifth_frac", "{:.2f}"), ("is_lens", "{}")]
    lines = []
    for key, f in fmt:
        v = _value(row, key, None)
        if v is None:
            continue
        try:
            lines.append(f"{key:9s} {f.format(v)}")
        except (TypeError, ValueError):
            lines.append(f"{key:9s} {v}")
    ax.text(0.0, 1.0, "\n".join(lines), va="top", ha="left", family="monospace", fontsize=9,
            transform=ax.transAxes)


def contact_sheet(path, cutouts, labels, *, ncol=10, title="", dpi=80):
    """A grid of colour (blue/red composite) thumbnails with labels, as PNG."""
    n = len(cutouts)
    nrow = max(1, int(np.ceil(n / ncol)))
    fig, axes = plt.subplots(nrow, ncol, figsize=(1.6 * ncol, 1.75 * nrow + 0.4), squeeze=False)
    for ax in axes.flat:
        ax.axis("off")
    for ax, (g, z), label in zip(axes.flat, cutouts, labels, strict=False):
        ax.imshow(_composite(g, z), origin="lower", interpolation="nearest")
        ax.set_title(label, fontsize=6)
    if title:
        fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=dpi)
    plt.close(fig)


def _composite(g, z):
    sg, sz = _stretch(g), _stretch(z)
    rgb = np.stack([sz, 0.5 * (sg + sz), sg], axis=-1)
    rgb = np.nan_to_num(rgb, nan=0.0)
    hi = np.percentile(rgb, 99.5) or 1.0
    return np.clip(rgb / hi, 0, 1)


def chi2_figure(path, chi2, kind, chi2_quad=4.0, chi2_double=1.0, title=""):
    """Histograms of chi^2 of potential quads and doubles with the thresholds marked."""
    chi2 = np.asarray(chi2, float)
    kind = np.asarray(kind).astype(str)
    fig, axes = plt.subplots(1, 2, figsize=(10, 3.6))
    bins = np.geomspace(1e-3, 1e3, 49)
    for ax, k, th in ((axes[0], "quad", chi2_quad), (axes[1], "double", chi2_double)):
        v = chi2[(kind == k) & np.isfinite(chi2)]
        ax.hist(np.clip(v, 1e-3, 1e3), bins=bins, color="tab:red" if k == "quad" else
                "tab:blue", alpha=0.8)
        ax.axvline(th, color="k", ls="--", label=rf"$\chi^2_{{th}} = {th:g}$")
        ax.set_xscale("log")
        ax.set_xlabel(r"$\chi^2$")
        ax.set_title(f"potential {k}s: {len(v)} ({int(np.sum(v < th))} candidates)")
        ax.legend(fontsize=8)
    axes[0].set_ylabel("objects")
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
