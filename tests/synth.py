"""Synthetic cutouts for the tests: an SIE lens galaxy with quasar images, or a non-lens.

CFHTLS-like defaults (paper Section 3): 43 x 43 pixels of 0.186", g and z, PSF FWHM 0.8"
(g) and 0.7" (z).  Fluxes in counts with zero point 30.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from chitah.lensmodel.solve import solve_lens_equation
from chitah.method.psf import gaussian_psf, moffat_alpha_from_fwhm, moffat_psf
from chitah.sim.render import mag_to_flux, point_sources, sersic

SCALE = 0.186
N = 43
C = (N - 1) / 2

#: colours (g - z) of the components
LENS_GZ = 1.8
QSO_BLUE_GZ = 0.2
QSO_RED_GZ = 3.0


def psfs(kind="gaussian", fwhm_g=0.8, fwhm_z=0.7, size=31):
    """(psf_g, psf_z) stamps."""
    if kind == "gaussian":
        return gaussian_psf(size, fwhm_g / SCALE), gaussian_psf(size, fwhm_z / SCALE)
    beta = 3.2
    return (moffat_psf(size, moffat_alpha_from_fwhm(fwhm_g / SCALE, beta), beta),
            moffat_psf(size, moffat_alpha_from_fwhm(fwhm_z / SCALE, beta), beta))


@dataclass
class System:
    g: np.ndarray
    z: np.ndarray
    psf_g: np.ndarray
    psf_z: np.ndarray
    x: np.ndarray          # true image positions (pixels)
    y: np.ndarray
    lens_g: np.ndarray     # noise-free components
    lens_z: np.ndarray
    qso_g: np.ndarray
    qso_z: np.ndarray
    theta_e: float
    n_images: int
    var_g: np.ndarray
    var_z: np.ndarray


def make_system(kind="quad", *, theta_e=1.2, q=0.7, phi=0.4, qso_z=21.0, qso_gz=QSO_BLUE_GZ,
                lens_z=19.0, lens_gz=LENS_GZ, psf="gaussian", noise=(1.0, 3.0), seed=0,
                positions=None):
    """A lens (``kind`` "quad" or "double") or a non-lens ("none": ``positions`` given).

    ``qso_z`` is the z magnitude of the faintest image; ``noise`` the per-pixel sigma of
    the g and z sky (counts).
    """
    rng = np.random.default_rng(seed)
    pg, pz = psfs(psf)
    if kind == "none":
        x, y = (np.asarray(p, dtype=float) for p in positions)
        mu = np.ones(x.size)
    else:
        src = (0.04 * theta_e, 0.02 * theta_e) if kind == "quad" else (0.45 * theta_e,
                                                                      0.25 * theta_e)
        im = solve_lens_equation(*src, theta_e, q, phi)
        x, y, mu = C + im.x / SCALE, C + im.y / SCALE, np.abs(im.magnification)
    fz = mag_to_flux(qso_z) * mu / mu.min() if mu.size else mu
    fg = fz * 10 ** (-0.4 * qso_gz)
    shape = (N, N)
    lz = sersic(shape, C, C, mag_to_flux(lens_z), 0.8 / SCALE, 4.0, 0.75, 0.3, psf=pz)
    lg = sersic(shape, C, C, mag_to_flux(lens_z + lens_gz), 0.8 / SCALE, 4.0, 0.75, 0.3,
                psf=pg)
    qz, qg = point_sources(shape, x, y, fz, pz), point_sources(shape, x, y, fg, pg)
    sg, sz = noise
    g = lg + qg + rng.normal(0, sg, shape) if sg else lg + qg
    z = lz + qz + rng.normal(0, sz, shape) if sz else lz + qz
    return System(g, z, pg, pz, x, y, lg, lz, qg, qz, theta_e, x.size,
                  np.full(shape, max(sg, 1e-6) ** 2), np.full(shape, max(sz, 1e-6) ** 2))


def lens_configurations(n_mock, n_random, seed):
    """Image configurations for the lens-model fits: ``n_mock`` noisy mock quads (SIE +
    shear, 0.03" position noise), then ``n_random`` random quadruplets.

    Returns
    -------
    list of (x, y, centre)
        Image positions (4,) and the lens-light centre (2,), arcsec.
    """
    rng = np.random.default_rng(seed)
    out = []
    while len(out) < n_mock:
        te, q, phi = rng.uniform(0.4, 2.2), rng.uniform(0.35, 0.95), rng.uniform(0, np.pi)
        b = rng.uniform(-0.25, 0.25, 2) * te * (1 - q)
        im = solve_lens_equation(b[0], b[1], te, q, phi, (0, 0), *rng.normal(0, 0.05, 2))
        if len(im) == 4:
            out.append((im.x + rng.normal(0, 0.03, 4), im.y + rng.normal(0, 0.03, 4),
                        rng.normal(0, 0.03, 2)))
    for _ in range(n_random):
        r, t = rng.uniform(0.5, 2.0, 4), rng.uniform(0, 2 * np.pi, 4)
        out.append((r * np.cos(t), r * np.sin(t), rng.normal(0, 0.1, 2)))
    return out
