"""A simulated survey release: overlapping tiles of a realistic sky with injected lenses.

The embedded default run of the workflow, and the test bench of the survey benchmark
(``benchmarks/bench_survey.py``).  What it holds, and why:

* **Tiles** on a grid of one TAN projection, each ``size`` pixels square, neighbours
  sharing ``overlap`` pixels of sky: objects in an overlap are seen by two or four tiles,
  objects near the release's outer edge by none whole.  Each tile is its own coadd (as
  DES tiles): its own PSF and noise, so an object in an overlap looks a little different
  in each tile that holds it.
* **PSF** a Moffat (beta 3.2, g wider than z) whose FWHM is drawn per tile
  (``fwhm_scatter`` rms) with a gentle gradient across the tile (``fwhm_gradient`` rms,
  edge to edge); every object is rendered with its tile's PSF at its own position.
* **Field** (:mod:`chitah.sim.field`): galaxies of both colours and all sizes to z = 24.5 and
  stars from z = 14 to 24, placed at random (they overlap as on the sky).  Stars brighter
  than the ``saturation`` level are clipped there, bleed along their columns, and are
  flagged in a ``MASK`` extension, as a survey's pipeline does.
* **Injected** lenses (:mod:`chitah.sim.simulate`: Cases 1-4 in their natural mix, bright
  quasars mostly outshining their lens in the red band) and non-lens look-alikes
  (:mod:`chitah.sim.duds`), at random positions at least 6" apart, anywhere in the release
  (overlaps and edges included).
* **Noise**: sky from the CFHTLS-like depths of :class:`chitah.sim.simulate.SurveyConfig` plus
  source Poisson noise, drawn per tile.

The truth table lists every injected object with the tile that holds it best (farthest
from its edges).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
from astropy.wcs import WCS

from ..bounds import PIXEL_SCALE_RANGE, check_fields
from ..method.psf import moffat_alpha_from_fwhm, moffat_psf
from .duds import render_dud
from .field import FieldConfig, draw_galaxies, draw_stars, render_galaxy
from .render import mag_to_flux, point_sources
from .simulate import PopulationConfig, SurveyConfig, render_lens, truth_row

__all__ = ["DemoConfig", "simulate_release", "tile_layout", "tile_names"]

_POSITIVE = (0, None, True)
#: The range of every number of :class:`DemoConfig` (see :func:`chitah.bounds.check_fields`).
_DEMO_BOUNDS = {
    "n_tiles": (1, None), "size": (100, None), "overlap": (0, None),
    "pixel_scale": PIXEL_SCALE_RANGE, "ra0": (0, 360), "dec0": (-90, 90),
    "n_quads": (0, None), "n_doubles": (0, None), "n_duds": (0, None),
    "galaxy_density": (0, None), "star_density": (0, None), "saturation": _POSITIVE,
    "fwhm_g": _POSITIVE, "fwhm_z": _POSITIVE, "fwhm_scatter": (0, None),
    "fwhm_gradient": (0, None), "moffat_beta": (1, None, True), "psf_size": (3, 501),
    "seed": (0, None),
}


@dataclass(frozen=True)
class DemoConfig:
    """The simulated release (lens and dud numbers per tile)."""

    n_tiles: int = 4
    size: int = 1500
    overlap: int = 100
    pixel_scale: float = 0.186
    ra0: float = 150.1
    dec0: float = 2.2
    n_quads: int = 6
    n_doubles: int = 6
    n_duds: int = 8
    galaxy_density: float = FieldConfig.galaxy_density
    star_density: float = FieldConfig.star_density
    saturation: float = 1.0e4      # counts per pixel (zero point 30: a z ~ 16.6 star)
    fwhm_g: float = 0.85
    fwhm_z: float = 0.72
    fwhm_scatter: float = 0.05
    fwhm_gradient: float = 0.015
    moffat_beta: float = 3.2
    psf_size: int = 31
    seed: int = 1

    def __post_init__(self):
        check_fields(self, _DEMO_BOUNDS)
        if self.psf_size % 2 == 0:
            raise ValueError(f"DemoConfig.psf_size must be odd, got {self.psf_size}")
        if not 0 <= self.overlap < self.size // 2:
            raise ValueError(f"DemoConfig.overlap must be in [0, size/2), got {self.overlap}")

    def population(self):
        """Lenses a survey can find: bright or faint, theta_e above 0.8"."""
        return PopulationConfig(theta_e=(0.8, 2.3), group_weights={"bright": 2.0, "faint": 1.0,
                                                                   "ultrafaint": 0.0})

    def field(self):
        return replace(FieldConfig(), galaxy_density=self.galaxy_density,
                       star_density=self.star_density)


def tile_names(cfg):
    """Names of the tiles."""
    return [f"demo{i:02d}" for i in range(cfg.n_tiles)]


def tile_layout(cfg):
    """``(ncol, nrow, origins, mosaic_shape)``: the grid, each tile's ``(x0, y0)`` in
    release pixels, and the release's ``(ny, nx)``."""
    ncol = int(np.ceil(np.sqrt(cfg.n_tiles)))
    nrow = int(np.ceil(cfg.n_tiles / ncol))
    step = cfg.size - cfg.overlap
    origins = [((i % ncol) * step, (i // ncol) * step) for i in range(cfg.n_tiles)]
    nx = max(x for x, _ in origins) + cfg.size
    ny = max(y for _, y in origins) + cfg.size
    return ncol, nrow, origins, (ny, nx)


def _release_wcs(cfg, shape):
    w = WCS(naxis=2)
    w.wcs.ctype = ["RA---TAN", "DEC--TAN"]
    w.wcs.crval = [cfg.ra0, cfg.dec0]
    w.wcs.crpix = [(shape[1] + 1) / 2.0, (shape[0] + 1) / 2.0]
    s = cfg.pixel_scale / 3600.0
    w.wcs.cd = [[-s, 0.0], [0.0, s]]
    return w


def _tile_wcs(wcs, x0, y0):
    w = wcs.deepcopy()
    w.wcs.crpix = [wcs.wcs.crpix[0] - x0, wcs.wcs.crpix[1] - y0]
    return w


class _PSFField:
    """Moffat PSFs of every tile: a FWHM drawn per tile (``fwhm_scatter`` rms about the
    band's mean), with a gentle gradient across it (``fwhm_gradient`` rms from one edge
    to the other); stamps cached per 0.005"."""

    def __init__(self, cfg):
        rng = np.random.default_rng([cfg.seed, 11])
        self.cfg, self.cache = cfg, {}
        self.tiles = []
        for _ in range(cfg.n_tiles):
            t = {}
            for b, base in (("g", cfg.fwhm_g), ("z", cfg.fwhm_z)):
                a = rng.uniform(0, 2 * np.pi)
                t[b] = (base + rng.normal(0, cfg.fwhm_scatter),
                        rng.normal(0, cfg.fwhm_gradient) * np.array([np.cos(a), np.sin(a)]))
            self.tiles.append(t)

    def fwhm(self, tile, band, x, y):
        """FWHM (arcsec) of tile ``tile`` at its pixel (x, y)."""
        f0, grad = self.tiles[tile][band]
        n = self.cfg.size
        return float(f0 + grad[0] * (x / n - 0.5) + grad[1] * (y / n - 0.5))

    def stamps(self, tile, x, y, size=None):
        size = size or self.cfg.psf_size
        out = {}
        for b in "gz":
            f = round(self.fwhm(tile, b, x, y) / 0.005) * 0.005
            key = (b, f, size)
            if key not in self.cache:
                alpha = moffat_alpha_from_fwhm(f / self.cfg.pixel_scale, self.cfg.moffat_beta)
                self.cache[key] = moffat_psf(size, alpha, self.cfg.moffat_beta)
            out[b] = self.cache[key]
        return out


class _Canvas:
    """The noise-free model of every tile, filled object by object: an object is rendered
    for each tile it falls on, with that tile's PSF at its position."""

    def __init__(self, cfg, psf_field):
        self.cfg, self.psf = cfg, psf_field
        _, _, self.origins, self.shape = tile_layout(cfg)
        n = cfg.size
        self.model = [{b: np.zeros((n, n)) for b in "gz"} for _ in self.origins]

    def add(self, render, X, Y, half, psf_size=None):
        """Add ``render(psfs)`` (odd stamps of half-side <= ``half`` centred on the
        integer release pixel (X, Y)) to every tile it falls on."""
        self._place(X, Y, self.render(render, X, Y, half, psf_size))

    def render(self, render, X, Y, half, psf_size=None):
        """``[(tile index, stamps)]`` of :meth:`add`, not yet added."""
        n = self.cfg.size
        out = []
        for i, (x0, y0) in enumerate(self.origins):
            if Y + half < y0 or X + half < x0 or Y - half >= y0 + n or X - half >= x0 + n:
                continue
            out.append((i, render(self.psf.stamps(i, X - x0, Y - y0, psf_size))))
        return out

    def add_many(self, tasks, jobs=1):
        """:meth:`add` of every ``(render, X, Y, half, out)`` of ``tasks`` in order, the
        stamps rendered by ``jobs`` processes (forked: the renders need not pickle) and
        added here in the tasks' order, so the tiles are the same, bit for bit, for any
        ``jobs``.  ``out`` (a dict or None) is what a render records beside its stamps
        (an injected object's truth): a worker's is copied back."""
        import multiprocessing as mp

        global _TASKS
        if jobs > 1 and len(tasks) > 1 and "fork" in mp.get_all_start_methods():
            _TASKS = (self, tasks)
            try:
                with mp.get_context("fork").Pool(jobs) as pool:
                    for k, (rendered, out) in enumerate(
                            pool.imap(_render_task, range(len(tasks)), chunksize=8)):
                        _, X, Y, _, mine = tasks[k]
                        self._place(X, Y, rendered)
                        if mine is not None:
                            mine.update(out)
            finally:
                _TASKS = None
            return
        for render, X, Y, half, _ in tasks:
            self.add(render, X, Y, half)

    def _place(self, X, Y, rendered):
        n = self.cfg.size
        for i, stamps in rendered:
            x0, y0 = self.origins[i]
            model = self.model[i]
            for b, st in stamps.items():
                h = st.shape[0] // 2
                ya, yb = Y - h - y0, Y + h + 1 - y0
                xa, xb = X - h - x0, X + h + 1 - x0
                if yb <= 0 or xb <= 0 or ya >= n or xa >= n:
                    continue
                sy, sx = slice(max(ya, 0), min(yb, n)), slice(max(xa, 0), min(xb, n))
                model[b][sy, sx] += st[sy.start - ya:sy.stop - ya, sx.start - xa:sx.stop - xa]


#: (canvas, tasks) of :meth:`_Canvas.add_many` while its forked workers run
_TASKS = None


def _render_task(k):
    canvas, tasks = _TASKS
    render, X, Y, half, out = tasks[k]
    return canvas.render(render, X, Y, half), out


def _covered(cfg, X, Y, margin=0):
    """Whether release pixels (X, Y) lie on some tile (at least ``margin`` inside it)."""
    _, _, origins, _ = tile_layout(cfg)
    X, Y = np.asarray(X, float), np.asarray(Y, float)
    n = cfg.size
    return np.any([(X >= x0 + margin) & (X <= x0 + n - 1 - margin) & (Y >= y0 + margin)
                   & (Y <= y0 + n - 1 - margin) for x0, y0 in origins], axis=0)


def _uniform_positions(rng, n, cfg, shape, margin=0):
    """``n`` positions uniform over the tiles' union (a grid may have empty cells)."""
    ny, nx = shape
    out = np.zeros((0, 2))
    while len(out) < n:
        p = np.column_stack([rng.uniform(0, nx - 1, 2 * n + 8), rng.uniform(0, ny - 1,
                                                                            2 * n + 8)])
        out = np.vstack([out, p[_covered(cfg, p[:, 0], p[:, 1], margin)]])
    return out[:n]


def _union_pixels(cfg, shape):
    ny, nx = shape
    yy, xx = np.mgrid[0:ny:10, 0:nx:10]
    return float(np.mean(_covered(cfg, xx.ravel(), yy.ravel()))) * nx * ny


def _injection_positions(rng, n, cfg, shape, min_dist):
    out = []
    for _ in range(200 * max(n, 1)):
        if len(out) == n:
            break
        p = _uniform_positions(rng, 1, cfg, shape, margin=5)[0]
        if all(np.hypot(*(p - q)) >= min_dist for q in out):
            out.append(p)
    return np.array(out).reshape(-1, 2)


def _best_tile(cfg, X, Y):
    """Index of the tile farthest from its edges at release pixel (X, Y), and that
    distance (pixels; negative outside every tile)."""
    _, _, origins, _ = tile_layout(cfg)
    d = [min(X - x0, Y - y0, x0 + cfg.size - 1 - X, y0 + cfg.size - 1 - Y) for x0, y0 in origins]
    k = int(np.argmax(d))
    return k, float(d[k])


def _saturate(img, level):
    """Clip at ``level``; spread the clipped flux along each column (a bleed trail).
    Returns the image and the mask of saturated pixels."""
    over = img > level
    if not over.any():
        return img, over
    out = img.copy()
    mask = over.copy()
    for col in np.unique(np.nonzero(over)[1]):
        rows = np.nonzero(over[:, col])[0]
        excess = float(np.sum(img[rows, col] - level))
        extra = int(np.ceil(excess / level / 2))
        lo, hi = max(rows.min() - extra, 0), min(rows.max() + extra + 1, img.shape[0])
        out[lo:hi, col] = level
        mask[lo:hi, col] = True
    return out, mask


def simulate_release(cfg, progress=None, jobs=1):
    """Every tile of the release.

    Parameters
    ----------
    cfg : DemoConfig
    progress : callable, optional
        Called with a short text at each step.
    jobs : int
        Processes rendering the field galaxies (the same tiles, bit for bit, for any
        number).

    Returns
    -------
    list of dict
        One per tile: ``name``, ``images`` and ``variances`` ({"g", "z"} float32),
        ``mask`` (uint8, non-zero = saturated or bled), ``wcs``, ``fwhm`` ({"g", "z"}
        arcsec at the tile centre), ``truth`` (dicts of the injected objects this tile
        holds best, with ``id``, ``ra``, ``dec``, ``tile``, ``edge_dist``).
    """
    rng = np.random.default_rng([cfg.seed, 1])
    _, _, origins, shape = tile_layout(cfg)
    wcs = _release_wcs(cfg, shape)
    names = tile_names(cfg)
    s = cfg.pixel_scale
    area = _union_pixels(cfg, shape) * (s / 3600.0) ** 2
    psf_field = _PSFField(cfg)
    canvas = _Canvas(cfg, psf_field)
    survey = replace(SurveyConfig(psf="moffat"), pixel_scale=s, size=81)
    pop = cfg.population()
    # injected lenses and duds
    kinds = (["quad"] * cfg.n_quads + ["double"] * cfg.n_doubles + ["dud"] * cfg.n_duds) \
        * cfg.n_tiles
    pos = _injection_positions(rng, len(kinds), cfg, shape, 6.0 / s)
    truths = [[] for _ in names]
    tasks = []
    for k, (kind, (X, Y)) in enumerate(zip(kinds, pos, strict=False)):
        out = {}

        def render(psfs, k=k, kind=kind, out=out):
            orng = np.random.default_rng([cfg.seed, 2000, k])  # the same object every tile
            if kind == "dud":
                dud = pop.dud_kinds[k % len(pop.dud_kinds)]
                stamps, extra = render_dud(orng, dud, survey, (psfs["g"], psfs["z"]))
                t = truth_row(survey.size)
                t.update(extra)
                t.update({"type": "dud", "dud_kind": dud})
            else:
                stamps, t = render_lens(orng, kind, survey, pop, (psfs["g"], psfs["z"]))
            out["truth"] = t
            return stamps

        tasks.append((render, int(round(X)), int(round(Y)), survey.size // 2, out))
    canvas.add_many(tasks, jobs)
    for k, (_, iX, iY, _, out) in enumerate(tasks):
        t = out["truth"]
        lx, ly = iX + t["light_x"] / s, iY + t["light_y"] / s
        ra, dec = wcs.wcs_pix2world([lx], [ly], 0)
        best, dist = _best_tile(cfg, lx, ly)
        x0, y0 = origins[best]
        t.update({"id": f"inj{k:04d}", "tile": names[best], "ra": float(ra[0]),
                  "dec": float(dec[0]), "x": lx - x0, "y": ly - y0, "edge_dist": dist})
        truths[best].append(t)
    if progress:
        progress(f"{len(kinds)} injected objects")
    # stars
    n_stars = rng.poisson(cfg.star_density * area)
    zmag, gz = draw_stars(rng, n_stars, cfg.field())
    for (X, Y), m, c in zip(_uniform_positions(rng, n_stars, cfg, shape), zmag, gz, strict=True):
        size = 61 if m < 18 else cfg.psf_size
        iX, iY = int(round(X)), int(round(Y))
        h = size // 2 + 1

        def star(psfs, dx=X - iX, dy=Y - iY, m=m, c=c, h=h):
            return {b: point_sources((2 * h + 1, 2 * h + 1), [h + dx], [h + dy],
                                     [mag_to_flux(m + (c if b == "g" else 0.0))], psfs[b])
                    for b in "gz"}

        canvas.add(star, iX, iY, h, psf_size=size)
    if progress:
        progress(f"{n_stars} stars")
    # field galaxies
    n_gal = rng.poisson(cfg.galaxy_density * area)
    gals = draw_galaxies(rng, n_gal, cfg.field())
    tasks = []
    for (X, Y), gal in zip(_uniform_positions(rng, n_gal, cfg, shape), gals, strict=True):
        half = int(np.clip(8 * max(gal["reff"], gal.get("bulge_reff", 0)) / s, 15, 60))
        iX, iY = int(round(X)), int(round(Y))

        def galaxy(psfs, gal=gal, dx=X - iX, dy=Y - iY, half=half):
            return render_galaxy(gal, half + dx, half + dy, (2 * half + 1,) * 2, psfs, s)

        tasks.append((galaxy, iX, iY, half, None))
    canvas.add_many(tasks, jobs)
    if progress:
        progress(f"{n_gal} field galaxies")
    sky = survey.sky_sigma()
    tiles = []
    for i, ((x0, y0), model) in enumerate(zip(origins, canvas.model, strict=True)):
        images, variances, masks = {}, {}, []
        for b, sig in zip("gz", sky, strict=True):
            var = sig**2 + np.clip(model[b], 0.0, None) / survey.gain
            noise = np.random.default_rng([cfg.seed, 13, i, "gz".index(b)]).normal(
                0.0, 1.0, var.shape)
            img = model[b] + noise * np.sqrt(var)
            img, sat = _saturate(img, cfg.saturation)
            images[b], variances[b] = img.astype(np.float32), var.astype(np.float32)
            masks.append(sat)
        cx = cy = cfg.size / 2
        tiles.append({"name": names[i], "images": images, "variances": variances,
                      "mask": {b: m.astype(np.uint8) for b, m in zip("gz", masks, strict=True)},
                      "wcs": _tile_wcs(wcs, x0, y0),
                      "fwhm": {b: psf_field.fwhm(i, b, cx, cy) for b in "gz"},
                      "truth": truths[i]})
    return tiles
