"""The steps beyond the paper that give a potential lens another chance.

Two sorts, each a :class:`~chitah.method.step.Step`:

- **other point sources** for the same quasar image, proposed as the image stage ends
  (:data:`PROPOSALS`): a source on the lens centre refitted as lens light
  (:class:`OffCentre`), a source far out of the configuration refitted as a neighbour
  (:class:`Outlier`), a potential double's four sources fitted as a quad
  (:class:`QuadFromDouble`), a potential quad's sources left closer than the merging
  distance merged into one image (:class:`MergedDouble`); and the same sources about a
  lens centre measured with the images masked (:class:`Recentred`).  Each proposal is
  fitted by the lens stage beside the attempt and replaces it where it fits better;
- **the image stage again** with other options, for the attempts that are not lenses
  (:data:`AGAIN`): with the lens-residual templates (:class:`Templates`);
  :func:`~chitah.method.decision.decide` chooses.  (The other case of the colour
  hypothesis was a second pass until 2026-12-18: on the study mocks it made more false
  quads than true ones, docs/study.md.)

:class:`Merging` is how the point-source fit treats two sources on one image.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np

from ..columns import FLAGS
from .attempt import Attempt
from .centroid import lens_centroid
from .decision import decide, needs_retry
from .pointsources import PointSources, ShiftedPSF, refit_off_centre, refit_with_nuisance
from .step import Step

__all__ = ["AGAIN", "PROPOSALS", "MergedDouble", "Merging", "OffCentre", "Outlier",
           "QuadFromDouble", "Recentred", "SourceFit", "Templates"]


@dataclass(frozen=True)
class SourceFit:
    """What the proposals of other point sources start from (positions in pixels).

    Attributes
    ----------
    sources : PointSources
        The point sources fitted to the quasar image.
    q : ndarray, (ny, nx)
        The quasar image (NaN where masked).
    psf : ShiftedPSF
        The matched PSF.
    lens : tuple of float
        The lens-light centroid (x, y).
    fwhm : float
        FWHM of the matched PSF.
    options : dict
        The keyword arguments the sources were fitted with
        (:func:`chitah.method.pointsources.fit_point_sources`).
    configuration : Configuration
        The quad/double rule applied to ``sources``.
    configure : callable
        ``configure(sources, center=None) -> Configuration``: the rule for other sources
        (and another lens centre, arcsec; default the attempt's).
    """

    sources: PointSources
    q: np.ndarray
    psf: ShiftedPSF
    lens: tuple
    fwhm: float
    options: dict
    configuration: object
    configure: Callable


class _Proposal(Step):
    """A step that proposes other point sources (:meth:`propose`) and their
    configuration (:meth:`configuration`, None to drop the proposal)."""

    def propose(self, fit, settings):
        """Other point sources for ``fit`` (SourceFit), or None."""
        raise NotImplementedError

    def configuration(self, sources, fit):
        """The configuration of ``sources``; a potential quad only (the inner image of a
        double can lie near the centre or far out): None otherwise."""
        conf = fit.configure(sources)
        return conf if conf.kind[0] == "quad" else None


class OffCentre(_Proposal):
    """A point source within ``centre_exclusion`` PSF FWHM of the lens-light centroid is
    lens light, not a quasar image, when the refit with a nuisance source there
    (:func:`chitah.method.pointsources.refit_off_centre`) makes a potential quad."""

    settings, flag = ("centre_exclusion",), "off_centre"

    def propose(self, fit, settings):
        return refit_off_centre(fit.sources, fit.q, fit.psf, settings.n_sources, *fit.lens,
                                settings.centre_exclusion * fit.fwhm, **fit.options)


class Outlier(_Proposal):
    """A point source farther from the lens centroid than ``outlier_ratio`` times the
    median distance of the others (a neighbour, an edge artefact: no SIE quad of the
    study's mocks exceeds 2.6) refitted as a nuisance, for a potential quad."""

    settings, flag = ("outlier_ratio",), "outlier"

    @staticmethod
    def outliers(sources, x0, y0, ratio):
        """The sources (bool, per source) farther from ``(x0, y0)`` than ``ratio`` times
        the median distance of the others; at most one, the farthest."""
        r = np.hypot(sources.x - x0, sources.y - y0)
        out = np.zeros(r.size, dtype=bool)
        k = int(np.argmax(r))
        out[k] = r[k] > ratio * np.median(np.delete(r, k))
        return out

    def propose(self, fit, settings):
        far = self.outliers(fit.sources, *fit.lens, settings.outlier_ratio)
        if not far.any():
            return None
        return refit_with_nuisance(fit.sources, fit.q, fit.psf, settings.n_sources, far,
                                   *fit.lens, 0.0, **fit.options)


class QuadFromDouble(_Proposal):
    """A potential double by the Section 2.3 rule whose four sources all have positive
    flux, fitted as a quad too: the rule's faint B4 is often a real fourth image."""

    settings, flag = ("quad_from_double",), "quad_of_double"

    def propose(self, fit, settings):
        if fit.configuration.kind[0] != "double" or not np.all(fit.sources.flux > 0):
            return None
        return fit.sources

    def configuration(self, sources, fit):
        return replace(fit.configuration, kind=np.array(["quad"]))


class MergedDouble(_Proposal):
    """A potential quad whose fit ended with sources closer than the merging distance
    (``merge_fwhm`` PSF FWHM: :class:`Merging`'s own, the restarts having put the freed
    source back on the same image) is also tried with each such group merged into one
    source (fluxes summed, positions flux-weighted), where the Section 2.3 rule then makes
    it a potential double, the rule's ``B4 / B1`` taken of the faintest source left (a
    quad whose unresolved fold pair is merged keeps three images as bright as it: no
    double).

    A bright image whose profile the measured PSF does not match to its S/N (~1000 at
    z ~ 17.5) takes two or three sources a quarter of an arcsecond apart: as sources of
    comparable flux, they make theta12 small and the double a failed quad (theta_e
    4-10").  Two images of a quad closer than half the FWHM are unresolved and blend
    into one anyway, so merging them loses no configuration the fit could have told
    apart."""

    settings, flag = ("merge_fwhm",), "merged_double"

    def enabled(self, settings):
        return settings.merge_fwhm > 0

    @staticmethod
    def merged(sources, distance):
        """``sources`` with every pair of positive sources closer than ``distance``
        (pixels) merged, the brighter's slot keeping the sum, the other's set to flux 0 at
        the same place; None where no pair is that close."""
        x, y, f = sources.x.copy(), sources.y.copy(), sources.flux.copy()
        found = False
        while True:
            live = np.flatnonzero(f > 0)
            d = np.hypot(x[live, None] - x[None, live], y[live, None] - y[None, live])
            d[np.diag_indices_from(d)] = np.inf
            if live.size < 2 or d.min() >= distance:
                break
            a, b = live[list(np.unravel_index(int(np.argmin(d)), d.shape))]
            a, b = (a, b) if f[a] >= f[b] else (b, a)
            s = f[a] + f[b]
            x[a], y[a] = (f[a] * x[a] + f[b] * x[b]) / s, (f[a] * y[a] + f[b] * y[b]) / s
            f[a], f[b], x[b], y[b] = s, 0.0, x[a], y[a]
            found = True
        return replace(sources, x=x, y=y, flux=f) if found else None

    def propose(self, fit, settings):
        if fit.configuration.kind[0] != "quad":
            return None
        merged = self.merged(fit.sources, settings.merge_fwhm * fit.fwhm)
        if merged is None:
            return None
        # the rule's B4 / B1 for what is left: the freed slot's 0 would always pass it
        b = np.sort(merged.flux)[::-1]
        return merged if b[2] < settings.double_ratio * b[0] else None

    def configuration(self, sources, fit):
        conf = fit.configure(sources)
        return conf if conf.kind[0] == "double" else None


class Recentred(Step):
    """The lens-light centroid measured again with discs of ``recentre_fwhm`` PSF FWHM
    about the fitted quasar images masked, for a potential quad: where the images'
    colours differ (chromatic microlensing, dust) or the PSFs match imperfectly, the
    lens-light image keeps residuals at the images that pull the centroid onto the
    brightest one; a disc centred on the lens light leaves its centroid where it was.
    The attempt with the new centre is an alternative where the centre moved by more than
    :attr:`min_move` FWHM and the configuration stays a potential quad (a double fits any
    centre too easily to be a test), and where it moved back towards the cutout's centre
    (the catalogue position of the galaxy the cutout was made for): a centre that masking
    the images carries away from the galaxy has lost the galaxy's own light, not a quasar
    image's pull (:meth:`towards_centre`)."""

    settings, flag = ("recentre_fwhm",), "recentred"
    #: The move (PSF FWHM) from which the recentred attempt is tried.
    min_move = 0.5

    def towards_centre(self, moved, old, centre, fwhm):
        """Whether a recentred centroid ``moved`` is tried: more than :attr:`min_move`
        FWHM from the ``old`` one, and nearer the cutout ``centre`` than it was or within
        :attr:`min_move` FWHM of it (all ``(x, y)`` pixels; ``fwhm`` pixels)."""
        step = np.hypot(moved[0] - old[0], moved[1] - old[1])
        d_new = np.hypot(moved[0] - centre[0], moved[1] - centre[1])
        d_old = np.hypot(old[0] - centre[0], old[1] - centre[1])
        return bool(step > self.min_move * fwhm
                    and (d_new < d_old or d_new <= self.min_move * fwhm))

    def centre(self, lens, sources, start, radius, fwhm, bad, settings):
        """The centroid ``(x, y)`` (pixels) of ``lens`` in an aperture of ``radius``
        (pixels) from ``start``, the images of ``sources`` and ``bad`` masked; None where
        the masked aperture holds no light."""
        yy, xx = np.indices(lens.shape)
        near = np.zeros(lens.shape, dtype=bool)
        keep = sources.flux > 0
        for x, y in zip(sources.x[keep], sources.y[keep], strict=True):
            near |= (xx - x) ** 2 + (yy - y) ** 2 <= (settings.recentre_fwhm * fwhm) ** 2
        try:
            return lens_centroid(lens, radius, start=start, mask=bad | near)[:2]
        except ValueError:
            return None


#: The proposals of other point sources, in the order they are tried.
PROPOSALS = (OffCentre(), Outlier(), QuadFromDouble(), MergedDouble())


class Merging(Step):
    """Two fitted point sources closer than ``merge_fwhm`` PSF FWHM describe one image:
    they are merged and the freed source restarted on the residual (inside
    :func:`chitah.method.pointsources.fit_point_sources`)."""

    settings = ("merge_fwhm",)

    def min_separation(self, settings, fwhm):
        """The ``min_separation`` (pixels) of the point-source fit, 0 when off."""
        return settings.merge_fwhm * fwhm


class _Again(Step):
    """A step that runs the image stage again for some attempts.

    :meth:`select` picks the attempts, :meth:`options` gives the image stage's options,
    :meth:`better` says whether the new attempt replaces the old, which then carries
    :meth:`flags`.
    """

    def select(self, a, settings):
        raise NotImplementedError

    def options(self, a):
        raise NotImplementedError

    def better(self, a, b, settings):
        return decide(a, b, settings) == 1

    def could_replace(self, a, kind, settings):
        """Whether a new attempt of ``kind`` can replace ``a`` at all: whether a perfect
        lens of that kind (chi2 0) would be :meth:`better`.  One that cannot is not worth
        its lens model (e.g. a double where ``a`` is a double lens and
        ``quad_over_double`` looks for a quad)."""
        return self.better(a, Attempt(a.hypothesis, kind=kind, chi2=0.0), settings)

    def flags(self, a):
        return FLAGS[self.flag]


class Templates(_Again):
    """With ``lens_templates = "best"``, attempts that are not lenses (or double lenses,
    with ``quad_over_double``) and failed for a reason the templates can mend are tried
    again with the lens-light residual shapes removed
    (:func:`chitah.method.pointsources.lens_templates`); "always" fits them every time.
    """

    settings, flag = ("lens_templates",), "templates"
    #: Statuses the templates may mend: they take up the lens residual that made an image
    #: too faint, left extended light, moved an image off the model's place or was read
    #: as a bright inner image.
    mends = ("ok", "no_model", "faint_images", "extended", "flux_excess")
    #: Radius (PSF FWHM) about each source where the templates' amplitudes are not fitted.
    exclusion = 1.2

    def enabled(self, settings):
        return settings.lens_templates == "best"

    def always(self, settings):
        """Whether every first image stage fits the templates."""
        return settings.lens_templates == "always"

    def select(self, a, settings):
        return a.status in self.mends and needs_retry(a.is_lens(settings), a.kind, settings)

    def options(self, a):
        return {"templates": True}


#: The passes of the image stage again, in the order they run.
AGAIN = (Templates(),)
