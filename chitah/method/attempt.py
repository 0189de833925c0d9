"""The records handed from the image stage to the lens stage of the classification.

:class:`QuasarImage` is what the lens stage measures on (the separated quasar image, its
weights and PSF, the point sources fitted to it, and the cutout's frame); :class:`Attempt`
is one colour hypothesis of one object, filled in by both stages.  Positions in an
Attempt are arcsec from the cutout's centre pixel (x = +column, y = +row); in a
QuasarImage they are pixels.
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields
from functools import cached_property

import numpy as np

from .pointsources import PointSources, ShiftedPSF, point_model

__all__ = ["Attempt", "ImageFit", "QuasarImage"]


def _nan4():
    return np.full(4, np.nan)


@dataclass(frozen=True)
class ImageFit:
    """The quasar images of an attempt, brightest first (as the quad/double rule orders
    them).

    Attributes
    ----------
    x, y : ndarray, (n,)
        Positions (arcsec from the cutout's centre pixel, x = +column, y = +row).
    flux : ndarray, (n,)
        Fluxes (quasar-image units times pixels).
    snr : ndarray, (n,)
        Flux signal-to-noise ratios (NaN without pixel errors).
    """

    x: np.ndarray = field(default_factory=_nan4)
    y: np.ndarray = field(default_factory=_nan4)
    flux: np.ndarray = field(default_factory=_nan4)
    snr: np.ndarray = field(default_factory=_nan4)

    @classmethod
    def of(cls, sources, cx, cy, scale, order=None):
        """The images of point sources fitted in pixels.

        Parameters
        ----------
        sources : PointSources
            Positions in pixels.
        cx, cy : float
            Pixel of the cutout's centre.
        scale : float
            Arcsec per pixel.
        order : array_like of int, optional
            The order to keep them in (default: as fitted).

        Returns
        -------
        ImageFit
        """
        o = slice(None) if order is None else np.asarray(order)
        return cls((sources.x[o] - cx) * scale, (sources.y[o] - cy) * scale,
                   sources.flux[o], sources.snr[o])


@dataclass(frozen=True)
class QuasarImage:
    """The quasar image ``Q`` of an attempt and the point sources fitted to it.

    Attributes
    ----------
    sources : PointSources
        The fit (positions in pixels; its ``model`` also holds any lens-residual templates
        and nuisance sources).
    q, weights : ndarray, (ny, nx)
        ``Q`` (NaN where masked) and its inverse variances (0 = masked).
    psf : ShiftedPSF
        The matched PSF.
    cx, cy : float
        Pixel of the cutout's centre (the origin of the arcsec frame).
    scale : float
        Arcsec per pixel.
    """

    sources: PointSources
    q: np.ndarray
    weights: np.ndarray
    psf: ShiftedPSF
    cx: float
    cy: float
    scale: float

    def to_pixels(self, x, y):
        """Positions in arcsec from the cutout's centre (x = +column, y = +row) as pixels.

        Parameters
        ----------
        x, y : float or array_like
            Arcsec.

        Returns
        -------
        x, y : ndarray
            Pixels (column, row) of the cutout.
        """
        return np.asarray(x) / self.scale + self.cx, np.asarray(y) / self.scale + self.cy

    @cached_property
    def residual(self):
        """``Q`` less the whole fit (point sources, templates, nuisance sources), computed
        once (ndarray, (ny, nx), units of ``Q``)."""
        return self.q - self.sources.model

    def points_only(self):
        """``Q`` less everything of the fit but the point sources (templates, nuisance
        sources).

        Returns
        -------
        ndarray, (ny, nx)
            In the units of ``Q``.
        """
        ps = self.sources
        return self.q - (ps.model - point_model(self.psf, ps.x, ps.y, ps.flux, self.q.shape))


@dataclass
class Attempt:
    """One colour hypothesis for one object, filled in by the image and the lens stage.

    Positions (``images``: the point sources, brightest first as the configuration
    orders them, also read as ``x``, ``y``, ``flux``, ``snr``; ``center``: the lens
    light) are arcsec from the cutout's centre pixel; ``theta12`` in degrees; the other
    fields are the catalogue columns of the same names (:data:`chitah.columns.COLUMNS`).
    """

    hypothesis: str
    status: str = "ok"
    note: str = ""  # why a check rejected it (the catalogue's note)
    case: int = 0
    kind: str = "none"
    images: ImageFit = field(default_factory=ImageFit)  # positions in arcsec
    center: np.ndarray = field(default_factory=lambda: np.full(2, np.nan))  # arcsec
    b4_b1: float = np.nan
    theta12: float = np.nan  # deg
    alpha: float = np.nan
    beta: float = np.nan
    chi2: float = np.nan
    chi2_source_fit: float = np.nan
    chi2_image: float = np.nan
    chi2_flux: float = np.nan
    n_model_images: int = 0
    ext_frac: float = np.nan  # extended quasar-image flux over the point sources' (quads)
    flux_excess: float = np.nan  # doubles: the inner image's excess over an SIS (mag)
    fit: object = None
    flags: int = 0
    templates: bool = False
    fwhm: float = np.nan  # arcsec, of the matched PSF
    peak_z: tuple = (np.nan, np.nan)  # (x, y) of the brightest z pixel (pixels)
    alts: list = field(default_factory=list)  # alternative Attempts of a potential quad
    phot: QuasarImage | None = None  # the quasar image and its point sources
    model_xy: object = None  # (x, y) of the image-plane model's images (arcsec)
    separated: tuple | None = None  # (Q, L): the separated images (NaN where masked)

    @property
    def x(self):
        """Image x positions (arcsec; ``images.x``)."""
        return self.images.x

    @property
    def y(self):
        """Image y positions (arcsec; ``images.y``)."""
        return self.images.y

    @property
    def flux(self):
        """Image fluxes (``images.flux``)."""
        return self.images.flux

    @property
    def snr(self):
        """Image flux signal-to-noise ratios (``images.snr``)."""
        return self.images.snr

    def take(self, other):
        """Become ``other`` in place (for the lists that hold this attempt)."""
        for f in fields(self):
            setattr(self, f.name, getattr(other, f.name))

    def is_lens(self, settings):
        """Whether the attempt is a lens: status "ok" and chi2 below its kind's threshold
        (``settings.chi2_quad`` or ``chi2_double``)."""
        if self.status != "ok" or not np.isfinite(self.chi2):
            return False
        th = settings.chi2_quad if self.kind == "quad" else settings.chi2_double
        return bool(self.chi2 < th)

    def score(self, settings):
        """chi2 over its threshold (inf when the attempt failed): lower is more lens-like."""
        if self.status != "ok" or not np.isfinite(self.chi2):
            return np.inf
        th = settings.chi2_quad if self.kind == "quad" else settings.chi2_double
        return self.chi2 / th
