"""Space-based images of known lensed quasars degraded to ground-based survey images.

A lens of ``real_lenses/`` (:func:`chitah.io.lenses.read_real_lenses`) is one band.  Its
quasar images are fitted as point sources (Gaussians of the instrument's FWHM, at the
published pixels, with a constant) and subtracted: what is left is the lens light (and
the quasar's PSF wings, which this split leaves to the lens).  The red band is the image;
the blue band is a colour-shifted copy (lens light times ``10**(-0.4 lens_gz)``, quasar
light times ``10**(-0.4 qso_gz)``): the real morphology with assumed colours.  Both are
convolved to the survey's seeing, resampled onto its pixels about the lens, scaled so that
the quasar images sum to ``qso_z`` and given the survey's sky and Poisson noise.
"""

from __future__ import annotations

import numpy as np
from scipy.ndimage import gaussian_filter, map_coordinates

from ..sim.render import mag_to_flux
from ..sim.simulate import SurveyConfig

__all__ = ["INSTRUMENT_FWHM", "degrade_real_lens", "split_quasar_light"]

#: FWHM (arcsec) of the PSF of each instrument and band of ``real_lenses/`` (their
#: handbooks), by the token in the file name.
INSTRUMENT_FWHM = {"WFC3IR_F160W": 0.15, "WFC3IR_filter-unrecorded": 0.15,
                   "JWST-MIRI_F560W": 0.21, "WFC3UVIS": 0.07, "NICMOS2_F160W": 0.16,
                   "WFPC2PC_F814W": 0.09}

_SIGMA = 1.0 / (2.0 * np.sqrt(2.0 * np.log(2.0)))  # sigma / FWHM of a Gaussian


def _fwhm_of(file):
    for token, fwhm in INSTRUMENT_FWHM.items():
        if token in file:
            return fwhm
    raise ValueError(f"{file}: no PSF FWHM known for its instrument "
                     f"(known: {sorted(INSTRUMENT_FWHM)})")


def split_quasar_light(image, xy, fwhm_pix):
    """The quasar images of ``image`` as Gaussian point sources at the pixels ``xy``.

    Parameters
    ----------
    image : ndarray, (ny, nx)
        Sky-subtracted (non-finite pixels are ignored).
    xy : ndarray, (n, 2)
        Image pixels (column, row).
    fwhm_pix : float
        PSF FWHM (pixels).

    Returns
    -------
    quasar : ndarray, (ny, nx)
        The fitted point sources (non-negative fluxes).
    flux : ndarray, (n,)
        Their fluxes (image units times pixels).
    """
    ny, nx = image.shape
    yy, xx = np.mgrid[:ny, :nx]
    sig = fwhm_pix * _SIGMA
    basis = np.array([np.exp(-0.5 * ((xx - x) ** 2 + (yy - y) ** 2) / sig**2)
                      / (2 * np.pi * sig**2) for x, y in xy])
    near = np.zeros(image.shape, bool)
    for x, y in xy:
        near |= np.hypot(xx - x, yy - y) < 2.0 * fwhm_pix
    near &= np.isfinite(image)
    a = np.column_stack([basis[:, near].T, np.ones(near.sum())])
    coef = np.linalg.lstsq(a, image[near], rcond=None)[0]
    flux = np.clip(coef[:-1], 0.0, None)
    return np.tensordot(flux, basis, axes=1), flux


def degrade_real_lens(lens, *, survey=None, qso_z=20.0, qso_gz=0.3, lens_gz=1.8, seed=0):
    """A :class:`chitah.io.lenses.RealLensImage` as survey-like g and z cutouts.

    Parameters
    ----------
    lens : chitah.io.lenses.RealLensImage
    survey : SurveyConfig, optional
        The survey (default: CFHTLS-like, Gaussian PSFs of 0.8" and 0.7").
    qso_z : float
        AB magnitude in z of the quasar images together.
    qso_gz, lens_gz : float
        Assumed ``g - z`` of the quasar and of the lens light.
    seed : int
        Of the noise.

    Returns
    -------
    dict
        ``g``, ``z``, ``var_g``, ``var_z``, ``psf_g``, ``psf_z``, ``pixel_scale`` and
        ``x``, ``y``: the published image positions (arcsec from the cutout centre, the
        lens; x = +column, y = +row of the input).
    """
    survey = survey or SurveyConfig()
    rng = np.random.default_rng(seed)
    s_in, s_out, n = lens.pixel_scale, survey.pixel_scale, survey.size
    fwhm_in = _fwhm_of(lens.file)
    img = np.asarray(lens.image, dtype=float)
    edge = np.concatenate([img[:3].ravel(), img[-3:].ravel(), img[:, :3].ravel(),
                           img[:, -3:].ravel()])
    img = np.nan_to_num(img - np.nanmedian(edge))
    quasar, flux = split_quasar_light(img, lens.images_xy, fwhm_in / s_in)
    if not flux.sum() > 0:
        raise ValueError(f"{lens.file}: no quasar flux at the listed image pixels")
    scale = mag_to_flux(qso_z, survey.zeropoint) / flux.sum()
    galaxy = img - quasar
    c = (n - 1) / 2.0
    jj, ii = np.meshgrid(np.arange(n), np.arange(n))
    cols = lens.lens_xy[0] + (jj - c) * s_out / s_in
    rows = lens.lens_xy[1] + (ii - c) * s_out / s_in
    pg, pz = survey.psfs()
    sky = survey.sky_sigma()
    out = {"pixel_scale": s_out, "psf_g": pg, "psf_z": pz,
           "x": (lens.images_xy[:, 0] - lens.lens_xy[0]) * s_in,
           "y": (lens.images_xy[:, 1] - lens.lens_xy[1]) * s_in}
    for band, fwhm, gz, sig in (("g", survey.fwhm_g, None, sky[0]),
                                ("z", survey.fwhm_z, 0.0, sky[1])):
        both = galaxy * 10 ** (-0.4 * (lens_gz if gz is None else gz)) \
            + quasar * 10 ** (-0.4 * (qso_gz if gz is None else gz))
        kernel = np.sqrt(max(fwhm**2 - fwhm_in**2, 0.0)) / s_in * _SIGMA
        pad = int(np.ceil(4 * kernel)) + 1
        smooth = gaussian_filter(np.pad(both, pad), kernel, mode="constant")
        model = map_coordinates(smooth, [rows + pad, cols + pad], order=1, cval=0.0) \
            * (s_out / s_in) ** 2 * scale
        var = sig**2 + np.clip(model, 0, None) / survey.gain
        out[band] = model + rng.normal(0.0, 1.0, model.shape) * np.sqrt(var)
        out[f"var_{band}"] = var
    return out
