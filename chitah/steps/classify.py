"""Classification of a whole cutout stack: streamed, in chunks, optionally in parallel."""

from __future__ import annotations

import os
import time
from collections import Counter
from concurrent.futures import ProcessPoolExecutor

import numpy as np

from .. import __version__
from ..bounds import check_number
from ..columns import COLUMNS
from ..io.catalog import CatalogWriter, failure_attrs
from ..io.files import check_not_input
from ..io.stack import CutoutStack
from ..method.classify import classify_batch
from ..method.matching import PSFMatcher
from ..method.settings import Settings
from ..progress import Progress

__all__ = ["classify_stack"]

_WORKER = {}


def _passthrough_dtype(objects):
    """(name in the stack, name in the catalogue, dtype) of the stack's extra columns
    (text as wide as in ``objects``, per-row arrays kept)."""
    names = {c[0] for c in COLUMNS}
    out = []
    for name in objects.dtype.names:
        if name == "id":
            continue
        t = objects.dtype[name]
        new = name if name not in names else f"in_{name}"
        out.append((name, new, (t.base, t.shape) if t.shape else t))
    return out


def _with_passthrough(rows, objects, extra):
    if not extra:
        return rows
    dtype = rows.dtype.descr + [(new, t) for _, new, t in extra]
    out = np.zeros(rows.shape, dtype=dtype)
    for name in rows.dtype.names:
        out[name] = rows[name]
    for name, new, _ in extra:
        out[new] = objects[name]
    return out


def _classify_chunk(path, start, stop, settings):
    """Worker: classify objects start:stop of the stack at ``path``."""
    state = _WORKER.get(path)
    if state is None:
        state = _WORKER[path] = (CutoutStack(path), PSFMatcher(settings))
    stack, matcher = state
    c = stack.chunk(start, stop)
    rows = classify_batch(c["g"], c["z"], c["psf_g"], c["psf_z"], stack.pixel_scale,
                          var_g=c["var_g"], var_z=c["var_z"], ids=c["ids"], settings=settings,
                          matcher=matcher,
                          hypotheses=_hypotheses(stack.objects[start:stop]),
                          red_point=_column(stack.objects[start:stop], "red_point", bool),
                          mag=_column(stack.objects[start:stop], "mag"))
    return _with_passthrough(rows, stack.objects[start:stop],
                             _passthrough_dtype(stack.objects))


def _column(objects, name, dtype=float):
    names = objects.dtype.names or ()
    return np.asarray(objects[name], dtype) if name in names else None


def _hypotheses(objects):
    """The colour hypotheses the preselection allows (column ``two_colour`` of the stack's
    objects: both where it found light of a second colour, "bluer" only where the galaxy's
    colour was outside the colour cut, column ``colour_in_range``: such an object passed
    for a bright blue quasar hiding its galaxy's colour;
    :func:`chitah.method.classify.classify_batch`), or None without it."""
    two = _column(objects, "two_colour", bool)
    if two is None:
        return None
    red = _column(objects, "colour_in_range", bool)
    return np.column_stack([two, two if red is None else two & red])


def classify_stack(stack_path, out_path, *, settings=None, jobs=1, chunk_size=64,
                   progress=True, extra_attrs=None):
    """Classify every object of a cutout stack into a catalogue file.

    Parameters
    ----------
    stack_path : str or path-like
        Cutout stack (Contract 1).
    out_path : str or path-like
        Catalogue to write (Contract 2); written atomically.
    settings : Settings, optional
    jobs : int
        Worker processes (1: in this process).  Results are identical for any value.
    chunk_size : int
        Objects per work unit, at most (memory stays ~ jobs * chunk_size cutouts); with
        ``jobs > 1`` smaller where needed for four units per worker (160 objects in
        units of 64 on 2 workers left one idle for the last third).
    progress : bool or callable
        Report progress on stderr; or ``progress(n_objects)`` makes the reporter (an
        object with ``update(n)`` and ``close()``, as :class:`chitah.progress.Progress`:
        the workflow's reports to its log and the console).
    extra_attrs : dict, optional
        More root attributes for the catalogue (provenance).

    Returns
    -------
    dict
        Summary: number of objects, lenses per kind, statuses, wall time.
    """
    settings = settings or Settings()
    for name, v in (("jobs", jobs), ("chunk_size", chunk_size)):
        check_number(v, name, integer=True, low=1)
    stack_path = os.fspath(stack_path)
    check_not_input(out_path, [stack_path], what="the catalogue")
    with CutoutStack(stack_path) as stack:
        n = stack.n
        # a failed tile's empty stack (chitah.steps.failure): its catalogue says so too
        failure = failure_attrs(stack.file.attrs) or {}
    attrs = {"chi2_quad": settings.chi2_quad, "chi2_double": settings.chi2_double,
             "chitah_version": __version__, "settings": settings.to_dict(),
             "settings_hash": settings.digest(), "input": os.path.basename(stack_path),
             **failure, **(extra_attrs or {})}
    if jobs > 1:  # at least four work units per worker, or the last one works alone
        chunk_size = max(1, min(chunk_size, -(-n // (4 * jobs))))
    bounds = [(s, min(s + chunk_size, n)) for s in range(0, n, chunk_size)]
    bar = progress(n) if callable(progress) else Progress(n, "classify", enabled=progress)
    counts = Counter()
    t0 = time.perf_counter()
    with CatalogWriter(out_path, attrs) as writer:
        if jobs <= 1:
            results = (_classify_chunk(stack_path, a, b, settings) for a, b in bounds)
            executor = None
        else:
            executor = ProcessPoolExecutor(max_workers=jobs)
            k = len(bounds)
            results = executor.map(_classify_chunk, [stack_path] * k, [a for a, _ in bounds],
                                   [b for _, b in bounds], [settings] * k)
        try:
            for rows in results:
                writer.append(rows)
                counts.update(f"{k}:{bool(v)}" for k, v in zip(rows["kind"], rows["is_lens"],
                                                                strict=True))
                counts.update(f"status:{s}" for s in rows["status"])
                bar.update(rows.size)
        finally:
            if executor is not None:
                executor.shutdown(cancel_futures=True)
            bar.close()
    state = _WORKER.pop(stack_path, None)
    if state is not None:
        state[0].close()
    return {"n_objects": n, "quad_lenses": counts.get("quad:True", 0),
            "double_lenses": counts.get("double:True", 0),
            "status": {k[7:]: v for k, v in counts.items() if k.startswith("status:")},
            "seconds": time.perf_counter() - t0}
