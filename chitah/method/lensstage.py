"""The lens stage of the classification (Section 2.4 and beyond the paper).

SIEs for the potential quads and SISs for the potential doubles of a batch, fitted at
once (:func:`lens_stage`), and the steps beyond the paper that follow each fit, one
:class:`~chitah.method.step.Step` each: the image-plane refinement (:class:`ImagePlane`)
with its restart from the full-tensor fit (:class:`TensorRestart`), the flux term
(:class:`FluxTerm`: fluxes measured at the model's image positions, unresolved pairs
compared by their sum) and the refit of the point sources at the model's images
(:class:`RefitAtModel`).  Works on :class:`chitah.method.attempt.Attempt` objects in
place.
"""

from __future__ import annotations

import copy
from dataclasses import replace

import numpy as np

from ..columns import FLAGS
from ..lensmodel import fit_sie_batch, fit_sie_double_batch, fit_sis_batch
from ..lensmodel.imageplane import refine_image_plane
from .attempt import ImageFit
from .checks import VETOES, run_checks
from .pointsources import fit_point_sources, forced_fluxes
from .step import Step

__all__ = ["FITTED", "FluxTerm", "ImagePlane", "RefitAtModel", "TensorRestart", "lens_stage"]

#: The statuses of the attempts the lens stage fits: those still "ok", and those a check
#: rejected before the fit (recorded, not erased: never lenses, but their chi2, theta_e
#: and model are the catalogue's, so that it can be re-decided with the check off).
FITTED = ("ok", *VETOES)


def lens_stage(attempts, settings, *, again=True, checked=False):
    """Fit SIEs to the potential quads and SISs to the potential doubles, all at once.

    The checks of :data:`chitah.method.checks.CHECKS` run before and after the fit; then
    :class:`ImagePlane` (with :class:`TensorRestart` and :class:`FluxTerm`) and, with
    ``again``, :class:`RefitAtModel` for the quads.

    Parameters
    ----------
    attempts : list of Attempt or None
        Changed in place.
    settings : chitah.method.settings.Settings
    again : bool
        Whether :class:`RefitAtModel` may run (False inside it).
    checked : bool
        Whether the checks before the fit have run on the attempts already.
    """
    if not checked:
        run_checks(attempts, settings, "before_fit")
    for kind in ("quad", "double"):
        todo = [a for a in attempts if a is not None and a.status in FITTED and a.kind == kind]
        if not todo:
            continue
        k = 4 if kind == "quad" else 2
        x = np.array([a.x[:k] for a in todo])
        y = np.array([a.y[:k] for a in todo])
        c = np.array([a.center for a in todo])
        common = {"sigma_image": settings.sigma_image, "sigma_center": settings.sigma_center,
                  "chi2": settings.chi2_kind, "errors": "mask"}
        if kind == "quad":
            fits = fit_sie_batch(x, y, c, shear=settings.quad_model == "sie_shear",
                                 q_min=settings.q_min, gamma_max=settings.gamma_max, **common)
        elif settings.double_model == "sie":
            fits = fit_sie_double_batch(x, y, c, sigma_e=settings.double_e_sigma,
                                        q_min=settings.q_min, **common)
        else:
            fits = fit_sis_batch(x, y, c, **common)
        for i, a in enumerate(todo):
            if fits.error[i]:
                if a.status == "ok":
                    a.status = "bad_fit"
                continue
            a.fit = fits[i]
            a.chi2 = a.chi2_source_fit = a.fit.chi2
            if not a.fit.converged:
                a.flags |= FLAGS["lens_unconverged"]
        run_checks(todo, settings, "after_fit")
        if IMAGE_PLANE.enabled(settings):
            IMAGE_PLANE.run(todo, fits, x, y, c, settings)
        if kind == "quad" and again and REFIT_AT_MODEL.enabled(settings):
            REFIT_AT_MODEL.run(todo, settings)


class RefitAtModel(Step):
    """Quads with a finite chi2 below ``refit_below``, fitted once more from point sources
    restarted at their model's image positions (the rest of the fit subtracted).

    A faint image on the lens light is often pulled off its place by the lens residual;
    started at the model's position it can settle there if the data allow it.  The new
    attempt replaces the old one where its chi2 is lower (so the result does not depend
    on the threshold).
    """

    settings, flag = ("refit_below",), "refit_at_model"

    def run(self, todo, settings):
        """Refit the attempts ``todo`` (quads, after :class:`ImagePlane`) in place."""
        near = [a for a in todo if a.status == "ok" and a.phot is not None
                and a.model_xy is not None and a.chi2 < settings.refit_below]
        again = []
        for a in near:
            data = a.phot.points_only()
            mx, my = a.model_xy
            try:
                new = fit_point_sources(data, a.phot.psf, mx.size, weights=a.phot.weights,
                                        init=a.phot.to_pixels(mx, my))
            except ValueError:
                continue
            b = copy.copy(a)
            o = np.argsort(-new.flux, kind="stable")  # B1 first, as the configuration
            b.images = ImageFit.of(new, a.phot.cx, a.phot.cy, a.phot.scale, o)
            b.fit, b.model_xy, b.chi2 = None, None, np.nan
            b.chi2_source_fit = b.chi2_image = b.chi2_flux = np.nan
            b.phot = replace(a.phot, sources=new, q=data)
            b.flags = a.flags | FLAGS[self.flag]
            again.append((a, b))
        if not again:
            return
        lens_stage([b for _, b in again], settings, again=False)
        for a, b in again:
            if b.status == "ok" and np.isfinite(b.chi2) and b.chi2 < a.chi2:
                a.take(b)


class ImagePlane(Step):
    """The fits with source-plane chi^2 below ``image_plane_below`` refined in the image
    plane (:func:`chitah.lensmodel.imageplane.refine_image_plane`): the chi^2 is then the
    image-plane chi^2 plus Eq. (9), infinite when the model cannot put an image at every
    observed one (the Einstein-ring degeneracy of Eq. 7 removed; ``status = "no_model"``
    then, with the source-plane chi2 in the note).  Fills ``chi2_image`` and
    ``n_model_images``."""

    settings, columns = ("image_plane", "image_plane_below"), ("chi2_image", "n_model_images")
    #: The status of an attempt it finds no model for (chi2 infinite).
    status = "no_model"

    def run(self, todo, fits, x, y, c, settings):
        """Refine the fits ``fits`` of the attempts ``todo`` (images ``x, y``, lens
        centres ``c``, arcsec) in place."""
        sel = [i for i, a in enumerate(todo) if a.fit is not None and a.status in FITTED
               and a.chi2_source_fit < settings.image_plane_below]
        if not sel:
            return
        double_sie = x.shape[1] == 2 and fits.model == "sie"
        ip = refine_image_plane(fits.model, x[sel], y[sel], c[sel], fits.params[sel],
                                fits.source[sel], settings.sigma_image, settings.sigma_center,
                                q_min=settings.q_min, gamma_max=settings.gamma_max,
                                sigma_e=settings.double_e_sigma if double_sie else None,
                                max_images=2 if double_sie else None)
        chi2, n_img, mu = ip.chi2.copy(), ip.n_images.copy(), ip.magnification.copy()
        mx, my = ip.model_x.copy(), ip.model_y.copy()
        # only where the source plane calls it a lens: the restart is for fold quads
        lost = np.flatnonzero(~np.isfinite(chi2) & (fits.chi2[sel] < settings.chi2_quad))
        if TENSOR_RESTART.enabled(settings) and x.shape[1] == 4 and lost.size:
            rescue = TENSOR_RESTART.refit(fits.model, x[sel][lost], y[sel][lost],
                                          c[sel][lost], settings)
            if rescue is not None:
                won = rescue[0] < chi2[lost]
                for out, new in zip((chi2, n_img, mu, mx, my), rescue, strict=True):
                    out[lost[won]] = new[won]
        for j, i in enumerate(sel):
            a = todo[i]
            a.chi2 = a.chi2_image = float(chi2[j])
            a.n_model_images = int(n_img[j])
            a.model_xy = (mx[j], my[j]) if np.isfinite(chi2[j]) else None
            if FLUX_TERM.enabled(settings) and np.isfinite(a.chi2) and a.kind == "quad":
                a.chi2_flux = FLUX_TERM.chi2_of(a, x.shape[1], mx[j], my[j], mu[j],
                                               settings)
                a.chi2 = a.chi2 + a.chi2_flux
            if a.status == "ok" and not np.isfinite(a.chi2):
                a.status = self.status
                a.note = (f"no model has an image at every observed one (source-plane chi2 "
                          f"{a.chi2_source_fit:.2f})" if not np.isfinite(a.chi2_image) else
                          "a model image's flux is not positive")


class TensorRestart(Step):
    """With :class:`ImagePlane`: where the refinement of a quad with source-plane chi^2
    below ``chi2_quad`` fails, it is started again from the fit with the full
    magnification tensor.

    Near a fold the paper's chi^2 (Eq. 7) can be minimised by a model whose images sit
    in another topology (the fold pair on the wrong side), from which the image-plane
    refinement cannot reach every observed image; the tensor chi^2 (Oguri 2010) is the
    image-plane chi^2 to first order and usually starts in the right one.
    """

    settings = ("tensor_restart",)

    def refit(self, model, x, y, c, settings):
        """Image-plane fits of the quads ``x, y`` (N, 4), lens centres ``c`` (N, 2)
        (arcsec), started from the full-tensor source-plane fit.

        Returns
        -------
        tuple of ndarray or None
            None when no configuration could be fitted, else ``(chi2, n_images,
            magnification, model_x, model_y)`` (chi2 inf where it failed).
        """
        fits = fit_sie_batch(x, y, c, settings.sigma_image, settings.sigma_center,
                             chi2="tensor", shear=model == "sie_shear", q_min=settings.q_min,
                             gamma_max=settings.gamma_max, errors="mask")
        ok = np.flatnonzero(fits.error == "")
        if not ok.size:
            return None
        ip = refine_image_plane(fits.model, x[ok], y[ok], c[ok], fits.params[ok],
                                fits.source[ok], settings.sigma_image, settings.sigma_center,
                                q_min=settings.q_min, gamma_max=settings.gamma_max)
        chi2 = np.full(len(x), np.inf)
        n_img = np.zeros(len(x), dtype=int)
        mu, mx, my = (np.full(x.shape, np.nan) for _ in range(3))
        chi2[ok], n_img[ok], mu[ok] = ip.chi2, ip.n_images, ip.magnification
        mx[ok], my[ok] = ip.model_x, ip.model_y
        return chi2, n_img, mu, mx, my


class FluxTerm(Step):
    """With :class:`ImagePlane`, for quads: the chi^2 of the image magnitudes against
    the model's magnifications (source flux free, one faint saddle image allowed to be
    anomalous: :meth:`chi2`) with a scatter of ``flux_sigma`` mag, added to the chi^2.  With
    ``flux_at_model`` the fluxes are measured by point sources at the model's image
    positions (:meth:`model_fluxes`); images closer than
    ``flux_pair_fwhm`` PSF FWHM are compared as one (an unresolved fold or cusp pair
    shares its flux badly).  Fills ``chi2_flux``."""

    settings = ("flux_sigma", "flux_at_model", "flux_pair_fwhm")
    columns = ("chi2_flux",)

    def chi2_of(self, a, k, mx, my, mu, settings):
        """The flux term of attempt ``a`` given its model's ``k`` images (arcsec) and
        magnifications."""
        if settings.flux_at_model and a.phot is not None:
            flux = self.model_fluxes(a.phot, mx, my)
        else:
            flux = a.flux[:k]
        return self.chi2(flux, mu, settings.flux_sigma, mx, my,
                         settings.flux_pair_fwhm * a.fwhm)

    @staticmethod
    def model_fluxes(quasar, mx, my):
        """Fluxes of point sources at the model image positions ``mx, my`` (arcsec), on
        :meth:`QuasarImage.points_only`."""
        x, y = quasar.to_pixels(mx, my)
        return forced_fluxes(quasar.points_only(), quasar.psf, x, y, quasar.weights)

    @staticmethod
    def chi2(flux, mu, sigma_mag, x=None, y=None, pair=0.0):
        """chi^2 of the image magnitudes against the model magnifications (source flux
        free), one faint saddle image allowed to be anomalous.

        Images closer than ``pair`` (arcsec; positions ``x, y``) are compared as one:
        their summed flux against their summed |magnification|.  Of three or more
        measurements, a saddle image (negative magnification) fainter than the others say
        is left out where that lowers the chi^2: microlensing by the lens's stars and
        millilensing by its substructure make about a third of real quads' flux ratios
        0.5 mag or more off a smooth model's, most often by demagnifying a saddle image
        (Schechter & Wambsganss 2002).
        """
        saddle = np.asarray(mu) < 0
        mu = np.abs(mu)
        if pair > 0 and x is not None:
            group = _groups(np.asarray(x), np.asarray(y), pair)
            alone = np.bincount(group) == 1
            saddle = alone & (np.bincount(group, weights=saddle) > 0)
            flux = np.bincount(group, weights=flux)
            mu = np.bincount(group, weights=mu)
            if flux.size < 2:
                return 0.0
        if np.any(flux <= 0):
            return np.inf
        d = 2.5 * np.log10(flux / mu)
        best = d
        if d.size >= 3:
            for k in np.flatnonzero(saddle):
                rest = np.delete(d, k)
                if d[k] < rest.mean() and np.sum((rest - rest.mean()) ** 2) < \
                        np.sum((best - best.mean()) ** 2):
                    best = rest
        return float(np.sum((best - best.mean()) ** 2) / sigma_mag**2)


def _groups(x, y, dmax):
    """Labels 0.. of the groups of points linked by distances below ``dmax``."""
    label = np.arange(x.size)
    d = np.hypot(x[:, None] - x[None], y[:, None] - y[None])
    for i, j in zip(*np.nonzero(np.triu(d < dmax, 1)), strict=True):
        label[label == label[j]] = label[i]
    return np.unique(label, return_inverse=True)[1]


IMAGE_PLANE, TENSOR_RESTART, FLUX_TERM = ImagePlane(), TensorRestart(), FluxTerm()
REFIT_AT_MODEL = RefitAtModel()
