"""Many tiles in one job: the workflow's unit of work is a *chunk* of tiles.

A job of the workflow costs a fresh interpreter and its imports (~1 s) and Snakemake
~3 ms to plan; one job per tile and step made that most of a survey's cost and planning
a 31,000-tile release took ~9 minutes (docs/scaling.md).  Each per-tile rule therefore
runs over a chunk of tiles (``tiles_per_job`` in the config): the release's tiles in
name order, cut into runs of that many.

Each tile's outputs keep their per-tile paths (``results/<r>/<step>/<tile>...``, what the
release steps and users read).  The job's declared output is the chunk's *manifest*
(``results/<r>/<step>/_chunks/<chunk>.json``: its tiles, their outputs, which were reused).
Beside the outputs, ``_keys/<tile>.json`` records what a tile's outputs were made from: the
step, its options, the chitah source and library versions, and the size and modification
time of every input.  A chunk job rerun (a tile replaced, a tile added to a release, which
moves the chunks' boundaries) redoes only the tiles whose record differs, so a rerun does
per tile what one-tile jobs did; a job stopped half-way keeps the tiles it finished.
"""

from __future__ import annotations

import contextlib
import functools
import hashlib
import json
import os
import sys
import time
from pathlib import Path

from ..io.files import write_json
from ..provenance import source_digest

__all__ = ["chunk_names", "chunks_of", "read_manifests", "run_chunk", "tile_key"]


def chunks_of(tiles, tiles_per_job):
    """The chunks of a release: ``{chunk name: [tiles]}``, tiles in name order.

    Parameters
    ----------
    tiles : sequence of str
        The release's tile names.
    tiles_per_job : int
        Tiles per chunk (>= 1); the last chunk may hold fewer.

    Returns
    -------
    dict
        With one tile per job a chunk is named after its tile (``demo00``); with more,
        after its first tile and its size (``demo00_x4``).
    """
    k = int(tiles_per_job)
    if k < 1:
        raise ValueError(f"tiles_per_job must be >= 1, not {tiles_per_job!r}")
    tiles = sorted(tiles)
    out = {}
    for i in range(0, len(tiles), k):
        part = tiles[i:i + k]
        out[part[0] if k == 1 else f"{part[0]}_x{len(part)}"] = part
    return out


def chunk_names(tiles, tiles_per_job):
    """The names of :func:`chunks_of`, in order."""
    return list(chunks_of(tiles, tiles_per_job))


@functools.cache
def _code_version():
    """SHA-256 of chitah's source and the versions of the libraries its results depend on."""
    from importlib.metadata import PackageNotFoundError, version

    h = hashlib.sha256(source_digest().encode())

    for lib in ("numpy", "scipy", "astropy", "photutils", "reproject", "h5py"):
        try:
            h.update(f"{lib}={version(lib)}".encode())
        except PackageNotFoundError:
            h.update(f"{lib}=none".encode())
    return h.hexdigest()[:16]


def _stat(path):
    try:
        st = os.stat(path)
    except OSError:
        return None
    return [st.st_size, st.st_mtime_ns]


def tile_key(step, options, inputs):
    """What a tile's outputs of ``step`` are made from (a JSON-able dict).

    Parameters
    ----------
    step : str
        The workflow step (``detect``, ``psf``, ...).
    options : dict
        The step's options (JSON-able).
    inputs : sequence of path
        Every file the step reads for the tile; a missing one is recorded as missing.
    """
    return {"step": step, "code": _code_version(),
            "options": json.loads(json.dumps(options, sort_keys=True, default=str)),
            "inputs": {str(p): _stat(p) for p in inputs if p}}


def _key_path(outputs):
    first = Path(outputs[0])
    return first.parent / "_keys" / f"{first.name}.json"


def _up_to_date(key, outputs):
    path = _key_path(outputs)
    if not all(os.path.exists(p) for p in outputs) or not path.exists():
        return False
    try:
        return json.loads(path.read_text()) == key
    except (OSError, ValueError):
        return False


def run_chunk(step, tiles, run_tile, *, outputs, inputs, options, manifest, logs=None,
              stream=None):
    """Run one step over a chunk of tiles, redoing only the tiles that need it.

    Parameters
    ----------
    step : str
        The step's name (for the records and messages).
    tiles : sequence of str
        The chunk's tiles.
    run_tile : callable
        ``run_tile(tile)`` runs the step for one tile and writes its outputs; returns a
        JSON-able record (or None).  Its messages to ``sys.stderr`` go to the tile's log.
    outputs, inputs : callable
        ``outputs(tile)`` and ``inputs(tile)``: lists of paths.
    options : dict
        The step's options (in the tile's record: a change redoes every tile).
    manifest : path
        The chunk's manifest (the job's declared output), written last.
    logs : callable, optional
        ``logs(tile)``: the tile's own log file (its messages; the job's log gets a line
        per tile).
    stream : file, optional
        Where a line per tile goes (the job's log): ``sys.stderr`` by default.

    Returns
    -------
    dict
        The manifest: ``{"step", "tiles": {tile: {"outputs", "reused", "seconds",
        "record"}}}``.
    """
    stream = stream or sys.stderr
    done = {}
    for i, tile in enumerate(tiles):
        outs = [str(p) for p in outputs(tile)]
        key = tile_key(step, options, inputs(tile))
        entry = {"outputs": outs, "reused": _up_to_date(key, outs)}
        if entry["reused"]:
            entry["record"] = None
            print(f"{step} {tile} ({i + 1}/{len(tiles)}): up to date, kept", file=stream)
        else:
            t0 = time.perf_counter()
            log = logs(tile) if logs else None
            with _tile_log(log):
                record = run_tile(tile)
            entry["seconds"] = round(time.perf_counter() - t0, 3)
            entry["record"] = json.loads(json.dumps(record, default=float))
            # the record last: a job stopped before it redoes the tile
            write_json(key, _key_path(outs))
            print(f"{step} {tile} ({i + 1}/{len(tiles)}): {entry['seconds']:.1f} s"
                  + (f"; log {log}" if log else ""), file=stream)
        stream.flush()
        done[tile] = entry
    result = {"step": step, "tiles": done}
    write_json(result, manifest)
    return result


@contextlib.contextmanager
def _tile_log(path):
    if path is None:
        yield
        return
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    with open(path, "w") as fh, contextlib.redirect_stderr(fh):
        yield


def read_manifests(paths):
    """``{tile: outputs}`` of the tiles of chunk manifests, in the manifests' order."""
    out = {}
    for p in paths:
        with open(p) as fh:
            m = json.load(fh)
        for tile, entry in m["tiles"].items():
            out[tile] = entry["outputs"]
    return out
