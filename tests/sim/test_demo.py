"""The simulated survey release (chitah.sim.demo, chitah.sim.field)."""

import numpy as np
import pytest

from chitah.sim.demo import DemoConfig, simulate_release, tile_layout
from chitah.sim.field import FieldConfig, draw_galaxies, draw_stars

SMALL = {"n_tiles": 2, "size": 400, "overlap": 80, "n_quads": 1, "n_doubles": 1,
         "n_duds": 1, "seed": 7, "star_density": 40000.0}


@pytest.fixture(scope="module")
def tiles():
    return simulate_release(DemoConfig(**SMALL))


def test_overlapping_tiles_see_the_same_sky(tiles):
    cfg = DemoConfig(**SMALL)
    _, _, origins, _ = tile_layout(cfg)
    (x0, _), (x1, _) = origins
    assert x1 - x0 == cfg.size - cfg.overlap
    # one projection: the overlap's pixels are the same sky positions
    ra0, dec0 = tiles[0]["wcs"].wcs_pix2world([cfg.size - cfg.overlap], [10], 0)
    ra1, dec1 = tiles[1]["wcs"].wcs_pix2world([0], [10], 0)
    assert ra0[0] == pytest.approx(ra1[0], abs=1e-9) and dec0[0] == pytest.approx(dec1[0])
    # each tile its own coadd: the same objects, other noise and PSF
    a = tiles[0]["images"]["z"][:, -cfg.overlap:].astype(float)
    c = tiles[1]["images"]["z"][:, :cfg.overlap].astype(float)
    assert not np.array_equal(a, c)
    assert np.corrcoef(a.ravel(), c.ravel())[0, 1] > 0.5
    assert tiles[0]["fwhm"]["z"] != tiles[1]["fwhm"]["z"]
    assert all(t["fwhm"]["g"] > t["fwhm"]["z"] for t in tiles)


def test_injected_objects_are_listed_by_the_tile_that_holds_them_best(tiles):
    cfg = DemoConfig(**SMALL)
    truth = [t for tile in tiles for t in tile["truth"]]
    assert len(truth) == cfg.n_tiles * (cfg.n_quads + cfg.n_doubles + cfg.n_duds)
    for tile in tiles:
        for t in tile["truth"]:
            assert t["tile"] == tile["name"]
            x, y = tile["wcs"].wcs_world2pix([t["ra"]], [t["dec"]], 0)
            d = min(x[0], y[0], cfg.size - 1 - x[0], cfg.size - 1 - y[0])
            assert d == pytest.approx(t["edge_dist"], abs=0.6)


def test_rendering_in_two_processes_gives_the_same_tiles(tiles):
    """The field galaxies rendered by forked workers and added in their order: the demo
    release does not depend on the number of processes (the workflow uses 2)."""
    two = simulate_release(DemoConfig(**SMALL), jobs=2)
    for a, b in zip(tiles, two, strict=True):
        for band in "gz":
            assert np.array_equal(a["images"][band], b["images"][band])
            assert np.array_equal(a["variances"][band], b["variances"][band])
            assert np.array_equal(a["mask"][band], b["mask"][band])
        assert len(a["truth"]) == len(b["truth"])
        for ta, tb in zip(a["truth"], b["truth"], strict=True):
            assert ta.keys() == tb.keys()
            for key in ta:  # (values: numbers, strings, lists and arrays, NaN where unset)
                va, vb = ta[key], tb[key]
                if isinstance(va, str):
                    assert va == vb, key
                else:
                    assert np.array_equal(np.asarray(va), np.asarray(vb), equal_nan=True), key


def test_saturated_stars_are_clipped_and_flagged():
    cfg = DemoConfig(**{**SMALL, "saturation": 500.0})  # low: many stars saturate
    tiles = simulate_release(cfg)
    for t in tiles:
        for b in "gz":
            img, mask = t["images"][b], t["mask"][b].astype(bool)
            assert mask.any()
            assert np.all(img[mask] <= cfg.saturation + 1e-3)
            assert not np.any(img[~mask] > cfg.saturation)


def test_field_population_follows_its_counts_and_colours():
    rng = np.random.default_rng(3)
    cfg = FieldConfig()
    gals = draw_galaxies(rng, 4000, cfg)
    z = np.array([g["zmag"] for g in gals])
    assert z.min() >= cfg.galaxy_mag[0] and z.max() <= cfg.galaxy_mag[1]
    # dN/dm ~ 10^(0.33 m): one magnitude fainter holds ~2.1 times as many
    n1 = np.sum((z > 22) & (z < 23))
    n0 = np.sum((z > 21) & (z < 22))
    assert n1 / n0 == pytest.approx(10**0.33, rel=0.15)
    red = np.array([g["kind"] == "early" for g in gals])
    gz = np.array([g["gz"] for g in gals])
    assert np.all(gz[red] >= 1.3) and np.all(gz[~red] <= 1.3)
    bright = z < 19
    assert red[bright].mean() > red[z > 23].mean()  # early types dominate the bright end
    zs, gzs = draw_stars(rng, 3000, cfg)
    assert zs.min() >= 14 and zs.max() <= 24 and gzs.max() > 3.0


@pytest.mark.parametrize(("change", "message"), [
    ({"n_quads": -1}, "DemoConfig.n_quads must be >= 0"),
    ({"n_tiles": 0}, "DemoConfig.n_tiles must be >= 1"),
    ({"size": 1500.0}, "DemoConfig.size must be an integer"),
    ({"pixel_scale": 1e6}, "DemoConfig.pixel_scale must be >= 0.01 and <= 5.0"),
    ({"star_density": -1.0}, "DemoConfig.star_density must be >= 0"),
    ({"overlap": 800}, "DemoConfig.overlap must be in"),
    ({"psf_size": 30}, "DemoConfig.psf_size must be odd")])
def test_demo_options_are_checked_by_name(change, message):
    with pytest.raises(ValueError, match=message):
        DemoConfig(**change)


def test_make_demo_release_names_an_unknown_option(tmp_path):
    from chitah.steps.tile import make_demo_release

    with pytest.raises(ValueError, match=r"demo options: unknown key\(s\) \['n_quad'\]"):
        make_demo_release(tmp_path, {"n_quad": 3})
    assert not list(tmp_path.iterdir())
