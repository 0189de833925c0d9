"""The frame of the candidate figure, built and drawn once per layout and process.

A release draws a figure for every candidate (a thousand per square degree at today's
false-candidate rate).  Making a figure's seven axes, their ticks and the colour bar took
a third of each figure's time, and drawing their ticks, labels and titles another third.
:func:`frame` keeps one :class:`Frame` per layout (cutout shape, pixel scale, panel names)
in the process; :meth:`Frame.reset` removes what the previous candidate drew (its
markers, texts, heading, legend), and :meth:`Frame.save` draws only the images and what
belongs to this candidate over the frame's pixels, drawn once per layout (the panels move
with the heading's lines).  The figure is the one drawn afresh, pixel for pixel
(tests/evaluation/test_figures.py): 0.32 -> 0.16 CPU-s a figure of the survey bench.
"""

from __future__ import annotations

import os

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from PIL import Image

__all__ = ["Frame", "frame"]

#: Size (inches) of the candidate figure; pixels are this times its ``dpi``.
FIGSIZE = (14, 8.2)
#: The dots per inch the frame is drawn at (a figure saved at another is drawn whole).
DPI = 100
#: Frames kept per process (layouts: cutout shape, pixel scale, bands), and backgrounds
#: per frame (headings of different heights), each ~4.6 MB: the oldest go first.
MAX_FRAMES, MAX_BACKGROUNDS = 4, 8

_FRAMES: dict = {}
# a forked worker (the gallery's processes) makes its own: a frame holds fonts whose file
# it would share with its parent, and FreeType then reads glyphs at the other's offset
if hasattr(os, "register_at_fork"):  # (POSIX; elsewhere workers are spawned, not forked)
    os.register_at_fork(after_in_child=_FRAMES.clear)


class Frame:
    """One figure of two rows of panels: six image panels (``axes[:6]``), the numbers
    (``axes[6]``) and the legend (``legend_ax``), with whole-arcsec ticks and a colour
    bar on the sixth panel.

    Parameters
    ----------
    shape : (int, int)
        Cutout shape (ny, nx).
    pixel_scale : float
        Arcsec per pixel.
    names : sequence of str
        The titles of the six image panels.
    """

    def __init__(self, shape, pixel_scale, names):
        ny, nx = shape
        half = np.array([(nx - 1) / 2, (ny - 1) / 2]) * pixel_scale
        self.ext = [-half[0] - pixel_scale / 2, half[0] + pixel_scale / 2,
                    -half[1] - pixel_scale / 2, half[1] + pixel_scale / 2]
        ext = self.ext
        # not pyplot's: a figure kept for the process must not count as an open one
        self.fig = fig = Figure(figsize=FIGSIZE, dpi=DPI)  # (not rcParams': see save)
        FigureCanvasAgg(fig)
        self.grid = fig.add_gridspec(2, 4, left=0.05, right=0.985, bottom=0.06, top=0.85,
                                     wspace=0.3, hspace=0.16)
        self.axes = [fig.add_subplot(self.grid[i, j]) for i in range(2)
                     for j in range(3 if i else 4)]
        self.legend_ax = fig.add_subplot(self.grid[1, 3])
        self.legend_ax.axis("off")
        self.axes[6].axis("off")
        # whole arcsec, about five to a side (each tick is four artists)
        step = max(1, int(np.ceil((ext[1] - ext[0]) / 5)))
        ticks = np.arange(np.ceil(ext[0] / step) * step, ext[1], step)
        blank = np.zeros((ny, nx))
        self.images = []
        for k, (ax, name) in enumerate(zip(self.axes[:6], names, strict=True)):
            if k == 0:
                im = ax.imshow(np.zeros((ny, nx, 3)), origin="lower", extent=ext,
                               interpolation="nearest")
            elif k == 5:
                im = ax.imshow(blank, origin="lower", cmap="RdBu_r", extent=ext,
                               interpolation="nearest", vmin=-1, vmax=1)
            else:
                im = ax.imshow(blank, origin="lower", cmap="gray", extent=ext,
                               interpolation="nearest")
            self.images.append(im)
            ax.set_title(name, fontsize=10.5, y=1.0)  # (a fixed place: no layout search)
            ax.set_aspect("equal")
            # labelled on the left and at the bottom of each row (one frame)
            ax.set_xticks(ticks, labels=[f"{t:g}" for t in ticks] if k >= 4 else [])
            ax.set_yticks(ticks, labels=[f"{t:g}" for t in ticks] if k in (0, 4) else [])
            ax.tick_params(labelsize=8)
            ax.set_xlim(ext[0], ext[1])
            ax.set_ylim(ext[2], ext[3])
        for ax in self.axes[4:6]:
            ax.set_xlabel('x (arcsec)', fontsize=9)
        for ax in (self.axes[0], self.axes[4]):
            ax.set_ylabel('y (arcsec)', fontsize=9)
        self.cax = self.axes[5].inset_axes([1.03, 0.0, 0.05, 1.0])
        cb = fig.colorbar(self.images[5], cax=self.cax)
        cb.set_label("residual (Q units, PSF-smoothed)", fontsize=9)
        cb.ax.tick_params(labelsize=8)
        self._backgrounds = {}

    def reset(self):
        """Remove what the last candidate drew (its markers, texts, heading and legend)."""
        for ax in (*self.axes, self.legend_ax):
            for artist in (*ax.lines, *ax.collections, *ax.texts, *ax.patches):
                artist.remove()
            if ax.get_legend() is not None:
                ax.get_legend().remove()
        for t in list(self.fig.texts):
            t.remove()

    def place(self, top):
        """The panels end at ``top`` (figure fraction: under the heading)."""
        if self.grid.top != top:
            self.grid.update(top=top)
            # (GridSpec.update moves the axes of pyplot's figures only)
            for ax in (*self.axes, self.legend_ax):
                ax.set_position(ax.get_subplotspec().get_position(self.fig))
                ax.apply_aspect()  # (drawing the artists alone does not)

    def show(self, k, img, *, vmax=None):
        """Panel ``k`` shows ``img`` (RGB for panel 0; with ``vmax`` symmetric limits, else
        its range), or "no separation" on grey where ``img`` is None."""
        ax, im = self.axes[k], self.images[k]
        if k == 5:
            self.cax.set_visible(img is not None)
        if img is None:
            im.set_visible(False)
            ax.set_facecolor("0.85")
            ax.text(0.5, 0.5, "no separation", ha="center", va="center", fontsize=11,
                    transform=ax.transAxes)
            return
        im.set_visible(True)
        ax.set_facecolor("white")
        im.set_data(img)
        if vmax is not None:
            im.set_clim(-vmax, vmax)
        elif k:
            fin = np.asarray(img)[np.isfinite(img)]
            im.set_clim(*((fin.min(), fin.max()) if fin.size else (0.0, 1.0)))

    def _dynamic(self):
        """What changes from one candidate to the next: everything in the panels, the
        colour bar (its ticks follow the limits), the heading and the legend."""
        out = [*self.images, self.cax, *self.fig.texts]
        for ax in self.axes[:6]:  # (drawn over the images)
            out += list(ax.spines.values())
        for ax in (*self.axes, self.legend_ax):
            out += [*ax.lines, *ax.collections, *ax.texts, *ax.patches]
            if ax.get_legend() is not None:
                out.append(ax.get_legend())
        return out

    def _background(self):
        """The pixels of the frame alone (axes, ticks, titles, labels) at this layout,
        drawn once."""
        key = self.grid.top
        if key not in self._backgrounds:
            dynamic = self._dynamic()
            shown = [a.get_visible() for a in dynamic]
            for a in dynamic:
                a.set_visible(False)
            try:
                self.fig.canvas.draw()
                region = self.fig.canvas.copy_from_bbox(self.fig.bbox)
            finally:  # (a drawing error must not leave the frame's axes hidden)
                for a, v in zip(dynamic, shown, strict=True):
                    a.set_visible(v)
            if len(self._backgrounds) >= MAX_BACKGROUNDS:
                self._backgrounds.pop(next(iter(self._backgrounds)))
            self._backgrounds[key] = region
        return self._backgrounds[key]

    def save(self, path, dpi):
        """Write the figure to ``path`` as PNG: the frame's pixels (drawn once per layout)
        and, over them, what belongs to this candidate (a third of the time of drawing
        it all; zlib level 1, a fifth of the time of level 6 for ~5% more bytes).  At a
        ``dpi`` other than the figure's, all of it is drawn."""
        if dpi != self.fig.dpi:
            self.fig.savefig(path, dpi=dpi, pil_kwargs={"compress_level": 1})
            self._backgrounds.clear()  # (the canvas's renderer was made anew)
            return
        canvas = self.fig.canvas
        canvas.restore_region(self._background())
        for ax in self.axes[:6]:
            ax.draw_artist(ax.patch)
            # in the order Axes.draw has (stable in zorder, then as added); the spines
            # are the frame's, but drawn over the images (half their width is inside)
            drawn = {*ax.images, *ax.lines, *ax.collections, *ax.texts, *ax.patches,
                     *ax.spines.values()}
            for a in sorted((a for a in ax.get_children() if a in drawn),
                            key=lambda a: a.get_zorder()):
                ax.draw_artist(a)
        if self.cax.get_visible():
            self.cax.draw(canvas.get_renderer())
        for t in self.axes[6].texts:
            self.axes[6].draw_artist(t)
        if self.legend_ax.get_legend() is not None:
            self.legend_ax.draw_artist(self.legend_ax.get_legend())
        for t in self.fig.texts:
            self.fig.draw_artist(t)
        # opaque: RGB, a quarter fewer bytes to compress
        Image.fromarray(np.asarray(canvas.buffer_rgba())[..., :3]).save(
            path, format="png", compress_level=1, dpi=(dpi, dpi))


def frame(shape, pixel_scale, names):
    """The :class:`Frame` of this layout, made on first use in this process."""
    key = (tuple(int(v) for v in shape), round(float(pixel_scale), 6), tuple(names))
    if key not in _FRAMES:
        if len(_FRAMES) >= MAX_FRAMES:
            _FRAMES.pop(next(iter(_FRAMES)))
        _FRAMES[key] = Frame(shape, pixel_scale, names)
    return _FRAMES[key]
