"""Flux anomalies of real lensed quasars, measured on the CASTLES quads.

A smooth lens model predicts the images' magnifications; real images depart from them
(microlensing by stars, millilensing by substructure, dust, time delays), and the
departure is heavy-tailed: a few images are a magnitude or more off.  The realistic mock
population (:data:`chitah.sim.simulate.REALISTIC`) draws each image's anomaly from the
ones measured here, by parity (minimum or saddle), instead of a Gaussian.

:func:`measure_anomalies` makes the measurement from a CASTLES-style table;
:data:`CASTLES_ANOMALIES` is its result on ``castles.csv`` (``../shared/data``), kept here
so that mocks can be made without the data (``tests/sim/test_anomalies.py`` checks that
the two agree).

The measurement, per quad with a main lens galaxy:

1. fit an SIE + external shear to the four HST image positions and the lens position
   (``sigma_image`` 5 mas, ``sigma_center`` 10 mas);
2. skip systems the model does not describe (position chi^2 above ``max_chi2``: a second
   lens galaxy, a satellite): their "anomalies" would be the model's error;
3. anomaly of image i: ``m_obs,i - m_model,i``, with ``m_model = -2.5 log10 |mu|``, minus
   the median over the system's images (the source's unknown flux), in the first band of
   F814W, F160W, F555W in which all four images are measured.
"""

from __future__ import annotations

import numpy as np

__all__ = ["CASTLES_ANOMALIES", "draw_anomalies", "measure_anomalies"]

#: Bands tried, in order: F814W is closest to the z band of the mocks.
BANDS = ("F814W", "F160W", "F555W")

#: The result of :func:`measure_anomalies` on ``castles.csv`` (mag, positive = fainter than
#: the model), rounded to 0.01 mag; 15 quads, 60 images (``tests/sim/test_anomalies.py``).
CASTLES_ANOMALIES = {
    "minimum": (0.25, -0.25, -0.42, 0.19, 0.32, -0.32, -0.42, -0.37, 0.42, -0.20, -0.44, -0.46,
                -0.19, -0.10, -0.86, -0.10, 0.63, -0.00, 0.29, 0.14, -0.09, -0.19, -0.11,
                -0.02, -0.17, -0.08, 0.18, -0.18, -0.58, 0.58),
    "saddle": (1.58, -0.36, 0.16, -0.16, 1.05, -1.39, 0.37, 0.49, -0.54, 0.20, 0.44, 2.60,
               0.13, 0.10, 0.10, 0.81, 0.00, -0.65, -0.14, -0.20, 1.09, 0.09, 0.02, 0.25, 0.08,
               0.24, 0.65, -0.42, -0.60, 0.68),
}


def measure_anomalies(systems, *, max_chi2=30.0):
    """Per-image flux anomalies of the quads of a CASTLES-style table.

    Parameters
    ----------
    systems : dict of str -> chitah.io.lenses.KnownLens
        As read by :func:`chitah.io.lenses.read_known_lenses`.
    max_chi2 : float
        Systems whose SIE + shear position fit has a larger chi^2 (5 mas errors) are left
        out.

    Returns
    -------
    dict
        ``"minimum"`` and ``"saddle"``: tuples of anomalies (mag) in table order;
        ``"systems"``: the names used, ``"skipped"``: name -> reason.
    """
    from ..lensmodel import fit_sie

    out = {"minimum": [], "saddle": [], "systems": [], "skipped": {}}
    for name, system in systems.items():
        lens = system.main_lens()
        if system.n_images != 4 or lens is None:
            continue
        mags = next((system.image_mags[b] for b in BANDS if b in system.image_mags
                     and np.all(np.isfinite(system.image_mags[b]))), None)
        if mags is None:
            out["skipped"][name] = "no band with all four images"
            continue
        fit = fit_sie(system.x, system.y, lens, 0.005, 0.01, shear=True)
        if not fit.chi2 <= max_chi2:
            out["skipped"][name] = f"SIE + shear position chi2 {fit.chi2:.1f}"
            continue
        a = mags + 2.5 * np.log10(np.abs(fit.magnification))
        a -= np.median(a)
        for value, mu in zip(a, fit.magnification, strict=True):
            out["saddle" if mu < 0 else "minimum"].append(float(value))
        out["systems"].append(name)
    out["minimum"], out["saddle"] = tuple(out["minimum"]), tuple(out["saddle"])
    return out


def draw_anomalies(rng, magnification, pools=None):
    """Flux anomalies (mag) for images of the given signed magnifications.

    Each image gets an anomaly drawn with replacement from the pool of its parity
    (saddle: ``magnification < 0``), plus a Gaussian jitter of 0.05 mag so that the draws
    are not a handful of repeated values.

    Parameters
    ----------
    rng : numpy.random.Generator
    magnification : array_like
        Signed magnifications of the images.
    pools : dict, optional
        ``"minimum"`` and ``"saddle"`` sequences (default :data:`CASTLES_ANOMALIES`).

    Returns
    -------
    ndarray
        One anomaly per image (mag, positive = fainter).
    """
    pools = pools or CASTLES_ANOMALIES
    mu = np.asarray(magnification, dtype=float)
    out = np.empty(mu.size)
    for k, m in enumerate(mu):
        pool = pools["saddle" if m < 0 else "minimum"]
        out[k] = pool[rng.integers(len(pool))] + rng.normal(0.0, 0.05)
    return out
