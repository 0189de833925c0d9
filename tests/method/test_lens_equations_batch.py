"""The lens equation solved for many lenses at once gives each one's images bit for bit
(the image-plane refinement of the lens stage counts its models' images this way)."""

import numpy as np
import pytest

from chitah.lensmodel import imageplane
from chitah.lensmodel.batch import MODELS
from chitah.lensmodel.solve import solve_lens_equation, solve_lens_equations


def _lenses(m, seed):
    rng = np.random.default_rng(seed)
    te = rng.uniform(0.5, 2.5, m)
    q, phi = rng.uniform(0.2, 1.0, m), rng.uniform(-2.0, 2.0, m)
    cx, cy = rng.normal(0.0, 0.3, m), rng.normal(0.0, 0.3, m)
    g1, g2 = rng.normal(0.0, 0.05, m), rng.normal(0.0, 0.05, m)
    sx, sy = cx + rng.normal(0.0, 0.3, m) * te, cy + rng.normal(0.0, 0.3, m) * te
    return sx, sy, te, q, phi, cx, cy, g1, g2


def _same(a, b):
    return (np.array_equal(a.x, b.x) and np.array_equal(a.y, b.y)
            and np.array_equal(a.magnification, b.magnification))


@pytest.mark.parametrize("shear", [False, True])
@pytest.mark.parametrize("m", [1, 3, 40])
def test_many_solves_are_the_single_solves(shear, m):
    sx, sy, te, q, phi, cx, cy, g1, g2 = _lenses(m, 7 + m)
    got = solve_lens_equations(sx, sy, te, q, phi, cx, cy, *((g1, g2) if shear else ()))
    assert len(got) == m
    counts = set()
    for k in range(m):
        ref = solve_lens_equation(sx[k], sy[k], te[k], q[k], phi[k], (cx[k], cy[k]),
                                  *((g1[k], g2[k]) if shear else (0.0, 0.0)))
        assert _same(got[k], ref)
        counts.add(len(ref))
    if m == 40:
        assert {2, 4} <= counts  # doubles and quads among them
    assert solve_lens_equations([], [], [], [], [], [], []) == []


@pytest.mark.parametrize("model", ["sie", "sie_shear", "sis"])
def test_all_images_rows_is_all_images_and_fills_the_cache(model):
    spec = MODELS[model]
    sx, sy, te, q, phi, cx, cy, g1, g2 = _lenses(6, 3)
    e = (1.0 - q) / (1.0 + q)
    e1, e2 = e * np.cos(2 * phi), e * np.sin(2 * phi)
    p = {"sis": np.column_stack([te, cx, cy]),
         "sie": np.column_stack([te, e1, e2, cx, cy]),
         "sie_shear": np.column_stack([te, e1, e2, cx, cy, g1, g2])}[model]
    src = np.column_stack([sx, sy])
    p, src = np.concatenate([p, p[:2]]), np.concatenate([src, src[:2]])  # repeated rows
    cache = {}
    imageplane._all_images(spec, p[1], src[1], cache)  # one known before
    rows = imageplane._all_images_rows(spec, p, src, cache)
    for i, (ax, ay) in enumerate(rows):
        rx, ry = imageplane._all_images(spec, p[i], src[i])
        assert np.array_equal(ax, rx) and np.array_equal(ay, ry)
    assert len(cache) == 6
    for i, (ax, _) in enumerate(imageplane._all_images_rows(spec, p, src)):
        assert np.array_equal(ax, rows[i][0])


@pytest.mark.parametrize("model", ["sis", "sie", "sie_shear"])
def test_mapping_is_the_evaluation_without_derivatives(model):
    spec = MODELS[model]
    rng = np.random.default_rng(5)
    for s, k in ((1, 4), (7, 4), (30, 2)):
        p = np.column_stack([rng.uniform(0.5, 2.0, s), rng.normal(0.0, 0.3, (s, 2)),
                             rng.normal(0.0, 0.2, (s, 2)), rng.normal(0.0, 0.05, (s, 2))])
        p[:3, 1:3] = [[0.0, 0.0], [1e-7, 0.0], [3e-7, -2e-7]][:s]  # round: E_MIN
        p = p[:, [0, 3, 4]] if model == "sis" else p[:, :spec.n_params]
        x, y = rng.normal(0.0, 1.5, (s, k)), rng.normal(0.0, 1.5, (s, k))
        ev = spec.evaluate(p, x, y, True)
        beta, hess = spec.mapping(p, x, y)
        assert np.array_equal(beta, ev.beta) and np.array_equal(hess, ev.hess)
