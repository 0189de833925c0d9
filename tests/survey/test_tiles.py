"""Tiles, detection, star PSFs and cutouts (synthetic tiles and the real BASS/MzLS field)."""

import os

import numpy as np
import pytest
from astropy.io import fits
from astropy.table import Table
from astropy.wcs import WCS

from chitah.io.tiles import Tile, TileError, find_tiles, folder_names, open_tile, sibling_files
from chitah.method.psf import gaussian_psf, psf_fwhm
from chitah.sim.render import point_sources
from chitah.survey.cutouts import cutout_side, make_cutouts, resample_psf
from chitah.survey.detect import detect_tile
from chitah.survey.starpsf import (
    PSFError,
    PSFFallbackWarning,
    _nearest_neighbour,
    build_psf,
    concentration_locus,
    psfex_stamp,
    select_stars,
)


def _wcs(n, scale=0.2):
    w = WCS(naxis=2)
    w.wcs.ctype = ["RA---TAN", "DEC--TAN"]
    w.wcs.crval = [150.0, 2.0]
    w.wcs.crpix = [n / 2, n / 2]
    w.wcs.cd = [[-scale / 3600, 0], [0, scale / 3600]]
    return w


def _star_field(n=400, n_stars=40, fwhm=4.0, seed=0):
    """Stars on a jittered grid (no blends), Gaussian PSF, white noise of sigma 5."""
    rng = np.random.default_rng(seed)
    k = int(np.ceil(np.sqrt(n_stars)))
    g = np.linspace(30, n - 30, k)
    gx, gy = np.meshgrid(g, g)
    x = gx.ravel()[:n_stars] + rng.uniform(-3, 3, n_stars)
    y = gy.ravel()[:n_stars] + rng.uniform(-3, 3, n_stars)
    img = point_sources((n, n), x, y, rng.uniform(2e4, 8e4, n_stars), gaussian_psf(31, fwhm))
    return img + rng.normal(0, 5.0, img.shape), x, y


def _write(path, img, header, **ext):
    hdus = [fits.PrimaryHDU(img.astype(np.float32), header=header)]
    for name, arr in ext.items():
        hdus.append(fits.ImageHDU(arr.astype(np.float32), header=header, name=name))
    fits.HDUList(hdus).writeto(path)


def test_formats_noise_and_masks(tmp_path):
    img, _, _ = _star_field()
    h = _wcs(400).to_header()
    _write(tmp_path / "a_z.fits", img, h, WEIGHT=np.full(img.shape, 1 / 25.0),
           MASK=(np.arange(img.size).reshape(img.shape) % 97 == 0).astype(float))
    # image in an IMAGE extension, compressed, variance in a sibling file
    comp = fits.CompImageHDU(img.astype(np.float32), header=h, name="IMAGE")
    fits.HDUList([fits.PrimaryHDU(), comp]).writeto(tmp_path / "a_g.fits")
    var = fits.PrimaryHDU(np.full(img.shape, 25.0, np.float32), header=h)
    var.writeto(tmp_path / "a_g_var.fits")
    assert find_tiles(tmp_path, ["g", "z"]) == ["a"]
    with open_tile(tmp_path, "a", "z") as tz, open_tile(tmp_path, "a", "g") as tg:
        assert tz.noise == "invvar" and tg.noise == "variance"
        assert abs(tz.pixel_scale - 0.2) < 1e-9
        im, var, bad = tz.read(-5, 10, 0, 20)  # clipped at the edge
        assert im.shape == (10, 20) and np.allclose(var[~bad], 25.0)
        assert bad.sum() > 0
        gi, gv, _ = tg.read(100, 120, 100, 120)
        assert np.allclose(gi, img[100:120, 100:120], atol=0.5)  # lossy compression
        assert np.allclose(gv, 25.0)


def test_sections_cut_from_strips_are_those_read_by_section(tmp_path):
    """Tile.strips: the detection, cutout and PSF steps read stamps from strips of the
    tile; every window (inside, across an edge, off the tile, taller than a strip, rows
    going back) must give read's image, variance and mask exactly."""
    img, _, _ = _star_field()
    h = _wcs(400).to_header()
    mask = (np.arange(img.size).reshape(img.shape) % 89 == 0).astype(float)
    _write(tmp_path / "s_z.fits", img, h, WEIGHT=np.full(img.shape, 1 / 25.0), MASK=mask)
    fits.PrimaryHDU(img.astype(np.float32), header=h).writeto(tmp_path / "n_z.fits")
    rng = np.random.default_rng(1)
    windows = [(-5, 10, -3, 20), (390, 420, 380, 410), (500, 520, 0, 10), (0, 300, 5, 9),
               (250, 260, 0, 400), (-30, -10, 5, 9), (5, 9, -47, -33),
               (10, 20, 10, 20)]  # the last goes back up the tile
    for _ in range(40):
        y, x = rng.integers(-20, 420, 2)
        windows.insert(-1, (y, y + rng.integers(1, 60), x, x + rng.integers(1, 60)))
    for name in ("s", "n"):  # with and without noise and mask planes
        with open_tile(tmp_path, name, "z") as t:
            strips = t.strips(rows=64)
            for w in windows:
                a, b = t.read(*w), strips.read(*w)
                if w[1] <= 0 or w[3] <= 0:  # wholly before the first row or column
                    assert a[0].size == 0, w
                assert a[0].shape == b[0].shape and np.array_equal(a[0], b[0]), w
                assert (a[1] is None) == (b[1] is None), w
                if a[1] is not None:
                    assert np.array_equal(a[1], b[1]), w
                assert np.array_equal(a[2], b[2]), w
                b[0][...] = 0  # a copy: the strip stays as read
            assert np.array_equal(strips.read(10, 20, 10, 20)[0], t.read(10, 20, 10, 20)[0])


def test_bad_tiles(tmp_path):
    img, _, _ = _star_field(n=100, n_stars=3)
    fits.PrimaryHDU(img).writeto(tmp_path / "nowcs_z.fits")
    with pytest.raises(TileError, match=r"nowcs_z\.fits: no celestial WCS"):
        Tile(tmp_path / "nowcs_z.fits", "z")
    data = (tmp_path / "nowcs_z.fits").read_bytes()
    _write(tmp_path / "cut_z.fits", img, _wcs(100).to_header())
    full = (tmp_path / "cut_z.fits").read_bytes()
    (tmp_path / "cut_z.fits").write_bytes(full[: len(full) // 2])
    with pytest.raises(TileError, match=r"cut_z\.fits"):
        t = Tile(tmp_path / "cut_z.fits", "z")
        t.read(0, 100, 0, 100)
    with pytest.raises(TileError, match="no such tile"):
        Tile(tmp_path / "none_z.fits", "z")
    assert data  # the WCS-less file was written


def test_detection_and_star_psf(tmp_path):
    img, x, y = _star_field(n=600, n_stars=60, fwhm=4.0, seed=2)
    _write(tmp_path / "s_z.fits", img, _wcs(600).to_header())
    with open_tile(tmp_path, "s", "z") as t:
        det = detect_tile(t, block=256, margin=40)  # blocks: memory independent of tile size
        assert len(det) == 60
        d = np.hypot(det["x"][:, None] - x[None], det["y"][:, None] - y[None]).min(axis=1)
        assert np.median(d) < 0.1
        psf, info = build_psf(t, det, size=31)
        assert info["method"] == "stack" and info["n_stars"] >= 20
        assert abs(psf_fwhm(psf) - psf_fwhm(gaussian_psf(31, 4.0))) < 0.2
        assert abs(psf.sum() - 1) < 1e-9
        with pytest.raises(PSFError, match="usable PSF stars"):
            build_psf(t, det[:3], min_stars=5)
        # the fallback: the three stars' own seeing (a Moffat fitted to them), not the
        # 0.8" Gaussian the config names, which is for a tile without any star
        # 1.0" expected (5 px): the stars' 4 px tell the fit from the Gaussian
        with pytest.warns(PSFFallbackWarning, match="only 3 usable PSF stars.*Moffat"):
            fpsf, fb = build_psf(t, det[:3], min_stars=5, fallback=1.0)
        assert fb["method"] == "fallback" and fb["fallback"] == "moffat_fit"
        assert abs(psf_fwhm(fpsf) / psf_fwhm(gaussian_psf(31, 4.0)) - 1) < 0.05
        with pytest.warns(PSFFallbackWarning, match="only 0 usable PSF stars.*Gaussian"):
            gpsf, gb = build_psf(t, det[:0], min_stars=5, fallback=1.0)
        assert gb["fallback"] == "gaussian"
        assert abs(psf_fwhm(gpsf) * 0.2 - 1.0) < 0.03
        # a seeing far from the one expected is not taken: 4 px against 2" (10 px)
        with pytest.warns(PSFFallbackWarning, match="Gaussian"):
            _, far = build_psf(t, det[:3], min_stars=5, fallback=2.0)
        assert far["fallback"] == "gaussian"


def test_aperture_fluxes_in_bands_of_rows_are_those_of_each_source_alone(tmp_path):
    """The forced photometry measures a band of rows at a time; every flux must be what
    photutils gives for that source on its own section (the masked pixels left out), and
    NaN off the tile or where the section is all masked."""
    from photutils.aperture import CircularAperture, aperture_photometry

    from chitah.survey.detect import _aperture_fluxes

    img, x, y = _star_field(n=300, n_stars=30, seed=3)
    mask = np.zeros(img.shape)
    mask[200:230, 200:230] = 1  # a masked block: one star inside it, one at its edge
    x = np.concatenate([x, [215.0, 231.0, 2.0, -40.0, 150.3]])
    y = np.concatenate([y, [215.0, 214.0, 297.6, 20.0, 63.9]])  # ... at the edge, off it
    h = _wcs(300).to_header()
    _write(tmp_path / "p_z.fits", img, h, MASK=mask)
    with open_tile(tmp_path, "p", "z") as t:
        ra, dec = t.wcs.wcs_pix2world(x, y, 0)
        got = _aperture_fluxes(t, ra, dec, 1.0, rows=64)
        r = 1.0 / t.pixel_scale
        k = int(np.ceil(r)) + 2
        for i in range(len(x)):
            ix, iy = int(round(x[i])), int(round(y[i]))
            if not (-k <= ix < 300 + k and -k <= iy < 300 + k):  # no pixel of it on the tile
                assert np.isnan(got[i]), i
                continue
            im, _, bad = t.read(iy - k, iy + k + 1, ix - k, ix + k + 1)
            if bad.all():
                assert np.isnan(got[i]), i
                continue
            ap = CircularAperture((x[i] - max(ix - k, 0), y[i] - max(iy - k, 0)), r)
            want = aperture_photometry(np.where(bad, 0.0, im), ap, mask=bad)["aperture_sum"][0]
            # (the same pixels summed as a slice of a larger array: the last bits may differ)
            assert got[i] == pytest.approx(float(want), rel=1e-9, abs=1e-6), i
    assert np.isnan(got[-2]) and np.isnan(got[-5]) and np.isfinite(got[-4])


def test_a_galaxy_blended_with_a_brighter_point_source_is_detected_too(tmp_path,
                                                                      monkeypatch):
    """No deblending: a galaxy 2.4" from a point source 1.5 mag brighter is in its
    segment, whose centroid sits on the point source.  The galaxy's own peak is detected
    as an object of its own (with the segment's photometry); nothing else is."""
    import chitah.survey.detect as detect

    n, scale = 200, 0.2
    yy, xx = np.mgrid[0:n, 0:n]
    gal = np.exp(-0.5 * ((xx - 112.0) ** 2 + (yy - 100.0) ** 2) / 4.0**2)
    img = point_sources((n, n), np.array([100.0]), np.array([100.0]), np.array([4e4]),
                        gaussian_psf(31, 4.0)) + 1e4 * gal / gal.sum()
    img = img + np.random.default_rng(4).normal(0, 1.0, img.shape)
    _write(tmp_path / "b_z.fits", img, _wcs(n, scale).to_header())
    with open_tile(tmp_path, "b", "z") as t:
        det = detect_tile(t)
        monkeypatch.setattr(detect, "SUB_PEAK_SNR", np.inf)
        plain = detect_tile(t)
    assert len(plain) == 1 and abs(plain["x"][0] - 112.0) > 7  # one segment, off the galaxy
    assert len(det) == 2 and list(det["sub_peak"]) == [False, True]
    d = np.hypot(det["x"] - 112.0, det["y"] - 100.0)
    assert d.min() < 1.5 and det["flux"][np.argmin(d)] == plain["flux"][0]


def test_star_isolation_by_nearest_neighbour():
    rng = np.random.default_rng(3)
    x, y = rng.uniform(0, 2000, 300), rng.uniform(0, 2000, 300)
    d = np.hypot(x[:, None] - x[None], y[:, None] - y[None])
    d[np.diag_indices(300)] = np.inf
    np.testing.assert_allclose(_nearest_neighbour(x, y), d.min(axis=1), rtol=1e-12)
    assert np.isinf(_nearest_neighbour(x[:1], y[:1])).all()
    # two equal stars 10 px apart (1.9" at 0.186"/px) fail the 3" isolation, a lone one passes
    t = Table({"x": [100.0, 110.0, 400.0], "y": [100.0, 100.0, 400.0], "flux": [1e4] * 3,
               "flux_err": [10.0] * 3, "fwhm": [3.8] * 3, "ellipticity": [0.05] * 3,
               "peak": [100.0] * 3})
    assert list(select_stars(t, (500, 500), 0.186)) == [2]


def test_star_locus_ignores_sharp_elongated_bleed_trails():
    """Three saturated stars' bleed trails (sharper than any star, elongated) and faint
    stars with noise-sharpened peaks must not set the concentration locus of a small tile
    and leave the bright stars outside it."""
    rng = np.random.default_rng(4)
    n = 8
    stars = {"x": rng.uniform(50, 450, n), "y": rng.uniform(50, 450, n),
             "flux": rng.uniform(2e4, 1e5, n), "ellipticity": rng.uniform(0, 0.05, n)}
    stars["peak"] = 0.045 * stars["flux"] * rng.normal(1, 0.03, n)
    gal = {"x": rng.uniform(50, 450, 6), "y": rng.uniform(50, 450, 6),
           "flux": rng.uniform(2e4, 1e5, 6), "ellipticity": rng.uniform(0, 0.3, 6)}
    gal["peak"] = 0.015 * gal["flux"]
    bleed = {"x": np.array([60.0, 400.0, 250.0]), "y": np.array([400.0, 60.0, 250.0]),
             "flux": np.full(3, 9e4), "ellipticity": np.array([0.55, 0.7, 0.6])}
    bleed["peak"] = 0.06 * bleed["flux"]
    # faint stars whose noise sharpened their peaks (S/N 40: +20%)
    faint = {"x": rng.uniform(50, 450, 6), "y": rng.uniform(50, 450, 6),
             "flux": np.full(6, 2000.0), "ellipticity": np.full(6, 0.05)}
    faint["peak"] = 0.054 * faint["flux"]
    cols = {k: np.concatenate([stars[k], gal[k], bleed[k], faint[k]]) for k in stars}
    t = Table({**cols, "flux_err": np.full(23, 50.0), "fwhm": np.full(23, 3.8)})
    assert abs(concentration_locus(t) / 0.045 - 1) < 0.05
    picked = set(select_stars(t, (500, 500), 0.186, isolation=0.0).tolist())
    assert picked == set(range(n))


def _locus_table(bright, faint, seed):
    """Round sources of peak / flux ``bright`` (S/N 600-2000) and ``faint`` (S/N 60)."""
    flux = np.concatenate([np.linspace(3e4, 1e5, len(bright)), np.full(len(faint), 3000.0)])
    n = flux.size
    rng = np.random.default_rng(seed)
    return Table({"flux": flux, "peak": np.concatenate([bright, faint]) * flux,
                  "x": rng.uniform(50, 450, n), "y": rng.uniform(50, 450, n),
                  "ellipticity": np.full(n, 0.03), "flux_err": np.full(n, 50.0),
                  "fwhm": np.full(n, 3.8)})


def test_star_locus_of_a_tile_with_few_bright_stars():
    """A tile whose bright sources (S/N > 100) are two stars, a compact source 14% less
    concentrated and three galaxies, as where a masked region hides most of a tile's
    stars: the median of the five most concentrated is the compact source, whose window
    holds none of the stars, and the locus must still be the stars' (the fainter stars,
    S/N 60, then selected too)."""
    t = _locus_table([0.0406, 0.0381, 0.0326, 0.0176, 0.012, 0.0035], np.full(5, 0.0385), 5)
    assert abs(concentration_locus(t) / 0.0381 - 1) < 0.01
    picked = set(select_stars(t, (500, 500), 0.186, isolation=0.0).tolist())
    assert picked == {0, 1, 2, *range(6, 11)}


def test_one_sharp_source_does_not_take_the_star_locus():
    """A hot pixel (peak / flux 0.9) or a star cut by a mask (0.06) among 25 stars and 60
    galaxies: one source alone is an artefact, and the locus stays the stars'."""
    rng = np.random.default_rng(8)
    stars = np.full(25, 0.038) * rng.normal(1, 0.01, 25)
    for sharp in (0.9, 0.06):
        t = _locus_table(np.r_[sharp, stars, rng.uniform(0.005, 0.025, 60)], [], 8)
        assert abs(concentration_locus(t) / 0.038 - 1) < 0.02


def test_star_locus_of_a_tile_with_one_bright_star():
    """600 stars per deg^2: one round source of S/N > 100 is a star, five are galaxies a
    third as concentrated; the galaxies' window is the more populated, and a PSF from them
    would be 1.5 times too wide.  A point source is the sharpest thing on a tile: the
    locus is the star's, and the selection the stars there are (too few: the PSF step then
    says so, or falls back)."""
    t = _locus_table([0.0478, 0.0136, 0.0132, 0.0118, 0.0118, 0.0118], np.full(2, 0.047), 6)
    assert abs(concentration_locus(t) / 0.0478 - 1) < 0.02
    assert set(select_stars(t, (500, 500), 0.186, isolation=0.0).tolist()) == {0, 6, 7}


def test_edge_objects_are_padded_and_flagged(tmp_path):
    img, _, _ = _star_field(n=200, n_stars=5)
    h = _wcs(200).to_header()
    for b in "gz":
        _write(tmp_path / f"e_{b}.fits", img, h)
    with open_tile(tmp_path, "e", "g") as tg, open_tile(tmp_path, "e", "z") as tz:
        ra, dec = tz.wcs.wcs_pix2world([5.0, 100.0], [100.0, 100.0], 0)
        c = make_cutouts(tg, tz, ra, dec, 31)
    assert c["edge"].tolist() == [True, False] and c["same_grid"]
    assert np.isnan(c["red"][0][:, :10]).all() and np.isfinite(c["red"][1]).all()


def test_cutouts_without_a_size_are_8_arcsec_at_the_tiles_pixel_scale(tmp_path):
    """The default cutout side follows the survey's pixels: 8" is 43 pixels of CFHTLS's
    0.186", 47 of HSC's 0.168" and 31 of DES's 0.263" (a fixed 43 would be 11.3" on DES
    tiles, 7.2" on HSC's)."""
    assert [cutout_side(s) for s in (0.186, 0.168, 0.263)] == [43, 47, 31]
    sides = [cutout_side(s) for s in np.geomspace(0.01, 5.0, 200)]  # the scales allowed
    assert all(v % 2 == 1 and 11 <= v <= 201 for v in sides)
    img, _, _ = _star_field(n=200, n_stars=4)
    for scale, side in ((0.263, 31), (0.168, 47)):
        h = _wcs(200, scale).to_header()
        for b in "gz":
            _write(tmp_path / f"s{side}_{b}.fits", img, h)
        with open_tile(tmp_path, f"s{side}", "g") as tg, \
                open_tile(tmp_path, f"s{side}", "z") as tz:
            ra, dec = tz.wcs.wcs_pix2world([100.0], [100.0], 0)
            c = make_cutouts(tg, tz, ra, dec, None)
        assert c["red"].shape == (1, side, side) and c["blue"].shape == (1, side, side)


def test_a_resampled_blue_cutout_over_the_low_edge_is_the_same_sky(tmp_path):
    """Bands on different pixel grids: a cutout that crosses the red tile's first column
    or row has its blue light resampled from the same sky (astropy's WCS.slice counts a
    negative start from the far end: the blue cutout came from the other side of the
    tile, off the tile where the red was on it)."""
    img, _, _ = _star_field(n=200, n_stars=9)
    _write(tmp_path / "w_z.fits", img, _wcs(200, 0.186).to_header())
    wb = _wcs(186, 0.2)  # the same sky on 0.2" pixels, centred alike
    _write(tmp_path / "w_g.fits", np.ones((186, 186)), wb.to_header())
    with open_tile(tmp_path, "w", "g") as tg, open_tile(tmp_path, "w", "z") as tz:
        ra, dec = tz.wcs.wcs_pix2world([8.0, 100.0, 190.0], [100.0, 6.0, 100.0], 0)
        c = make_cutouts(tg, tz, ra, dec, 43)
    assert not c["same_grid"]
    for k in range(3):
        red, blue = np.isfinite(c["red"][k]), np.isfinite(c["blue"][k])
        assert 0 < red.mean() < 1 and (blue & red).sum() >= 0.9 * red.sum(), k
        assert (blue & ~red).sum() <= 0.1 * red.size, k


def test_the_window_wcs_is_the_image_wcs_shifted_over_any_edge():
    """A window of a distorted (SIP) WCS, starting before the first column or row or
    running past the last, non-square: every pixel on the sky where the image's WCS puts
    it."""
    from astropy.wcs import Sip

    from chitah.survey.cutouts import window_wcs

    w = _wcs(2000, 0.186)
    w.wcs.ctype = ["RA---TAN-SIP", "DEC--TAN-SIP"]
    a, b = np.zeros((3, 3)), np.zeros((3, 3))
    a[2, 0], b[0, 2], a[1, 1] = 1e-6, 2e-6, -1e-6
    w.sip = Sip(a, b, None, None, w.wcs.crpix)
    w.pixel_shape = (2000, 2000)
    px, py = np.meshgrid(np.arange(0, 43, 7.0), np.arange(0, 31, 5.0))
    for x0, y0 in ((-13, -7), (0, 0), (5, 1985), (1990, -3), (-21, 1990)):
        ww = window_wcs(w, x0, y0, 43, 31)
        assert ww.pixel_shape == (43, 31)
        got = np.array(ww.all_pix2world(px.ravel(), py.ravel(), 0))
        want = np.array(w.all_pix2world(px.ravel() + x0, py.ravel() + y0, 0))
        assert np.abs(got - want).max() * 3600 < 1e-6


def test_resample_psf_keeps_the_width_in_arcsec():
    psf = gaussian_psf(31, 4.0)  # 4 px at 0.45" = 1.8"
    out = resample_psf(psf, 0.45, 0.26)
    assert abs(psf_fwhm(out) * 0.26 - psf_fwhm(psf) * 0.45) < 0.06


@pytest.fixture
def bass_mzls(shared_data, tmp_path):
    src = shared_data / "real_imaging"
    for band, name in (("g", "bass_g_ccd4"), ("z", "mzls_z_ccd3")):
        for suffix, new in (("_image", ""), ("_invvar", "_invvar"), ("_dq", "_dq")):
            os.symlink(src / f"{name}{suffix}.fits", tmp_path / f"field_{band}{new}.fits")
    return tmp_path


def test_real_bass_and_mzls_cutouts_on_one_grid(bass_mzls):
    """BASS g (0.454"/px) resampled onto the MzLS z grid (0.26"/px): stars coincide."""
    with open_tile(bass_mzls, "field", "g") as tg, open_tile(bass_mzls, "field", "z") as tz:
        assert tg.noise == tz.noise == "invvar"
        assert abs(tg.pixel_scale - 0.454) < 0.005 and abs(tz.pixel_scale - 0.26) < 0.005
        det = detect_tile(tz, forced={"g": tg}, background=True)
        c = make_cutouts(tg, tz, det["ra"], det["dec"], 31)
    assert not c["same_grid"]
    snr = np.asarray(det["flux"] / det["flux_err"])
    stars = (snr > 40) & (np.asarray(det["ellipticity"]) < 0.2) & ~c["edge"]
    assert stars.sum() >= 2

    def centroid(img):
        img = img - np.nanmedian(img)
        yy, xx = np.indices(img.shape)
        w = np.where(np.isfinite(img), np.clip(img, 0, None), 0) * ((xx - 15)**2
                                                                   + (yy - 15)**2 < 9)
        return np.array([np.sum(w * xx), np.sum(w * yy)]) / w.sum()

    for i in np.flatnonzero(stars):
        d = centroid(c["red"][i]) - centroid(c["blue"][i])
        assert np.hypot(*d) < 0.5, (i, d)  # < 0.13": the two surveys' stars on one pixel


def test_real_psfex_models(shared_data):
    for name, scale in (("bass_g_psfex.fits", 0.454), ("mzls_z_psfex.fits", 0.26)):
        psf = psfex_stamp(shared_data / "real_imaging" / name, 100.0, 100.0)
        assert psf.shape[0] % 2 == 1 and abs(psf.sum() - 1) < 1e-9
        fwhm = psf_fwhm(psf) * scale
        assert 0.7 < fwhm < 2.5, fwhm  # arcsec: ground-based seeing


def test_sibling_files_from_one_folder_listing(tmp_path):
    """The workflow looks siblings up in one listing of the folder (planning 31,000 tiles
    without 27 file-system probes per tile, band and rule): the same files, in the same
    order, as asking the file system; a broken link is no sibling."""
    for n in ("a_g.fits", "a_g_var.fits", "a_g_mask.fits.fz", "a_g_ivar.fits.gz", "b_g.fits",
              "ab_g_var.fits"):
        (tmp_path / n).touch()
    os.symlink(tmp_path / "nowhere", tmp_path / "b_g_var.fits")
    os.symlink(tmp_path / "a_g_var.fits", tmp_path / "b_g_mask.fits")
    names = folder_names(tmp_path)
    for t in ("a", "b"):
        image = tmp_path / f"{t}_g.fits"
        assert sibling_files(image, names) == sibling_files(image)
    assert [p.name for p in sibling_files(tmp_path / "a_g.fits", names)] == [
        "a_g_var.fits", "a_g_ivar.fits.gz", "a_g_mask.fits.fz"]
    assert [p.name for p in sibling_files(tmp_path / "b_g.fits", names)] == ["b_g_mask.fits"]
    assert folder_names(tmp_path / "missing") == frozenset()
