"""Bad tiles: a per-tile step whose input is bad records a failure instead of raising.

In a survey of a thousand tiles one corrupt file must not cost the release its catalogue.
Each per-tile step of the workflow (detect, psf, preselect, cutouts, classify) therefore
runs under :func:`guarded`: when its tile's input is bad it writes a small, valid
*failed* output (an empty table, PSF, stack or catalogue whose metadata hold
``status = "failed"``, the ``step`` and the ``reason``), and every later step of that tile
passes the failure on (:func:`failure_of` of its inputs) without reading the tile again.
The release catalogue is built from the other tiles and lists the failed ones with their
reasons (:func:`chitah.steps.release.aggregate_release`, ``failed_tiles``).

What is a bad tile and what is a crash
--------------------------------------
Only the errors of :data:`BAD_INPUT` are a bad tile: the input readers' errors, which
name the file and say what is wrong with it --

* :class:`chitah.io.tiles.TileError` (a ValueError): a FITS file that cannot be read or is
  truncated, no 2-D image, no celestial WCS, noise or mask planes of another shape, pixels
  that cannot be read;
* :class:`chitah.survey.starpsf.PSFError` (a ValueError): too few usable PSF stars in the
  tile (without ``psf.fallback_fwhm``), a PSFEx file without a model;
* :class:`BadInputError`: anything else a step finds wrong with a tile's input file.

Every other exception (a TypeError, an IndexError, a plain ValueError of our own code, a
MemoryError, an OSError of a full disk...) is a bug or a problem of the machine, not of
the tile: it propagates, the job fails, and Snakemake reports it as before.

A failed output is written after its inputs, so Snakemake's ``mtime`` rerun trigger (on
by default) redoes the tile, and only it, once its file is replaced by a good one.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

from ..io.tiles import TileError
from ..survey.starpsf import PSFError

__all__ = ["BAD_INPUT", "FAILED", "BadInputError", "failure_of", "guarded"]

#: ``status`` of a failed output.
FAILED = "failed"


class BadInputError(ValueError):
    """A tile's input that a step cannot use (the message names the file)."""


#: The exceptions that make a tile a recorded failure rather than a crash.
BAD_INPUT = (TileError, PSFError, BadInputError)


def failure_of(paths):
    """The failure recorded in any of the outputs ``paths`` of earlier steps, or None.

    Returns
    -------
    dict or None
        ``{"step": ..., "reason": ...}`` of the first failed input.
    """
    for p in paths:
        meta = _status_meta(Path(p))
        if meta and meta.get("status") == FAILED:
            return {"step": str(meta.get("step", "")), "reason": str(meta.get("reason", ""))}
    return None


def _status_meta(path):
    name = path.name
    if not path.exists():
        return None
    if name.endswith(".json"):
        with open(path) as fh:
            d = json.load(fh)
        return d if isinstance(d, dict) else None
    if name.endswith(".ecsv"):
        from astropy.table import Table

        # the header only: the step reads the rows itself
        return dict(Table.read(path, format="ascii.ecsv", data_end=1).meta)
    if name.endswith(".fits"):
        from astropy.io import fits

        h = fits.getheader(path)
        if h.get("CHSTATUS") != FAILED:
            return None
        return {"status": FAILED, "step": h.get("CHSTEP", ""), "reason": h.get("CHREASON", "")}
    if name.endswith(".h5"):
        import h5py

        from ..io.catalog import failure_attrs

        with h5py.File(path, "r") as f:
            return failure_attrs(f.attrs)
    return None


def guarded(run, write_failed, *, tile, step, upstream=(), record=True):
    """Run one per-tile step, or record its tile's failure.

    Parameters
    ----------
    run : callable
        The step, without arguments; its return value is returned.
    write_failed : callable
        ``write_failed(failure)`` writes the step's failed outputs (``failure``: dict with
        ``step`` and ``reason``) and returns what the step returns for a failed tile.
    tile, step : str
        For the messages.
    upstream : list of path
        Outputs of earlier steps that this step reads: a failure recorded there is passed
        on without running the step.
    record : bool
        False: raise the bad input's error instead (what a direct call wants).

    Returns
    -------
    What ``run`` or ``write_failed`` returns.
    """
    failure = failure_of(upstream)
    if failure is None:
        try:
            return run()
        except BAD_INPUT as exc:
            if not record:
                raise
            failure = {"step": step, "reason": str(exc)}
    msg = (f"chitah: tile {tile!r} failed at {failure['step']}: {failure['reason']}; "
           f"recorded as a failed tile ({step} output written with status 'failed')")
    print(msg, file=sys.stderr)
    return write_failed(failure)
