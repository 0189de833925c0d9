"""Real lenses (CASTLES, COSMOS 5921+0638) through the paper's SIE / SIS fits."""

import numpy as np
import pytest

from chitah.io.lenses import read_known_lenses
from chitah.lensmodel import fit_sie, fit_sie_batch

#: Systems with more than four quasar images, fitted with their four brightest-lettered
#: images A-D, and why each is (or is not) a single-SIE quad.
NOT_PLAIN_QUADS = {
    "SDSS1004+4112": "cluster lens (15 arcsec images, 5 images): no single galaxy-scale SIE",
    "B1359+154": "six images from a compact group of three galaxies",
    "RXJ1131-1231": "component E is not a fifth quasar image of the SIE; A-D are a fold quad",
}


@pytest.fixture(scope="module")
def castles(shared_data):
    return read_known_lenses(shared_data / "lensed_quasars" / "castles.csv")


def _quads(castles):
    return {n: s for n, s in castles.items() if s.n_images == 4 and s.main_lens() is not None}


def test_every_castles_quad_fits_a_single_sie(castles):
    quads = _quads(castles)
    assert len(quads) == 18
    x = np.array([s.x for s in quads.values()])
    y = np.array([s.y for s in quads.values()])
    c = np.array([s.main_lens() for s in quads.values()])
    fits = fit_sie_batch(x, y, c)  # paper settings: sigma_image = sigma_c = 0.2"
    bad = {n: float(f) for n, f in zip(quads, fits.chi2, strict=True) if not f < 4}
    assert not bad, f"quads with chi2 >= 4: {bad}"
    assert np.all(fits.theta_e > 0.2)


def test_systems_beyond_four_images(castles):
    """The exclusions are for the stated physical reasons, checked where they show."""
    def fit_abcd(name):
        s = castles[name]
        idx = [s.image_names.index(k) for k in "ABCD"]
        return fit_sie(s.x[idx], s.y[idx], s.main_lens())

    assert fit_abcd("SDSS1004+4112").chi2 > 4  # cluster lens: an SIE at G cannot do it
    assert fit_abcd("RXJ1131-1231").chi2 < 4
    assert castles["B1359+154"].n_images == 6
    assert set(NOT_PLAIN_QUADS) == {n for n, s in castles.items() if s.n_images > 4}


def test_cosmos_5921_0638(shared_data):
    lens = read_known_lenses(shared_data / "lensed_quasars" / "anguita2009_cosmos5921_0638.csv")
    s = lens["COSMOS5921+0638"]
    fit = fit_sie(s.x, s.y, s.main_lens())
    assert fit.chi2 < 4
    # published 0.70" (Faure et al. 2008), 0.71" (Anguita et al. 2009), CHITAH 0.74"
    assert 0.66 < fit.theta_e < 0.78
    assert 0.66 < fit.theta_e_circ < 0.78


def test_random_position_angles_are_rejected_at_the_measured_rate(castles):
    """Same radii as the real quads, random angles: the paper's chi2 rejects ~23% (chi2 > 4).

    The rate depends on the geometry.  Nearly equal radii sit on an Einstein ring of
    radius theta_e, which maps every angle to one source (beta = 0): the source-plane chi^2
    cannot reject them (HE0435, Q2237, ...).  Sub-arcsec systems are within a few
    sigma_image = 0.2" of any configuration.  Large, unequal-radius systems are rejected.
    """
    quads = _quads(castles)
    rng = np.random.default_rng(2015)
    n_draw = 60
    x, y, c = [], [], []
    for s in quads.values():
        lc = s.main_lens()
        r = np.hypot(s.x - lc[0], s.y - lc[1])
        t = rng.uniform(0, 2 * np.pi, (n_draw, 4))
        x.append(lc[0] + r * np.cos(t))
        y.append(lc[1] + r * np.sin(t))
        c.append(np.tile(lc, (n_draw, 1)))
    fits = fit_sie_batch(np.concatenate(x), np.concatenate(y), np.concatenate(c))
    rejected = (fits.chi2 > 4).reshape(len(quads), n_draw).mean(axis=1)
    rate = dict(zip(quads, rejected, strict=True))
    assert 0.15 < rejected.mean() < 0.32
    assert rate["RXJ0911+0551"] > 0.6 and rate["HST14176+5226"] > 0.5
    assert rate["PMNJ0134-0931"] < 0.05 and rate["Q2237+030"] < 0.05
