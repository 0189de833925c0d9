"""The checks beyond the paper that can reject a potential lens, with one interface.

A check is one class, as every mass profile of lenstronomy is: the ``status`` it gives
an attempt it rejects, the :class:`~chitah.method.settings.Settings` fields it reads (the first
is its limit: 0, the paper's value, switches the rejection off), the catalogue
``column`` it owns, the ``kinds`` of attempt it applies to, and when it runs
(``"configured"``: on the image configuration, as the image stage ends;
``"before_fit"``: on the point sources, before the lens model; ``"after_fit"``: on the
source-plane fit).  ``measure`` records the column (also with the rejection off, where
``measured_when_off``, so that the catalogue can be re-cut afterwards) and returns what
``rejects`` needs.  An attempt rejected by one check is still measured by the others of
its stage, so every column means the same whatever came before it.

:func:`run_checks` applies the checks of one stage to a batch of attempts in place.
The checks of the decision (:class:`OneColour`, :class:`Underluminous`) act on the
batch, before the image stage and on the catalogue rows, not on attempts.
"""

from __future__ import annotations

import numpy as np

from .pointsources import extended_fraction
from .step import Step

__all__ = ["CHECKS", "VETOES", "CaseConflict", "Check", "ExtendedLight", "FaintImages",
           "FluxExcess", "OneColour", "Underluminous", "Unresolved",
           "run_checks"]


def in_pixels(a, k):
    """The first ``k`` image positions, the lens centre and the FWHM of an attempt in the
    pixels of its cutout.

    Parameters
    ----------
    a : chitah.method.attempt.Attempt
        With its :class:`~chitah.method.attempt.QuasarImage` (``a.phot``).
    k : int
        Images to convert (4 for a quad, 2 for a double).

    Returns
    -------
    x, y : ndarray, (k,)
        Image positions (pixels).
    x0, y0 : float
        Lens-light centre (pixels).
    fwhm : float
        Matched-PSF FWHM (pixels).
    """
    x, y = a.phot.to_pixels(a.x[:k], a.y[:k])
    x0, y0 = a.phot.to_pixels(*a.center)
    return x, y, float(x0), float(y0), a.fwhm / a.phot.scale


def _k(a):
    return 4 if a.kind == "quad" else 2


class Check(Step):
    """The interface (and the defaults) of a check (a :class:`~chitah.method.step.Step`).

    Attributes
    ----------
    status : str or None
        The status of an attempt it rejects (None: it only records its column).
    settings : tuple of str
        The :class:`~chitah.method.settings.Settings` fields it reads, its limit first.
    column : str or None
        The catalogue column (:data:`chitah.columns.COLUMNS`) it fills.
    kinds : tuple of str
        The kinds of attempt ("quad", "double") it applies to.
    measured_when_off : bool
        Whether it records its column also when its rejection is off.

    The stage a check runs in is the key of :data:`CHECKS` that holds it.
    """

    status: str | None = None
    settings: tuple = ()
    column: str | None = None
    kinds: tuple = ("quad", "double")
    measured_when_off: bool = False

    @property
    def columns(self):
        """The catalogue columns it fills (tuple of str): its ``column``."""
        return (self.column,) if self.column else ()

    def applies(self, a):
        """Whether the attempt is one this check looks at."""
        return a.kind in self.kinds and a.phot is not None

    def measure(self, a, settings):
        """Record the column on ``a``; return what :meth:`rejects` needs."""
        return None

    def rejects(self, a, value, settings):
        """True if ``a`` is not a lens by this check."""
        return False

    def note(self, a, settings):
        """Why it rejected ``a``, for the catalogue's ``note`` (at most 80 characters)."""
        return self.status or ""


class ExtendedLight(Check):
    """Quads whose quasar image keeps more extended flux about the lens than
    ``max_extended`` of the images' flux (after the point sources, less 2 sigma of its
    noise; :func:`chitah.method.pointsources.extended_fraction`): star-forming rings, spiral
    arms and colour gradients, not a quasar's point-like images."""

    status, settings, column, kinds = "extended", ("max_extended",), "ext_frac", ("quad",)
    measured_when_off = True

    def measure(self, a, settings):
        res = a.phot.residual
        x, y, x0, y0, fwhm = in_pixels(a, 4)
        a.ext_frac = extended_fraction(res, a.phot.weights, x, y, a.flux[:4], x0, y0, fwhm,
                                       n_sigma=2.0 if settings.use_variance else 0.0)

    def rejects(self, a, value, settings):
        return a.ext_frac > settings.max_extended

    def note(self, a, settings):
        return (f"extended light {a.ext_frac:.2f} of the images' flux (limit "
                f"{settings.max_extended:g})")


class FaintImages(Check):
    """Potential lenses with an image that enters the lens model (all four of a quad,
    B1 and B2 of a double) below ``min_snr`` sigma, or for doubles ``double_min_snr``
    (a 5 sigma detection is the usual limit; a star beside a galaxy often leaves a
    "second image" of 2-4 sigma in the quasar image).  Runs on the configuration, before
    the lens stage."""

    status, settings = "faint_images", ("min_snr", "double_min_snr")

    def _least(self, a, settings):
        return settings.min_snr if a.kind == "quad" else max(settings.min_snr,
                                                             settings.double_min_snr)

    def enabled(self, settings):
        return settings.min_snr > 0 or settings.double_min_snr > 0

    def applies(self, a):
        return a.kind in self.kinds

    def rejects(self, a, value, settings):
        least = self._least(a, settings)
        return bool(least > 0 and np.any(a.snr[:_k(a)] < least))

    def note(self, a, settings):
        return (f"faintest image {np.nanmin(a.snr[:_k(a)]):.1f} sigma (limit "
                f"{self._least(a, settings):g})")


class CaseConflict(Check):
    """Potential lenses of cases 2 and 4 (the quasar brighter in z than the lens) whose
    brightest z pixel is farther than ``max_peak_offset`` FWHM from every image, or
    nearer than that to the lens centre: by the case's own premise (Table 1) that pixel
    is a quasar image's, and no bright image of a lens sits on its centre."""

    status, settings = "case_conflict", ("max_peak_offset",)

    def applies(self, a):
        return super().applies(a) and a.case in (2, 4)

    def rejects(self, a, value, settings):
        x, y, x0, y0, fwhm = in_pixels(a, _k(a))
        px, py = a.peak_z
        near = settings.max_peak_offset * fwhm
        return bool(not np.nanmin(np.hypot(x - px, y - py)) <= near
                    or np.hypot(x0 - px, y0 - py) < near)


class Unresolved(Check):
    """Fits with an Einstein radius below ``theta_e_min_fwhm`` PSF FWHM: not a resolved
    lens (compact pairs on a galaxy's core)."""

    status, settings = "unresolved", ("theta_e_min_fwhm",)

    def applies(self, a):
        return a.kind in self.kinds and a.fit is not None

    def rejects(self, a, value, settings):
        return bool(a.fit.theta_e < settings.theta_e_min_fwhm * a.fwhm)

    def note(self, a, settings):
        return (f"theta_e {a.fit.theta_e:.2f}\" is {a.fit.theta_e / a.fwhm:.2f} FWHM (limit "
                f"{settings.theta_e_min_fwhm:g})")


class FluxExcess(Check):
    """Potential doubles whose inner image is brighter, relative to the outer, than a
    singular isothermal sphere allows by more than ``max_flux_excess`` mag (column
    ``flux_excess``, recorded also with the veto off).

    An SIS images a source into two images on opposite sides of its centre with
    ``|mu_in / mu_out| = r_in / r_out`` (radii from the centre; exact for the SIS; for an
    SIE of axis ratio 0.5 within -1.2 to +1.3 mag of it for 90% of sources, +2.8 at
    most), so ``flux_excess = 2.5 log10[(F_in / F_out) / (r_in / r_out)]``, the radii
    from the lens-light centre.  A galaxy's own core read as the inner image (0.02-0.19"
    from the light centre, often with a fifth to all of the outer image's flux: the
    commonest false double on survey fields) has up to 3-6 mag.  Real doubles are
    anomalous (microlensing, dust), mostly fainter than the SIS says: the 38 CASTLES
    doubles (HST photometry) reach +2.2 mag in F160W (HE1104-1805; rms 1.1 mag), +2.5 in
    F555W (HE1104-1805) and +2.65 in F814W (B0218+357, 0.33" apart); in ground-based
    seeing the lens light adds to the measured inner flux.  Hence the limit of 3.

    Only Cases 1 and 3 are checked, where the lens outshines the quasar in its band
    (Table 1): in Cases 2 and 4 the lens-light centroid is pulled onto the quasar's
    brightest image (0.6" in the rendered HE1104-1805), which then reads as a bright
    inner image.  Nor is a double measured that an earlier veto removed (``faint_images``,
    ``red_extended``): its column stays NaN.  A vetoed double is still fitted (its
    numbers recorded; ``chitah redecide --allow flux_excess`` takes the veto back), gives
    way only to an alternative that is a lens, and the templates may mend it; the Case
    3/4 retry may find the same pair again as a Case 4 double, which is not checked.
    """

    status, settings, column, kinds = "flux_excess", ("max_flux_excess",), "flux_excess", \
        ("double",)
    measured_when_off = True

    def applies(self, a):
        return a.kind in self.kinds and a.case in (1, 3)

    @staticmethod
    def excess(x, y, flux, center):
        """``2.5 log10[(F_in / F_out) / (r_in / r_out)]`` (mag) of the two images ``x, y``
        (arcsec) with fluxes ``flux`` about ``center`` (arcsec); NaN where a flux is not
        positive, inf for an inner image on the centre."""
        r = np.hypot(np.asarray(x, float) - center[0], np.asarray(y, float) - center[1])
        f = np.asarray(flux, float)
        if not (np.all(np.isfinite(r)) and np.all(np.isfinite(f)) and np.all(f > 0)):
            return np.nan
        i = int(np.argmin(r))
        if r[1 - i] <= 0:
            return np.nan
        with np.errstate(divide="ignore"):
            return float(2.5 * np.log10((f[i] / f[1 - i]) / (r[i] / r[1 - i])))

    def measure(self, a, settings):
        a.flux_excess = self.excess(a.x[:2], a.y[:2], a.flux[:2], a.center)

    def rejects(self, a, value, settings):
        return bool(a.flux_excess > settings.max_flux_excess)

    def note(self, a, settings):
        return (f"inner image {a.flux_excess:.1f} mag brighter than an SIS allows (limit "
                f"{settings.max_flux_excess:g})")


class OneColour(Check):
    """Objects whose preselection (the two-colour decomposition of
    :mod:`chitah.survey.decompose`, columns ``two_colour`` and ``red_point`` of a cutout
    stack) found light of one colour only: no quasar to be lensed.  With ``two_colour``
    only the colour hypotheses it allows are tried (both where it found light of a second
    colour); an object with neither is not classified.

    A Case 3/4 double (a red quasar's two images beside a bluer galaxy) also needs that
    light point-like (``red_point``): two images of a double lie apart and the
    decomposition resolves them from their galaxy, while a quad's four images merge into
    light that can look extended.  Without it the double keeps its fit and gets
    :attr:`double_status` (on the survey benchmark's seeds 202, 303 and 404: 8 false
    doubles on field galaxies and look-alikes, and 2 injected quads that only a Case 3/4
    double had found; the Case 3/4 quads the retry for every two-coloured object lets in
    were 2 of the 20 bright large ones of seed 303)."""

    status, settings = "one_colour", ("two_colour",)
    note = "the preselection found light of one colour only"
    double_status = "red_extended"
    double_note = "a Case 3/4 double whose red light the preselection found extended"

    def veto_doubles(self, attempts, red_point, settings):
        """Give the Case 3/4 doubles of objects without ``red_point`` :attr:`double_status`
        (their fits kept), in place.

        Parameters
        ----------
        attempts : list of Attempt or None
            The Case 3/4 attempt of each object.
        red_point : array_like of bool, (len(attempts),), or None
            Whether the preselection found the second colour's light point-like (None:
            everywhere).
        settings : chitah.method.settings.Settings
        """
        if red_point is None or not self.enabled(settings):
            return
        for a, point in zip(attempts, np.asarray(red_point, bool), strict=True):
            if a is not None and not point and a.kind == "double" and a.status == "ok":
                a.status, a.note = self.double_status, self.double_note

    def allowed(self, hypotheses, n, settings):
        """The hypotheses ("bluer", "redder") to try for each of ``n`` objects.

        Parameters
        ----------
        hypotheses : array_like of bool, (n, 2), or None
            What the preselection allows (None: both for every object).
        n : int
        settings : chitah.method.settings.Settings

        Returns
        -------
        ndarray of bool, (n, 2)
        """
        if hypotheses is None or not self.enabled(settings):
            return np.ones((n, 2), bool)
        h = np.asarray(hypotheses, dtype=bool)
        if h.shape != (n, 2):
            raise ValueError(f"hypotheses must be an (N, 2) bool array, got shape {h.shape}")
        return h


class Underluminous(Check):
    """Lenses too faint for their Einstein radius: ``mag + 5 log10(theta_e / 1") >
    light_limit`` (Faber-Jackson and the SIS: theta_e ~ sigma^2 and L ~ sigma^4, so a
    lens's brightness bounds its theta_e).  Acts on the catalogue rows, given the red-band
    magnitude of each object from its cutout stack."""

    status, settings = "underluminous", ("light_limit",)

    def apply(self, rows, mag, settings):
        """Reject the lens rows it applies to, in place (status and note).

        Parameters
        ----------
        rows : ndarray
            Catalogue rows (:data:`chitah.columns.COLUMNS`).
        mag : array_like, (len(rows),), or None
            Red-band AB magnitude of each object (None: nothing to do).
        settings : chitah.method.settings.Settings

        Returns
        -------
        ndarray
            ``rows``.
        """
        if mag is None or not self.enabled(settings):
            return rows
        mag = np.asarray(mag, dtype=float)
        with np.errstate(invalid="ignore", divide="ignore"):
            excess = mag + 5 * np.log10(rows["theta_e"]) - settings.light_limit
        for i in np.flatnonzero(rows["is_lens"] & (excess > 0)):
            rows["is_lens"][i] = False
            rows["status"][i] = self.status
            rows["note"][i] = (f"red mag {mag[i]:.2f} is {excess[i]:.2f} mag too faint for "
                               f"theta_e {rows['theta_e'][i]:.2f}\"")
        return rows


#: The checks of each stage, in the order they run.
CHECKS = {
    "configured": (FaintImages(),),
    "before_fit": (ExtendedLight(), CaseConflict(), FluxExcess()),
    "after_fit": (Unresolved(),),
}

#: The statuses of the checks that reject an attempt before its lens model: such an
#: attempt is still fitted (its numbers recorded, so that a catalogue can be re-decided
#: with the check off: :func:`chitah.evaluation.evaluate.accepted`), never a lens.
VETOES = (*(c.status for when in ("configured", "before_fit") for c in CHECKS[when]
            if c.status), OneColour.double_status)


def run_checks(attempts, settings, when, checks=None):
    """Apply the checks of stage ``when`` to the attempts that are "ok", in place.

    Parameters
    ----------
    attempts : list of chitah.method.attempt.Attempt or None
    settings : chitah.method.settings.Settings
    when : {"configured", "before_fit", "after_fit"}
    checks : sequence of Check, optional
        Instead of ``CHECKS[when]``.
    """
    eligible = [a for a in attempts if a is not None and a.status == "ok"]
    for check in CHECKS[when] if checks is None else checks:
        on = check.enabled(settings)
        if not (on or check.measured_when_off):
            continue
        for a in eligible:
            if not check.applies(a):
                continue
            value = check.measure(a, settings)
            if on and a.status == "ok" and check.rejects(a, value, settings):
                a.status = check.status
                a.note = check.note(a, settings)[:80]
