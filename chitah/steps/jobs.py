"""The workflow's per-tile steps run over a chunk of tiles (:mod:`chitah.steps.chunk`):
what ``workflow/scripts/{detect,psf,preselect,cutouts,classify}.py`` call.

Every tile's files sit where :class:`Layout` puts them; each function runs one step for
each tile of a chunk that needs it (:func:`chitah.steps.chunk.run_chunk`) and writes the
chunk's manifest.
"""

from __future__ import annotations

from dataclasses import dataclass

from .chunk import run_chunk

__all__ = ["Layout", "classify_chunk", "cutouts_chunk", "detect_chunk", "preselect_chunk",
           "psf_chunk"]


@dataclass(frozen=True)
class Layout:
    """Where a release's per-tile files are (relative to the workflow's directory).

    ``results/<release>/<step>/<tile>.<ext>`` (PSFs ``psf/<tile>_<band>.{fits,json}``) and
    ``logs/<release>/<step>/<tile>.log``; the chunks' manifests
    ``results/<release>/<step>/_chunks/<chunk>.json``.
    """

    release: str
    blue: str = "g"
    red: str = "z"

    def _r(self, step, name):
        return f"results/{self.release}/{step}/{name}"

    def detections(self, tile):
        return self._r("detect", f"{tile}.ecsv")

    def psf(self, tile, band):
        """(FITS, JSON) of a tile's PSF in ``band``."""
        return self._r("psf", f"{tile}_{band}.fits"), self._r("psf", f"{tile}_{band}.json")

    def preselected(self, tile):
        return self._r("preselect", f"{tile}.ecsv")

    def stack(self, tile):
        return self._r("cutouts", f"{tile}.h5")

    def catalogue(self, tile):
        return self._r("classify", f"{tile}.h5")

    def log(self, step, tile):
        return f"logs/{self.release}/{step}/{tile}.log"

    def manifest(self, step, chunk):
        return self._r(step, f"_chunks/{chunk}.json")

    def outputs(self, step, tile):
        """Every file ``step`` writes for ``tile``."""
        if step == "psf":
            return [*self.psf(tile, self.blue), *self.psf(tile, self.red)]
        return [{"detect": self.detections, "preselect": self.preselected,
                 "cutouts": self.stack, "classify": self.catalogue}[step](tile)]


def _run(step, layout, tiles, run_tile, inputs, options, manifest, stream=None):
    return run_chunk(step, tiles, run_tile, outputs=lambda t: layout.outputs(step, t),
                     inputs=inputs, options=options, manifest=manifest,
                     logs=lambda t: layout.log(step, t), stream=stream)


def _files(tile_files, tile):
    """The image, noise and mask files of a tile in both bands."""
    f = tile_files.get(tile, {})
    return [*f.get("blue", []), *f.get("red", [])]


def detect_chunk(layout, tiles, release_dir, tile_files, manifest, *, zeropoint=None,
                 options=None, stream=None):
    """Detection and forced photometry (:func:`chitah.steps.tile.detect_step`) per tile.

    ``tile_files``: ``{tile: {"blue": [paths], "red": [paths]}}``, the files each tile's
    step reads (its inputs' record)."""
    from .tile import detect_step

    options = dict(options or {})

    def one(tile):
        n = detect_step(release_dir, tile, layout.blue, layout.red, layout.detections(tile),
                        zeropoint=zeropoint, record_failure=True, **options)
        return {"sources": n}

    return _run("detect", layout, tiles, one, lambda t: _files(tile_files, t),
                {"zeropoint": zeropoint, **options}, manifest, stream)


def psf_chunk(layout, tiles, release_dir, tile_files, manifest, *, options=None,
              user_psf=None, stream=None):
    """The PSF of both bands of each tile (:func:`chitah.steps.tile.psf_step`).

    ``user_psf``: ``{band: pattern with {tile}}`` of a user's PSF files, or None."""
    from .tile import psf_step

    options = dict(options or {})
    user_psf = user_psf or {}

    def user(tile, band):
        return user_psf[band].format(tile=tile) if user_psf.get(band) else None

    def one(tile):
        out = {}
        for band in (layout.blue, layout.red):
            out[band] = psf_step(release_dir, tile, band, layout.detections(tile),
                                 *layout.psf(tile, band), user_psf=user(tile, band),
                                 record_failure=True, **options)
        return out

    def inputs(tile):
        return [*_files(tile_files, tile), layout.detections(tile),
                user(tile, layout.blue), user(tile, layout.red)]

    return _run("psf", layout, tiles, one, inputs, {"user_psf": user_psf, **options},
                manifest, stream)


def preselect_chunk(layout, tiles, release_dir, tile_files, manifest, *, cuts, catalogue=None,
                    stream=None):
    """Potential lens galaxies of each tile (:func:`chitah.steps.tile.preselect_step`).

    ``catalogue``: a pattern with ``{tile}`` of a user's catalogue per tile, or None."""
    from .tile import preselect_step

    cuts = dict(cuts)

    def cat(tile):
        return catalogue.format(tile=tile) if catalogue else None

    def one(tile):
        return preselect_step(release_dir, tile, layout.blue, layout.red,
                              layout.detections(tile), layout.psf(tile, layout.blue)[0],
                              layout.psf(tile, layout.red)[0], dict(cuts),
                              layout.preselected(tile), catalogue=cat(tile),
                              record_failure=True)

    def inputs(tile):
        return [*_files(tile_files, tile), layout.detections(tile),
                *layout.psf(tile, layout.blue), *layout.psf(tile, layout.red), cat(tile)]

    return _run("preselect", layout, tiles, one, inputs, {"cuts": cuts,
                                                          "catalogue": catalogue},
                manifest, stream)


def cutouts_chunk(layout, tiles, release_dir, tile_files, manifest, *, size, stream=None):
    """The cutout stack of each tile (:func:`chitah.steps.tile.cutout_step`)."""
    from .tile import cutout_step

    def one(tile):
        n = cutout_step(release_dir, tile, layout.blue, layout.red, layout.preselected(tile),
                        layout.psf(tile, layout.blue)[0], layout.psf(tile, layout.red)[0],
                        size, layout.stack(tile), record_failure=True)
        return {"cutouts": n}

    def inputs(tile):
        return [*_files(tile_files, tile), layout.preselected(tile),
                *layout.psf(tile, layout.blue), *layout.psf(tile, layout.red)]

    return _run("cutouts", layout, tiles, one, inputs, {"size": size}, manifest, stream)


def classify_chunk(layout, tiles, manifest, *, settings, jobs=1, progress=None, stream=None):
    """Classify each tile's cutout stack (:func:`chitah.steps.classify.classify_stack`).

    ``settings``: a :class:`chitah.method.settings.Settings` field dict; ``progress``:
    ``progress(tile)`` makes the progress reporter factory of a tile's classification."""
    from ..method.settings import Settings
    from .classify import classify_stack

    s = Settings.from_dict(dict(settings))

    def one(tile):
        summary = classify_stack(layout.stack(tile), layout.catalogue(tile), settings=s,
                                 jobs=jobs, chunk_size=16,
                                 progress=progress(tile) if progress else False)
        return summary

    return _run("classify", layout, tiles, one, lambda t: [layout.stack(t)], s.to_dict(),
                manifest, stream)
