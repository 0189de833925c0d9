"""The decision between the attempts of one object (Section 4 and the Case 3/4 retry)."""

from __future__ import annotations

from .checks import VETOES

__all__ = ["decide", "needs_retry", "replaces"]


def decide(first, second, settings):
    """Index (0 or 1) of the accepted attempt of ``(first, second)``.

    The first lens wins (with ``settings.quad_over_double``, unless it is a double and
    the second a quad lens); without one, the attempt with the lower ``chi2 / chi2_th``;
    without any fitted attempt, the first.  ``second`` may be None (no retry).

    Parameters
    ----------
    first, second : chitah.method.attempt.Attempt
    settings : chitah.method.settings.Settings

    Returns
    -------
    int
    """
    if second is None:
        return 0
    if first.is_lens(settings):
        upgrade = settings.quad_over_double and first.kind == "double" \
            and second.kind == "quad" and second.is_lens(settings)
        return 1 if upgrade else 0
    if second.is_lens(settings):
        return 1
    return 1 if second.score(settings) < first.score(settings) else 0


def needs_retry(is_lens, kind, settings):
    """Whether another attempt can change the decision about a result.

    Parameters
    ----------
    is_lens : bool
    kind : {"quad", "double", "none"}
    settings : chitah.method.settings.Settings

    Returns
    -------
    bool
        True for a non-lens, or a double lens with ``settings.quad_over_double``.
    """
    return not is_lens or (settings.quad_over_double and kind == "double")


def replaces(attempt, alternative, settings):
    """Whether a proposal's ``alternative`` (the same image, other point sources) replaces
    ``attempt`` after both were fitted.

    The lower ``chi2 / chi2_th`` wins; with ``settings.quad_over_double`` a quad lens
    wins over a double either way (a double attempt gives way to a quad lens, a quad lens
    keeps its place against a double alternative).  An attempt a check vetoed before its
    lens model (:data:`~chitah.method.checks.VETOES`: fitted for the record, never a lens)
    gives way only to an alternative that is a lens, so that its row keeps its own fit
    (and ``chitah redecide --allow`` can take the veto back) where nothing better was
    found.

    Parameters
    ----------
    attempt, alternative : chitah.method.attempt.Attempt
    settings : chitah.method.settings.Settings

    Returns
    -------
    bool
    """
    a, b = attempt, alternative
    if a.status in VETOES:
        return b.is_lens(settings)
    if settings.quad_over_double:
        if a.kind == "double" and b.kind == "quad" and b.is_lens(settings):
            return True
        if a.kind == "quad" and b.kind == "double" and a.is_lens(settings):
            return False
    return b.score(settings) < a.score(settings)
