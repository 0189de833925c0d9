"""Classification of cutouts (Sections 2.1-2.4): Cases 1/2, then a Case 3/4 retry.

For a batch of objects: PSF matching (one kernel per distinct PSF pair), then for each
colour hypothesis the image stage (separation, four point sources, lens centroid, the
quad/double rule) object by object and the lens stage (SIE for potential quads, SIS for
potential doubles; :mod:`chitah.method.lensstage`) for the whole batch in one vectorised fit.
Objects that are not lenses under "quasar bluer" are tried again under "quasar redder".

The result of every object is a row of :data:`chitah.columns.COLUMNS`.
"""

from __future__ import annotations

import time
from dataclasses import replace

import numpy as np

from ..bounds import check_pixel_scale
from ..columns import FLAGS, empty_rows
from .alternatives import AGAIN, PROPOSALS, Merging, Recentred, SourceFit
from .attempt import Attempt, ImageFit, QuasarImage
from .centroid import lens_centroid
from .checks import CHECKS, OneColour, Underluminous, run_checks
from .decision import decide, needs_retry, replaces
from .lensstage import FLUX_TERM, IMAGE_PLANE, REFIT_AT_MODEL, TENSOR_RESTART, lens_stage
from .matching import PSFMatcher, matched_images
from .pointsources import fit_point_sources, lens_templates
from .quad_double import classify_configuration
from .separation import separate
from .settings import Settings
from .spikes import isolated_spikes

__all__ = ["STEPS", "Attempt", "classify_batch", "classify_object", "decide", "replay_image_stage"]

MERGING, TEMPLATES, RECENTRED = Merging(), AGAIN[0], Recentred()
ONE_COLOUR, UNDERLUMINOUS = OneColour(), Underluminous()

#: Every step beyond the paper, in the order it runs (:class:`chitah.method.step.Step`;
#: under :meth:`Settings.paper` none is enabled).
STEPS = (ONE_COLOUR, MERGING, *PROPOSALS, RECENTRED, *CHECKS["configured"], *CHECKS["before_fit"],
         *CHECKS["after_fit"], IMAGE_PLANE, TENSOR_RESTART, FLUX_TERM, REFIT_AT_MODEL,
         *AGAIN, UNDERLUMINOUS)


def _image_stage(g, z, vg, vz, bad, shifted, fwhm, pixel_scale, hypothesis, settings,
                 templates=False, case=None, memo=None):
    """Separation, point sources, centroid and the quad/double rule for one object; the
    proposals of other point sources (:data:`chitah.method.alternatives.PROPOSALS`) as
    its alternatives.  ``memo`` (a dict, per object and hypothesis) keeps the point-source
    fit without templates of each ``case`` argument, from which a later stage with
    templates starts (the same fit: not made twice)."""
    att = Attempt(hypothesis)
    att.templates = templates
    att.fwhm = fwhm * pixel_scale
    ny, nx = g.shape
    cy, cx = (ny - 1) / 2.0, (nx - 1) / 2.0
    smooth = shifted.stamp if settings.smooth_peaks else None
    try:
        sep = separate(g, z, hypothesis, var_g=vg, var_z=vz, mask=bad, smooth=smooth,
                       case=case)
    except ValueError:
        att.status = "no_peak"
        return att
    att.case, att.alpha, att.beta = sep.case, sep.alpha, sep.beta
    att.separated = (np.where(bad, np.nan, sep.q), np.where(bad, np.nan, sep.l))
    att.peak_z = (float(sep.peak_z[1]), float(sep.peak_z[0]))
    if settings.use_variance and sep.var_q is not None:
        w = np.where(bad | ~(sep.var_q > 0), 0.0, 1.0 / np.where(sep.var_q > 0, sep.var_q, 1.0))
    else:
        w = np.where(bad, 0.0, 1.0)
    try:
        start = (cx, cy) if settings.centroid_start == "centre" else \
            att.peak_z if sep.case in (1, 3) else None
        lx, ly, _ = lens_centroid(sep.l, settings.centroid_radius / pixel_scale, start=start,
                                  mask=bad)
        tpl = lens_templates(np.where(bad, 0.0, sep.l), lx, ly, shifted.stamp) \
            if templates else None
        options = {"weights": w, "min_separation": MERGING.min_separation(settings, fwhm),
                   "templates": tpl, "template_exclusion": TEMPLATES.exclusion * fwhm}
        q = att.separated[0]
        plain = None if memo is None or not templates else memo.get(case)
        ps = fit_point_sources(q, shifted, settings.n_sources, plain=plain, **options)
        if memo is not None and not templates:
            memo[case] = ps
    except ValueError:
        att.status = "bad_fit"
        return att
    att.center = np.array([(lx - cx) * pixel_scale, (ly - cy) * pixel_scale])
    if not np.any(ps.flux > 0):
        _set_sources(att, ps, cx, cy, pixel_scale)
        att.status = "no_quasar"
        return att

    def configure(sources, center=None):
        return classify_configuration((sources.x - cx) * pixel_scale,
                                      (sources.y - cy) * pixel_scale, sources.flux,
                                      att.center if center is None else center,
                                      ratio=settings.double_ratio,
                                      angle=settings.double_angle)

    try:
        conf = configure(ps)
        base = QuasarImage(ps, q, w, shifted, cx, cy, pixel_scale)
        fit = SourceFit(ps, q, shifted, (lx, ly), fwhm, options, conf, configure)
        for step in PROPOSALS:
            if not step.enabled(settings):
                continue
            alt = step.propose(fit, settings)
            if alt is None or not np.any(alt.flux > 0):
                continue
            conf_alt = step.configuration(alt, fit)
            if conf_alt is not None:
                att.alts.append(_alternative(att, alt, conf_alt, FLAGS[step.flag], base,
                                             settings))
        if RECENTRED.enabled(settings):
            _add_recentred(att, fit, sep.l, start, bad, base, settings)
    except ValueError:
        att.status = "bad_fit"
        return att
    _set_configuration(att, ps, conf, cx, cy, pixel_scale, settings)
    att.phot = base
    return att


def _add_recentred(att, fit, lens, start, bad, base, settings):
    """The :class:`~chitah.method.alternatives.Recentred` alternative of ``att``, where
    the centroid moves and the configuration stays a potential quad."""
    cx, cy, scale = base.cx, base.cy, base.scale
    moved = RECENTRED.centre(lens, fit.sources, start, settings.centroid_radius / scale,
                             fit.fwhm, bad, settings)
    if moved is None or not RECENTRED.towards_centre(moved, fit.lens, (cx, cy), fit.fwhm):
        return
    centre = np.array([(moved[0] - cx) * scale, (moved[1] - cy) * scale])
    conf = fit.configure(fit.sources, centre)
    if conf.kind[0] == "quad":
        b = replace(att, center=centre, alts=[])
        att.alts.append(_alternative(b, fit.sources, conf, FLAGS[RECENTRED.flag], base,
                                     settings))


def _alternative(att, ps, conf, flag, base, settings):
    """A copy of ``att`` with the sources ``ps`` in configuration ``conf``, flagged
    ``flag``; ``base`` is the attempt's :class:`QuasarImage`, given ``ps``."""
    b = replace(att, flags=att.flags | flag, alts=[])
    _set_configuration(b, ps, conf, base.cx, base.cy, base.scale, settings)
    b.phot = replace(base, sources=ps)
    return b


def _set_configuration(att, ps, conf, cx, cy, pixel_scale, settings):
    _set_sources(att, ps, cx, cy, pixel_scale, order=conf.order[0])
    att.kind = str(conf.kind[0])
    att.b4_b1, att.theta12 = float(conf.b4_b1[0]), float(conf.theta12[0])
    run_checks([att], settings, "configured")


def _set_sources(att, ps, cx, cy, pixel_scale, order=None):
    if not ps.converged:
        att.flags |= FLAGS["ps_unconverged"]
    att.images = ImageFit.of(ps, cx, cy, pixel_scale, order)


def _check_inputs(g, z, var_g, var_z):
    g = np.asarray(g, dtype=float)
    z = np.asarray(z, dtype=float)
    if g.ndim == 2:
        g, z = g[None], z[None]
        var_g = None if var_g is None else np.asarray(var_g, dtype=float)[None]
        var_z = None if var_z is None else np.asarray(var_z, dtype=float)[None]
    if g.shape != z.shape or g.ndim != 3:
        msg = f"g and z must both be (N, ny, nx) stacks of one shape, got {g.shape}, {z.shape}"
        raise ValueError(msg)
    if g.shape[1] % 2 == 0 or g.shape[2] % 2 == 0:
        msg = f"cutouts must have odd sides (object on the centre pixel), got {g.shape[1:]}"
        raise ValueError(msg)
    if (var_g is None) != (var_z is None):
        given, missing = ("var_g", "var_z") if var_z is None else ("var_z", "var_g")
        msg = (f"{given} is given but {missing} is not: give the variance of both bands or "
               f"of neither (the quasar image mixes both bands)")
        raise ValueError(msg)
    if var_g is not None:
        var_g, var_z = np.asarray(var_g, dtype=float), np.asarray(var_z, dtype=float)
        if var_g.shape != g.shape or var_z.shape != g.shape:
            msg = f"variances must have the images' shape {g.shape}"
            raise ValueError(msg)
    return g, z, var_g, var_z


def _psf_of(psf, i):
    psf = np.asarray(psf, dtype=float)
    return psf if psf.ndim == 2 else psf[i]


def classify_batch(g, z, psf_g, psf_z, pixel_scale, *, var_g=None, var_z=None, ids=None,
                   settings=None, matcher=None, hypotheses=None, red_point=None, mag=None):
    """Classify a batch of objects.

    Parameters
    ----------
    g, z : ndarray, (N, ny, nx)
        Sky-subtracted cutouts of the blue and red band on one pixel grid, object at the
        centre pixel (odd sides); not PSF-matched.  Non-finite pixels are masked.
    psf_g, psf_z : ndarray, (py, px) or (N, py, px)
        PSF stamps of the two bands (odd sides, centred, unit sum).
    pixel_scale : float
        Arcsec per pixel.
    var_g, var_z : ndarray, (N, ny, nx), optional
        Pixel variances; non-finite or <= 0 marks a pixel as masked.
    ids : sequence of str, optional
        Object ids (default: running numbers).
    settings : Settings, optional
        Default ``Settings()`` (the recommended method; ``Settings.paper()`` is the
        paper's).
    matcher : optional
        A kernel cache shared between batches (internal).
    hypotheses : ndarray of bool, (N, 2), optional
        Which colour hypotheses ("bluer": Cases 1/2, "redder": Cases 3/4) the
        preselection's two-colour decomposition (:mod:`chitah.survey.decompose`) allows for each
        object (both where it found light of a second colour).  With
        ``settings.two_colour`` only those are tried, and an object with neither gets
        ``status = "one_colour"``.  None: both for every object.
    red_point : ndarray of bool, (N,), optional
        Where the decomposition found the second colour's light point-like (a red
        quasar's images, not an extended red galaxy).  With ``settings.two_colour`` a
        Case 3/4 double of an object without it gets ``status = "red_extended"``
        (:class:`~chitah.method.checks.OneColour`).  None: everywhere.
    mag : ndarray, (N,), optional
        Red-band AB magnitude of each object (galaxy and quasar light), for
        ``settings.light_limit``.

    Returns
    -------
    ndarray
        Structured rows of :data:`chitah.columns.COLUMNS`, one per object, in input order.
        Objects that cannot be classified have ``kind == "none"`` and a ``status``.

    Raises
    ------
    ValueError
        For input that no object could survive (shapes, a bad shared PSF).
    """
    settings = settings or Settings()
    g, z, var_g, var_z = _check_inputs(g, z, var_g, var_z)
    n = g.shape[0]
    pixel_scale = check_pixel_scale(pixel_scale)
    matcher = matcher or PSFMatcher(settings)
    spikes = np.zeros(g.shape, bool)
    for img, var, psf in ((g, var_g, psf_g), (z, var_z, psf_z)):
        spikes |= isolated_spikes(img, var, psf)
    if spikes.any():  # masked like a non-finite pixel (copies: the caller's arrays kept)
        g, z = np.where(spikes, np.nan, g), np.where(spikes, np.nan, z)
    names = [str(i) for i in range(n)] if ids is None else [str(i) for i in ids]
    rows = empty_rows(n, id_width=max((len(i) for i in names), default=1))
    rows["id"] = names
    first, second = [None] * n, [None] * n
    prepared = [None] * n
    t0 = np.zeros(n)
    for i in range(n):
        start = time.perf_counter()
        try:
            match, shifted, dilate, fwhm = matcher.get(_psf_of(psf_g, i), _psf_of(psf_z, i))
        except ValueError as exc:
            if np.asarray(psf_g).ndim == 2 and np.asarray(psf_z).ndim == 2:
                raise
            rows["status"][i] = "bad_psf"
            rows["note"][i] = str(exc)[:80]
            continue
        rows["fwhm_blue"][i], rows["fwhm_red"][i] = match.fwhm
        vg = None if var_g is None else var_g[i]
        vz = None if var_z is None else var_z[i]
        mg, mz, mvg, mvz, bad = matched_images(g[i], z[i], vg, vz, match, dilate)
        status, note = _object_status(g[i], z[i], bad, settings, pixel_scale,
                                      var_g=vg, var_z=vz, spikes=spikes[i])
        if bad.any():
            rows["flags"][i] |= FLAGS["masked"]
        if spikes[i].any():
            rows["flags"][i] |= FLAGS["spike"]
        rows["n_masked"][i] = int(bad.sum())
        if status != "ok":
            rows["status"][i] = status
            rows["note"][i] = note
            continue
        prepared[i] = (mg, mz, mvg, mvz, bad, shifted, fwhm)
        t0[i] += time.perf_counter() - start
    allowed = ONE_COLOUR.allowed(hypotheses, n, settings)
    if red_point is not None:
        red_point = np.asarray(red_point, dtype=bool)
        if red_point.shape != (n,):
            raise ValueError(f"red_point must be an (N,) bool array for N = {n} objects, "
                             f"got shape {red_point.shape}")
    for i in np.flatnonzero(~allowed.any(axis=1)):
        if prepared[i] is not None:
            prepared[i] = None
            rows["status"][i] = ONE_COLOUR.status
            rows["note"][i] = ONE_COLOUR.note
    todo = [i for i in range(n) if prepared[i] is not None]
    blue = [i for i in todo if allowed[i, 0]]
    for i, a in zip(blue, _hypothesis(prepared, blue, "bluer", pixel_scale, settings, t0),
                    strict=True):
        first[i] = a
    for i in todo:
        if first[i] is None:
            first[i] = Attempt("bluer", status="not_tried")
    if settings.retry:
        todo = [i for i in todo if allowed[i, 1] and (settings.retry_all or needs_retry(
            first[i].is_lens(settings), first[i].kind, settings))]
        point = None if red_point is None else red_point[todo]
        for i, a in zip(todo, _hypothesis(prepared, todo, "redder", pixel_scale, settings, t0,
                                          red_point=point), strict=True):
            second[i] = a
    for i in range(n):
        if first[i] is not None:
            _fill_row(rows[i], first[i], second[i], settings)
    _flag_unphysical(rows, settings, (min(g.shape[1:]) - 1) / 2 * pixel_scale)
    rows["time_ms"] = t0 * 1e3
    return UNDERLUMINOUS.apply(rows, mag, settings)


def _hypothesis(prepared, todo, hypothesis, pixel_scale, settings, t0, red_point=None):
    """Attempts of one colour hypothesis for the objects ``todo``: the image and lens
    stages, then each pass of :data:`chitah.method.alternatives.AGAIN` that is enabled.
    ``red_point`` (per object of ``todo``): where False, a potential double is vetoed
    before its lens model (:meth:`~chitah.method.checks.OneColour.veto_doubles`; fitted
    for the record, not tried again)."""
    attempts = []
    memo = [{} for _ in todo]
    for i, m in zip(todo, memo, strict=True):
        start = time.perf_counter()
        attempts.append(_image_stage(*prepared[i], pixel_scale, hypothesis, settings,
                                     templates=TEMPLATES.always(settings), memo=m))
        t0[i] += time.perf_counter() - start
    ONE_COLOUR.veto_doubles(attempts, red_point, settings)
    _timed_lens_stage(attempts, settings, todo, t0)
    for step in AGAIN:
        if step.enabled(settings):
            _try_again(step, attempts, prepared, todo, pixel_scale, hypothesis, settings, t0,
                       memo, red_point)
    return attempts


def _try_again(step, attempts, prepared, todo, pixel_scale, hypothesis, settings, t0, memo,
               red_point=None):
    """Run the image and lens stages again for the attempts ``step`` selects, with its
    options; a new attempt ``b`` replaces ``a`` (gaining ``step.flags(a)``) where
    ``step.better(a, b)``.  ``red_point`` as for :func:`_hypothesis`."""
    again = [k for k, a in enumerate(attempts) if step.select(a, settings)]
    extra = []
    for k in again:
        start = time.perf_counter()
        extra.append(_image_stage(*prepared[todo[k]], pixel_scale, hypothesis, settings,
                                  **step.options(attempts[k]), memo=memo[k]))
        t0[todo[k]] += time.perf_counter() - start
    ONE_COLOUR.veto_doubles(extra, None if red_point is None else red_point[again], settings)
    _timed_lens_stage(extra, settings, [todo[k] for k in again], t0,
                      wanted=lambda j, kind: step.could_replace(attempts[again[j]], kind,
                                                                settings))
    for k, b in zip(again, extra, strict=True):
        if step.better(attempts[k], b, settings):
            b.flags |= step.flags(attempts[k])
            attempts[k] = b


def _timed_lens_stage(attempts, settings, index, t0, wanted=None):
    """The lens stage (of the attempts and their alternatives, keeping the one that
    :func:`~chitah.method.decision.replaces` says); its time shared among the fitted
    objects.

    Only what can be kept is fitted.  An alternative that a check rejected before the fit
    can never replace its attempt (its score is infinite), so it is not fitted.  With
    ``wanted`` (``wanted(k, kind)``: whether an attempt of that kind could replace the
    one that attempt ``k`` competes with, :meth:`~chitah.method.alternatives._Again.
    could_replace`) the attempts are not recorded unless they win, so the rejected ones
    and those of a kind that cannot win are not fitted either (their score stays
    infinite; their alternatives are fitted).  Without it every attempt is fitted: its
    fit is the catalogue's, also where a check rejected it.
    """
    start = time.perf_counter()
    alts = [(k, b) for k, a in enumerate(attempts) if a is not None for b in a.alts]
    run_checks(attempts + [b for _, b in alts], settings, "before_fit")

    def fitted(k, a):
        return a.status == "ok" and (wanted is None or wanted(k, a.kind))

    alts = [(k, b) for k, b in alts if fitted(k, b)]
    mains = [a for k, a in enumerate(attempts)
             if a is not None and (wanted is None or fitted(k, a))]
    lens_stage(mains + [b for _, b in alts], settings, checked=True)
    for k, b in alts:
        if replaces(attempts[k], b, settings):
            attempts[k] = b
    for a in attempts:
        if a is not None:
            a.alts, a.phot, a.model_xy, a.separated = [], None, None, None
    ok = [i for i, a in zip(index, attempts, strict=True) if a.status == "ok"]
    if ok:
        t0[ok] += (time.perf_counter() - start) / len(ok)


#: Radius (arcsec) of the disc about the centre whose pixels must be mostly usable: where
#: a lens's galaxy and images are.
_CORE_RADIUS = 2.5

def _masked_why(g, z, var_g, var_z, spikes, where):
    """Why the pixels ``where`` of a cutout are masked, per band and cause, briefly:
    e.g. ``"z 169 zero weight, g 3 NaN+zero weight, 1 spike"``."""
    parts = []
    for band, img, var in (("z", z, var_z), ("g", g, var_g)):
        nan = ~np.isfinite(img) & ~spikes & where
        zero = np.zeros_like(nan) if var is None else \
            ~(np.isfinite(var) & (var > 0)) & where
        counts = [(int((nan & zero).sum()), "NaN+zero weight"),
                  (int((nan & ~zero).sum()), "NaN"), (int((zero & ~nan).sum()), "zero weight")]
        text = ", ".join(f"{k} {what}" for k, what in counts if k)
        if text:
            parts.append(f"{band} {text}")
    if spikes[where].any():
        parts.append(f"{int(spikes[where].sum())} spike")
    return "; ".join(parts) or "PSF-matching margin of masked pixels nearby"


def _object_status(g, z, bad, settings, pixel_scale, *, var_g=None, var_z=None, spikes=None):
    """``(status, note)``: "nan_pixels" when more than ``max_bad_fraction`` of the disc
    of 2.5" about the centre (or its central 3 x 3 pixels) is masked, "blank" without
    signal; else "ok".  An object on a tile edge is classified from what it has.  The
    note of "nan_pixels" says how many pixels of which band are masked and why (NaN:
    non-finite or flagged in the tile, zero weight: variance <= 0 or infinite; spike:
    :func:`isolated_spikes`)."""
    good = ~bad
    ny, nx = g.shape
    cy, cx = ny // 2, nx // 2
    yy, xx = np.ogrid[:ny, :nx]
    core = np.hypot(yy - cy, xx - cx) <= _CORE_RADIUS / pixel_scale
    spikes = np.zeros(g.shape, bool) if spikes is None else spikes
    frac = float(bad[core].mean())
    if frac > settings.max_bad_fraction:
        why = _masked_why(g, z, var_g, var_z, spikes, core)
        return "nan_pixels", (f"{100 * frac:.0f}% of the {_CORE_RADIUS}\" core masked: "
                              f"{why}")[:80]
    if bad[cy - 1:cy + 2, cx - 1:cx + 2].all():
        centre = np.zeros(g.shape, bool)
        centre[cy - 1:cy + 2, cx - 1:cx + 2] = True
        why = _masked_why(g, z, var_g, var_z, spikes, centre)
        return "nan_pixels", f"the central 3x3 pixels are masked: {why}"[:80]
    if np.ptp(g[good]) == 0 or np.ptp(z[good]) == 0:
        return "blank", "a band is constant over the cutout"
    return "ok", ""


def _flag_unphysical(rows, settings, half):
    """Flag the fits that no lens in the cutout can have: ``theta_e_beyond`` (theta_e
    beyond ``half``, the cutout's half-side in arcsec) and ``at_bound`` (q at ``q_min`` or
    the shear at ``gamma_max``, within 0.1%)."""
    with np.errstate(invalid="ignore"):
        rows["flags"][rows["theta_e"] > half] |= FLAGS["theta_e_beyond"]
        shear = np.hypot(rows["gamma1"], rows["gamma2"])
        bound = (rows["q"] <= settings.q_min * 1.001) | (shear >= settings.gamma_max * 0.999)
    rows["flags"][bound] |= FLAGS["at_bound"]


def _fill_row(row, first, second, settings):
    which = decide(first, second, settings)
    acc = (first, second)[which]
    for k, a in ((1, first), (2, second)):
        if a is None:
            continue
        row[f"chi2_{k}"] = a.chi2
        row[f"kind_{k}"] = a.kind
        row[f"case_{k}"] = a.case
        row[f"status_{k}"] = a.status
    row["attempt"] = which + 1
    row["status"] = acc.status
    row["note"] = acc.note
    row["kind"] = acc.kind
    row["case"] = acc.case
    row["chi2"] = acc.chi2
    row["chi2_source_fit"], row["chi2_image"] = acc.chi2_source_fit, acc.chi2_image
    row["chi2_flux"] = acc.chi2_flux
    row["n_model_images"] = acc.n_model_images
    row["ext_frac"] = acc.ext_frac
    row["flux_excess"] = acc.flux_excess
    row["is_lens"] = acc.is_lens(settings)
    row["flags"] |= acc.flags
    row["img_x"], row["img_y"], row["img_flux"] = acc.x, acc.y, acc.flux
    row["img_snr"] = acc.snr
    row["light_x"], row["light_y"] = acc.center
    row["b4_b1"], row["theta12"] = acc.b4_b1, acc.theta12
    row["alpha"], row["beta"] = acc.alpha, acc.beta
    fit = acc.fit
    if fit is not None:
        row["theta_e"] = fit.theta_e
        row["theta_e_circ"] = fit.theta_e_circ
        row["q"], row["pa"] = fit.q, fit.pa
        row["chi2_src"], row["chi2_c"] = fit.chi2_src, fit.chi2_c
        row["mass_x"], row["mass_y"] = fit.center
        row["source_x"], row["source_y"] = fit.source
        row["gamma1"], row["gamma2"] = fit.gamma1, fit.gamma2
        k = fit.magnification.size
        row["img_mu"][:k] = fit.magnification


def classify_object(g, z, psf_g, psf_z, pixel_scale, *, var_g=None, var_z=None,
                    settings=None):
    """Classify one object; returns its catalogue row as a dict.

    Parameters are those of :func:`classify_batch` for a single pair of cutouts
    ``g, z`` of shape (ny, nx).

    Examples
    --------
    >>> from chitah.method.psf import gaussian_psf
    >>> import numpy as np
    >>> g = np.random.default_rng(0).normal(0, 1, (43, 43))
    >>> z = np.random.default_rng(1).normal(0, 1, (43, 43))
    >>> r = classify_object(g, z, gaussian_psf(25, 4.3), gaussian_psf(25, 3.8), 0.186)
    >>> bool(r["is_lens"]), r["status"] in ("ok", "no_peak", "bad_fit", "no_quasar",
    ...                                      "extended", "faint_images")
    (False, True)
    """
    rows = classify_batch(np.asarray(g)[None], np.asarray(z)[None], psf_g, psf_z, pixel_scale,
                          var_g=None if var_g is None else np.asarray(var_g)[None],
                          var_z=None if var_z is None else np.asarray(var_z)[None],
                          settings=settings)
    row = rows[0]
    return {name: (row[name].tolist() if np.ndim(row[name]) else row[name].item())
            for name in rows.dtype.names}


#: The flags of the accepted attempt that name the proposal it came from.
_PROPOSED = sum(FLAGS[p.flag] for p in PROPOSALS)


def replay_image_stage(g, z, psf_g, psf_z, pixel_scale, row, *, var_g=None, var_z=None,
                       settings=None):
    """The image stage of a catalogue row's accepted attempt, run again as it ran.

    The row's hypothesis and case (forced: catalogues made before 2026-12-18 hold
    attempts of the other case, separated with it), the lens-residual templates where
    its flags say they were fitted, and the proposal of other point sources it came from
    (flags ``off_centre``, ``outlier``, ``quad_of_double``, ``merged_double``): what a
    figure of the row must show.  (The refit at the model's images is not replayed: its
    sources are the row's.)

    Parameters
    ----------
    g, z, psf_g, psf_z, pixel_scale, var_g, var_z
        One object's cutouts and PSFs, as for :func:`classify_object`.
    row : mapping
        Its catalogue row (``case``, ``flags``).
    settings : Settings, optional
        Those it was classified with.

    Returns
    -------
    Attempt or None
        With the separated images (``separated``: Q and L, NaN where masked; None where
        the separation failed) and its :class:`QuasarImage` (``phot``; None where the
        stage failed later); None without a case.
    """
    settings = settings or Settings()
    case = int(row["case"])
    if case not in (1, 2, 3, 4):
        return None
    flags = int(row["flags"])
    match, shifted, dilate, fwhm = PSFMatcher(settings).get(np.asarray(psf_g, float),
                                                            np.asarray(psf_z, float))
    prepared = matched_images(np.asarray(g, float), np.asarray(z, float), var_g, var_z, match,
                              dilate)
    a = _image_stage(*prepared, shifted, fwhm, pixel_scale,
                     "redder" if case in (3, 4) else "bluer", settings,
                     templates=TEMPLATES.always(settings) or bool(flags & FLAGS["templates"]),
                     case=case)
    for alt in a.alts:
        if alt.flags & _PROPOSED & flags:
            return alt
    return a
