"""CFHTLS-like mock lensed quasars and duds: the test bench of Section 3.

The paper used SIMCT mocks on real CFHTLS galaxies and 383 Space Warps duds; neither is
available, so this module makes both from a documented recipe (all numbers in
:class:`SurveyConfig` and :class:`PopulationConfig`; the defaults follow Section 3).

* 8" x 8" cutouts (43 x 43 pixels of 0.186"), g and z, zero point 30 (AB).
* PSF: Gaussian (FWHM 0.8" g, 0.7" z) or Moffat (beta 3.2, FWHM 0.77"/0.68" from the
  paper's alpha = 0.78"/0.69").
* Noise: sky from 5-sigma point-source depths (g 25.5, z 23.6; CFHTLS-Wide-like) plus
  source Poisson noise; the variance planes are written with the images.
* Lens galaxies: elliptical Sersic (n 2.5-5) with red colours (g - z 1.4-2.2), a colour
  gradient (g-band half-light radius 5-25% larger than in z: bluer outskirts, as in
  early-type galaxies), brightness and size growing with theta_e, light aligned with the
  mass to ~15 deg, sometimes a neighbour galaxy.
* Mass: SIE (theta_e 0.3"-2.5", q_mass 0.4-1) plus external shear (sigma 0.04 per
  component) with a small mass-light offset; quasar images from solving the lens
  equation; image fluxes = source flux x |magnification| x a flux anomaly (0.2 mag
  sigma per image: microlensing, dust, time delays); systems whose brightest image
  outshines the faintest more than 20 times (the faint one lost in the lens) are redrawn.
* ``REALISTIC`` (``--population realistic``): per-image flux anomalies drawn from those
  of the CASTLES quads (:mod:`chitah.sim.anomalies`: heavy-tailed, saddles fainter), the
  shear of real lens environments, and a lensed host galaxy (:mod:`chitah.sim.host`) in
  half of the systems.
* Quasars: blue (g - z ~ N(0.3, 0.25)); a fraction (10%) red (g - z 2.5-3.5), which
  makes Cases 3/4.  The faintest image's z magnitude is drawn uniformly within one of
  the three brightness groups (bright < 22.5, faint 22.5-24, ultra-faint 24-25.5), the
  group chosen with equal odds, so every group x separation class is populated.

Every object has its own random stream (``seed``, type, index), so object i is the same
whatever the size of the run.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field

import numpy as np

from ..bounds import PIXEL_SCALE_RANGE, check_fields, check_number
from ..lensmodel.solve import solve_lens_equation
from ..method.psf import gaussian_psf, moffat_psf
from .anomalies import draw_anomalies
from .duds import DUD_KINDS, render_dud
from .host import lensed_host
from .render import add_noise, mag_to_flux, point_sources, sersic

__all__ = ["BRIGHTNESS_GROUPS", "POPULATIONS", "REALISTIC", "PopulationConfig", "SurveyConfig",
           "simulate", "truth_table"]

#: z-band magnitude of the faintest image, per brightness group (Section 3)
BRIGHTNESS_GROUPS = {"bright": (20.0, 22.5), "faint": (22.5, 24.0), "ultrafaint": (24.0, 25.5)}
#: theta_e (arcsec) separating the "small" and "large" separation classes
SEPARATION_SPLIT = 1.1
_TYPE_CODE = {"quad": 1, "double": 2, "dud": 3}


_POSITIVE = (0, None, True)
#: The range of every number of :class:`SurveyConfig` (see :func:`chitah.bounds.check_fields`).
_SURVEY_BOUNDS = {
    "pixel_scale": PIXEL_SCALE_RANGE, "size": (11, 1001), "zeropoint": (0, 40),
    "depth_g": (0, 40), "depth_z": (0, 40), "gain": _POSITIVE, "fwhm_g": _POSITIVE,
    "fwhm_z": _POSITIVE, "moffat_beta": (1, None, True), "moffat_alpha_g": _POSITIVE,
    "moffat_alpha_z": _POSITIVE, "psf_size": (3, 501),
}


@dataclass(frozen=True)
class SurveyConfig:
    """Imaging of the mocks (CFHTLS-Wide-like by default)."""

    pixel_scale: float = 0.186
    size: int = 43
    zeropoint: float = 30.0
    depth_g: float = 25.5
    depth_z: float = 23.6
    gain: float = 1.0
    psf: str = "gaussian"
    fwhm_g: float = 0.8
    fwhm_z: float = 0.7
    moffat_beta: float = 3.2
    moffat_alpha_g: float = 0.78
    moffat_alpha_z: float = 0.69
    psf_size: int = 31

    def __post_init__(self):
        check_fields(self, _SURVEY_BOUNDS)
        if self.psf not in ("gaussian", "moffat"):
            msg = f"SurveyConfig.psf must be 'gaussian' or 'moffat', got {self.psf!r}"
            raise ValueError(msg)
        if self.size % 2 == 0 or self.psf_size % 2 == 0:
            msg = "SurveyConfig: size and psf_size must be odd"
            raise ValueError(msg)

    def psfs(self):
        """(psf_g, psf_z) stamps."""
        s = self.pixel_scale
        if self.psf == "gaussian":
            return gaussian_psf(self.psf_size, self.fwhm_g / s), gaussian_psf(self.psf_size,
                                                                              self.fwhm_z / s)
        b = self.moffat_beta
        return (moffat_psf(self.psf_size, self.moffat_alpha_g / s, b),
                moffat_psf(self.psf_size, self.moffat_alpha_z / s, b))

    def sky_sigma(self):
        """Per-pixel sky sigma (counts) of g and z from the 5-sigma point-source depths.

        A point source measured with its PSF has SNR = F / (sigma sqrt(A)) with the noise
        area ``A = 1 / sum(psf^2)``.
        """
        out = []
        for depth, psf in zip((self.depth_g, self.depth_z), self.psfs(), strict=True):
            area = 1.0 / np.sum(psf**2)
            out.append(mag_to_flux(depth, self.zeropoint) / (5.0 * np.sqrt(area)))
        return tuple(out)


@dataclass(frozen=True)
class PopulationConfig:
    """Lenses, quasars and their light (ranges are uniform unless said otherwise)."""

    theta_e: tuple = (0.3, 2.5)
    q_mass: tuple = (0.4, 1.0)
    shear_sigma: float = 0.04
    shear_max: float = 0.15
    mass_offset: float = 0.02          # arcsec, sigma per axis, mass vs light centre
    lens_zmag_at_1arcsec: float = 19.6  # z mag of a theta_e = 1" lens; ~ -2.5 log10 theta_e
    lens_zmag_scatter: float = 0.4
    lens_gz: tuple = (1.4, 2.2)
    lens_n: tuple = (2.5, 5.0)
    lens_reff_at_1arcsec: float = 0.8  # arcsec, grows as theta_e^0.7
    light_pa_scatter: float = 15.0     # deg
    colour_gradient: tuple = (0.05, 0.25)  # r_eff(g) / r_eff(z) - 1 (bluer outskirts)
    neighbour_probability: float = 0.2
    qso_gz_mean: float = 0.3
    qso_gz_sigma: float = 0.25
    red_fraction: float = 0.1
    red_qso_gz: tuple = (2.5, 3.5)
    max_flux_ratio: float = 20.0       # brightest / faintest image; beyond, redrawn
    flux_anomaly: float = 0.2          # mag, sigma per image: microlensing, dust, delays
    anomalies: str = "gaussian"        # or "castles": drawn from the real quads (anomalies.py)
    host_fraction: float = 0.0         # systems with a lensed host galaxy
    host_dmag: tuple = (1.5, 3.5)      # host z mag minus the unlensed quasar's
    host_gz: tuple = (0.5, 1.5)
    host_reff: tuple = (0.1, 0.4)      # arcsec
    group_weights: dict = field(default_factory=lambda: {g: 1.0 for g in BRIGHTNESS_GROUPS})
    dud_kinds: tuple = DUD_KINDS

    def __post_init__(self):
        if self.anomalies not in ("gaussian", "castles"):
            msg = f"PopulationConfig.anomalies must be 'gaussian' or 'castles', got " \
                  f"{self.anomalies!r}"
            raise ValueError(msg)
        check_fields(self, {"host_fraction": (0, 1), "flux_anomaly": (0, None),
                            "shear_sigma": (0, None), "shear_max": (0, 1),
                            "red_fraction": (0, 1), "neighbour_probability": (0, 1)})


#: Lenses that look like the real ones (issue 18): per-image flux anomalies drawn from the
#: CASTLES quads (heavy-tailed, saddles demagnified: :mod:`chitah.sim.anomalies`), the
#: external shear of real lens environments (sigma 0.07 per component, median |gamma|
#: 0.08; the CASTLES quads' SIE + shear fits give a median of 0.11), and a lensed host
#: galaxy in half of the systems (1.5-3.5 mag fainter than the unlensed quasar in z).
REALISTIC = PopulationConfig(anomalies="castles", shear_sigma=0.07, shear_max=0.25,
                             host_fraction=0.5)
#: The named populations of ``chitah simulate`` / ``chitah study --population``.
POPULATIONS = {"study": PopulationConfig(), "realistic": REALISTIC}


def truth_row(size):
    """An empty truth row (NaN numbers, empty strings) of a mock of ``size`` pixels.

    Parameters
    ----------
    size : int
        Cutout side (pixels).

    Returns
    -------
    dict
        The columns of a truth table (:func:`truth_table`).
    """
    nan4 = [np.nan] * 4
    return {"type": "", "dud_kind": "", "group": "", "sep": "", "theta_e": np.nan,
            "q": np.nan, "pa": np.nan, "gamma1": np.nan, "gamma2": np.nan,
            "mass_x": np.nan, "mass_y": np.nan, "light_x": np.nan, "light_y": np.nan,
            "source_x": np.nan, "source_y": np.nan, "n_images": 0, "img_x": list(nan4),
            "img_y": list(nan4), "img_mu": list(nan4), "img_zmag": list(nan4),
            "faintest_zmag": np.nan, "qso_gz": np.nan, "red_qso": False,
            "expected_case": 0, "lens_zmag": np.nan, "lens_gz": np.nan, "lens_reff": np.nan,
            "lens_n": np.nan, "lens_q": np.nan, "lens_pa": np.nan, "colour_gradient": np.nan,
            "host_zmag": np.nan, "cutout_size": size}


def _lens_light(rng, pop, theta_e, mass_pa):
    zmag = pop.lens_zmag_at_1arcsec - 2.5 * np.log10(theta_e) + rng.normal(0,
                                                                          pop.lens_zmag_scatter)
    reff = pop.lens_reff_at_1arcsec * theta_e**0.7 * np.exp(rng.normal(0, 0.2))
    return {"lens_zmag": float(np.clip(zmag, 16.5, 23.0)), "lens_gz": rng.uniform(*pop.lens_gz),
            "lens_reff": float(np.clip(reff, 0.25, 2.5)), "lens_n": rng.uniform(*pop.lens_n),
            "lens_q": rng.uniform(0.55, 1.0),
            "lens_pa": float((mass_pa + rng.normal(0, pop.light_pa_scatter)) % 180.0)}


def _draw_lens(rng, kind, pop):
    """Mass, source and images of a lens with ``kind`` 'quad' or 'double'."""
    for _ in range(1000):
        te = rng.uniform(*pop.theta_e)
        q = rng.uniform(*pop.q_mass)
        phi = rng.uniform(0, np.pi)
        g = rng.normal(0, pop.shear_sigma, 2)
        gmod = np.hypot(*g)
        if gmod > pop.shear_max:
            g *= pop.shear_max / gmod
        off = rng.normal(0, pop.mass_offset, 2)
        for _ in range(40):
            if kind == "quad":  # inside the astroid caustic, roughly
                half = te * max(0.03, 0.5 * (1 - q) + 1.5 * np.hypot(*g))
                b = off + rng.uniform(-half, half, 2)
            else:  # inside the cut, outside the caustic
                r, a = te * np.sqrt(rng.uniform(0.02, 0.8)), rng.uniform(0, 2 * np.pi)
                b = off + r * np.array([np.cos(a), np.sin(a)])
            im = solve_lens_equation(b[0], b[1], te, q, phi, off, *g)
            if len(im) != (4 if kind == "quad" else 2):
                continue
            mu = np.abs(im.magnification)
            if mu.max() / mu.min() <= pop.max_flux_ratio:
                return te, q, phi, g, off, b, im
    msg = f"could not draw a {kind} in 40000 tries: check PopulationConfig"
    raise RuntimeError(msg)


def render_lens(rng, kind, survey, pop, psfs):
    """Draw and render one lensed quasar.

    Parameters
    ----------
    rng : numpy.random.Generator
    kind : {"quad", "double"}
    survey : SurveyConfig
    pop : PopulationConfig
    psfs : tuple of ndarray
        Blue- and red-band PSF stamps.

    Returns
    -------
    images : tuple of ndarray
        The blue- and red-band cutouts (noise-free where ``survey`` says so).
    truth : dict
        Its truth row (:func:`truth_row`).
    """
    te, q, phi, g, off, b, im = _draw_lens(rng, kind, pop)
    n, s = survey.size, survey.pixel_scale
    c = (n - 1) / 2.0
    jitter = rng.uniform(-0.5, 0.5, 2)  # the galaxy is within half a pixel of the centre
    lx, ly = c + jitter
    light = _lens_light(rng, pop, te, np.rad2deg(phi))
    group = rng.choice(list(pop.group_weights), p=_norm(pop.group_weights))
    faint = rng.uniform(*BRIGHTNESS_GROUPS[group])
    mu = np.abs(im.magnification)
    red = rng.random() < pop.red_fraction
    gz = rng.uniform(*pop.red_qso_gz) if red else rng.normal(pop.qso_gz_mean, pop.qso_gz_sigma)
    if pop.anomalies == "castles":
        dmag = draw_anomalies(rng, im.magnification)
    else:
        dmag = rng.normal(0.0, pop.flux_anomaly, mu.size) if pop.flux_anomaly > 0 \
            else np.zeros(mu.size)
    fz = mu * 10 ** (-0.4 * dmag)
    source_z = mag_to_flux(faint, survey.zeropoint) / fz.min()  # unlensed quasar flux
    fz = source_z * fz
    fg = fz * 10 ** (-0.4 * gz)
    x, y = lx + im.x / s, ly + im.y / s
    shape = (n, n)
    images, comps = {}, {}
    gradient = rng.uniform(*pop.colour_gradient)
    light["colour_gradient"] = gradient
    for band, psf, f, mag_off, grad in (("g", psfs[0], fg, light["lens_gz"], 1 + gradient),
                                        ("z", psfs[1], fz, 0.0, 1.0)):
        lens = sersic(shape, lx, ly, mag_to_flux(light["lens_zmag"] + mag_off, survey.zeropoint),
                      light["lens_reff"] * grad / s, light["lens_n"], light["lens_q"],
                      np.deg2rad(light["lens_pa"]), psf=psf)
        qso = point_sources(shape, x, y, f, psf)
        comps[band] = (lens, qso)
        images[band] = lens + qso
    host = _maybe_host(rng, pop, survey, psfs, (lx, ly), (te, q, phi, g, off, b), source_z)
    for band in ("g", "z"):
        if band in host:
            images[band] = images[band] + host[band]
    _maybe_neighbour(rng, images, survey, pop, psfs, (lx, ly))
    truth = truth_row(n)
    # Table 1: the colour order, and what is brighter at the brightest z pixel
    lens_peak, qso_peak = comps["z"][0].max(), comps["z"][1].max()
    bluer = gz < light["lens_gz"]
    truth["expected_case"] = (1 if lens_peak >= qso_peak else 2) if bluer else \
        (3 if lens_peak >= qso_peak else 4)
    truth.update(light)
    k = len(im)
    order = np.argsort(-mu)
    truth.update({
        "type": kind, "group": str(group), "sep": "large" if te > SEPARATION_SPLIT else "small",
        "theta_e": te, "q": q, "pa": float(np.rad2deg(phi) % 180.0), "gamma1": float(g[0]),
        "gamma2": float(g[1]), "light_x": (lx - c) * s, "light_y": (ly - c) * s,
        "mass_x": (lx - c) * s + off[0], "mass_y": (ly - c) * s + off[1],
        "source_x": (lx - c) * s + b[0], "source_y": (ly - c) * s + b[1], "n_images": k,
        "faintest_zmag": faint, "qso_gz": gz, "red_qso": bool(red),
        "host_zmag": host.get("zmag", np.nan),
    })
    for col, vals in (("img_x", (x[order] - c) * s), ("img_y", (y[order] - c) * s),
                      ("img_mu", im.magnification[order]),
                      ("img_zmag", faint - 2.5 * np.log10(fz[order] / fz.min()))):
        truth[col][:k] = vals
    return images, truth


def _maybe_host(rng, pop, survey, psfs, center, mass, source_z):
    """The lensed host galaxy's g and z images (and its z mag), or {} without one."""
    if pop.host_fraction <= 0 or not rng.random() < pop.host_fraction:
        return {}
    te, q, phi, g, off, b = mass
    zmag = -2.5 * np.log10(source_z) + survey.zeropoint + rng.uniform(*pop.host_dmag)
    gz, reff = rng.uniform(*pop.host_gz), rng.uniform(*pop.host_reff)
    q_src, pa_src = rng.uniform(0.4, 1.0), rng.uniform(0, np.pi)
    shape = (survey.size, survey.size)
    out = {"zmag": float(zmag)}
    for band, psf, m in (("g", psfs[0], zmag + gz), ("z", psfs[1], zmag)):
        out[band] = lensed_host(shape, *center, survey.pixel_scale, te, q, phi, off, g[0], g[1],
                                b[0], b[1], mag_to_flux(m, survey.zeropoint), reff, 1.0, q_src,
                                pa_src, psf)
    return out


def _norm(weights):
    w = np.array(list(weights.values()), dtype=float)
    return w / w.sum()


def _maybe_neighbour(rng, images, survey, pop, psfs, center):
    if rng.random() >= pop.neighbour_probability:
        return
    n, s = survey.size, survey.pixel_scale
    r, a = rng.uniform(2.8, 4.5) / s, rng.uniform(0, 2 * np.pi)
    x, y = center[0] + r * np.cos(a), center[1] + r * np.sin(a)
    zmag, gz = rng.uniform(20.5, 23.5), rng.uniform(0.6, 2.0)
    reff, nser, q, pa = rng.uniform(0.2, 0.6) / s, rng.uniform(1, 4), rng.uniform(0.4, 1), \
        rng.uniform(0, np.pi)
    for band, psf, m in (("g", psfs[0], zmag + gz), ("z", psfs[1], zmag)):
        images[band] = images[band] + sersic((n, n), x, y, mag_to_flux(m, survey.zeropoint),
                                             reff, nser, q, pa, psf=psf)


def simulate(n_quads=2000, n_doubles=3000, n_duds=400, *, survey=None, population=None,
             seed=1, progress=None):
    """Make mock quads, doubles and duds.

    Parameters
    ----------
    n_quads, n_doubles, n_duds : int
        How many of each (the paper: ~2000, ~3000 and 383).
    survey : SurveyConfig, optional
    population : PopulationConfig, optional
    seed : int
        Seed of every random draw.
    progress : callable, optional
        Called with the number of objects made, after each one.

    Returns
    -------
    dict
        ``ids`` (list of str), ``images`` {"g", "z"} (N, n, n) float32, ``variances``
        likewise, ``psfs`` {"g", "z"}, ``truth`` (list of dicts, one per object: see
        :func:`truth_table`), ``pixel_scale``, ``config`` (the settings used).
    """
    for name, n in (("n_quads", n_quads), ("n_doubles", n_doubles), ("n_duds", n_duds)):
        check_number(n, name, integer=True, low=0)
    check_number(seed, "seed", integer=True, low=0)
    survey = survey or SurveyConfig()
    population = population or PopulationConfig()
    psfs = survey.psfs()
    sky = survey.sky_sigma()
    n_total = n_quads + n_doubles + n_duds
    size = survey.size
    out = {"g": np.empty((n_total, size, size), np.float32),
           "z": np.empty((n_total, size, size), np.float32)}
    var = {"g": np.empty_like(out["g"]), "z": np.empty_like(out["z"])}
    ids, truths = [], []
    plan = [("quad", i) for i in range(n_quads)] + [("double", i) for i in range(n_doubles)] \
        + [("dud", i) for i in range(n_duds)]
    for k, (kind, i) in enumerate(plan):
        rng = np.random.default_rng([seed, _TYPE_CODE[kind], i])
        if kind == "dud":
            dud = population.dud_kinds[i % len(population.dud_kinds)]
            images, extra = render_dud(rng, dud, survey, psfs)
            truth = truth_row(size)
            truth.update(extra)
            truth.update({"type": "dud", "dud_kind": dud})
        else:
            images, truth = render_lens(rng, kind, survey, population, psfs)
        for band, sig in zip(("g", "z"), sky, strict=True):
            img, v = add_noise(images[band], sig, survey.gain, rng)
            out[band][k], var[band][k] = img, v
        ids.append(f"{kind}{i:05d}")
        truth["id"] = ids[-1]
        truths.append(truth)
        if progress is not None:
            progress(1)
    return {"ids": ids, "images": out, "variances": var,
            "psfs": {"g": psfs[0], "z": psfs[1]}, "truth": truths,
            "pixel_scale": survey.pixel_scale,
            "config": {"survey": asdict(survey), "population": asdict(population),
                       "seed": seed, "n_quads": n_quads, "n_doubles": n_doubles,
                       "n_duds": n_duds}}


def truth_table(truths):
    """The truth rows as an astropy Table (one row per object, ``id`` first)."""
    from astropy.table import Table

    names = ["id"] + [k for k in truths[0] if k != "id"]
    cols = {k: [t[k] for t in truths] for k in names}
    return Table(cols, names=names)
