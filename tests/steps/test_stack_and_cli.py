"""Cutout stacks (Contract 1), catalogues (Contract 2) and ``chitah classify``."""

import h5py
import numpy as np
import pytest
from astropy.table import Table
from synth import make_system

from chitah.cli import main
from chitah.io.catalog import read_catalog
from chitah.io.stack import CutoutStack, StackError, write_stack


@pytest.fixture(scope="module")
def stack(tmp_path_factory):
    systems = [make_system("quad", seed=0), make_system("double", seed=1),
               make_system("none", positions=([12.0, 30.0], [14.0, 29.0]), seed=2),
               make_system("quad", theta_e=1.6, seed=3), make_system("double", seed=4)]
    g = np.array([s.g for s in systems])
    z = np.array([s.z for s in systems])
    g[2, :, :] = np.nan  # one unusable object
    objects = np.zeros(5, dtype=[("id", "U12"), ("ra", "f8"), ("dec", "f8"), ("tile", "U8")])
    objects["id"] = [f"obj-{i}" for i in range(5)]
    objects["ra"], objects["dec"], objects["tile"] = np.arange(5.0), -np.arange(5.0), "t0"
    path = tmp_path_factory.mktemp("stack") / "stack.h5"
    write_stack(path, objects, {"g": g, "z": z}, {"g": systems[0].psf_g, "z": systems[0].psf_z},
                0.186, "g", "z", variances={"g": np.array([s.var_g for s in systems]),
                                            "z": np.array([s.var_z for s in systems])})
    return path


def test_classify_command_writes_contract_2(stack, tmp_path, capsys):
    out = tmp_path / "cat.h5"
    assert main(["classify", str(stack), "-o", str(out), "--chi2-quad", "4",
                 "--chi2-double", "1"]) == 0
    err = capsys.readouterr().err
    assert "classify: 5/5 objects" in err and "quad" in err
    t = Table.read(out, path="candidates")  # the contract's reader
    assert len(t) == 5
    for col in ("id", "kind", "case", "chi2", "is_lens", "theta_e", "status"):
        assert col in t.colnames
    c = read_catalog(out)
    assert c["id"].tolist() == [f"obj-{i}" for i in range(5)]
    assert c["status"].tolist() == ["ok", "ok", "nan_pixels", "ok", "ok"]
    assert c["kind"].tolist()[:2] == ["quad", "double"] and c["is_lens"][[0, 1, 3]].all()
    assert c["tile"].tolist() == ["t0"] * 5 and np.allclose(c["ra"], np.arange(5.0))
    assert c.meta["chi2_quad"] == 4.0 and c.meta["chi2_double"] == 1.0
    assert len(c.meta["settings_hash"]) == 16 and c.meta["settings"]["chi2_kind"] == "paper"
    assert not (tmp_path / "cat.h5.tmp").exists()


def test_jobs_give_identical_results(stack, tmp_path):
    a, b = tmp_path / "a.h5", tmp_path / "b.h5"
    assert main(["classify", str(stack), "-o", str(a), "--quiet"]) == 0
    assert main(["classify", str(stack), "-o", str(b), "--quiet", "--jobs", "2",
                 "--chunk-size", "2"]) == 0
    ta, tb = read_catalog(a), read_catalog(b)
    for col in ta.colnames:
        if col != "time_ms":
            x, y = np.asarray(ta[col]), np.asarray(tb[col])
            same = np.array_equal(x, y, equal_nan=True) if x.dtype.kind == "f" else \
                np.array_equal(x, y)
            assert same, col


def _lobed_psf():
    """A Gaussian core with a negative ring that still sums to 1 (a sharpened stamp)."""
    from chitah.method.psf import gaussian_psf

    core, wide = gaussian_psf(21, 3.0), gaussian_psf(21, 6.0)
    psf = 1.6 * core - 0.6 * wide
    return psf / psf.sum()


def _copy_with(src, dst, edit):
    with h5py.File(src) as f, h5py.File(dst, "w") as g:
        for k, v in f.attrs.items():
            g.attrs[k] = v
        def copy(name, obj):
            if isinstance(obj, h5py.Dataset):
                g.create_dataset(name, data=obj[()])

        f.visititems(copy)
        edit(g)


@pytest.mark.parametrize(
    ("edit", "match"),
    [
        (lambda g: g.__delitem__("images/z"), "band 'z' is missing"),
        (lambda g: g.__delitem__("psf/g"), "PSF of band 'g'"),
        (lambda g: (g.__delitem__("psf/z"), g.create_dataset("psf/z", data=np.ones((4, 4)) / 16)),
         "odd sides"),
        (lambda g: (g.__delitem__("psf/z"), g.create_dataset("psf/z", data=np.ones((5, 5)))),
         "sum to 1"),
        (lambda g: (g.__delitem__("objects"), g.create_dataset(
            "objects", data=np.zeros(5, dtype=[("name", "S5")]))), "no 'id' column"),
        (lambda g: (g.__delitem__("images/z"), g.create_dataset("images/z",
                                                                data=np.zeros((5, 43, 41)))),
         "both bands"),
        (lambda g: g.attrs.__setitem__("chitah_format", "other"), "not a cutout stack"),
        (lambda g: g.attrs.__setitem__("pixel_scale", 1e6),
         "root attribute pixel_scale must be >= 0.01 and <= 5.0"),
        (lambda g: (g.__delitem__("psf/z"), g.create_dataset("psf/z", data=_lobed_psf())),
         "PSF stamp has negative lobes"),
    ],
)
def test_bad_stacks_name_file_and_part(stack, tmp_path, edit, match, capsys):
    bad = tmp_path / "bad.h5"
    _copy_with(stack, bad, edit)
    with pytest.raises(StackError, match=match) as info:
        CutoutStack(bad)
    assert str(bad) in str(info.value)
    assert main(["classify", str(bad), "-o", str(tmp_path / "x.h5"), "--quiet"]) == 1
    assert match.split("|")[0].split("'")[0] in capsys.readouterr().err
    assert not (tmp_path / "x.h5").exists()


def test_unreadable_and_truncated_files(tmp_path, stack):
    junk = tmp_path / "junk.h5"
    junk.write_bytes(b"not hdf5 at all")
    with pytest.raises(StackError, match="cannot open"):
        CutoutStack(junk)
    cut = tmp_path / "cut.h5"
    cut.write_bytes(stack.read_bytes()[:2000])
    with pytest.raises(StackError, match=str(cut)):
        CutoutStack(cut)


def test_release_gallery_draws_every_candidate_once_in_parallel(stack, tmp_path):
    from PIL import Image

    from chitah.steps.classify import classify_stack
    from chitah.steps.release import aggregate_release, gallery

    cat = tmp_path / "t0.h5"
    classify_stack(stack, cat)
    release = tmp_path / "candidates.h5"
    n_cand = aggregate_release([cat], [stack], release, release="r", config={})
    assert n_cand >= 2  # the bright synthetic lenses
    drawn = {}
    for jobs in (1, 2):
        out = tmp_path / f"fig{jobs}"
        sheets = {"quad": tmp_path / f"q{jobs}.png", "double": tmp_path / f"d{jobs}.png"}
        assert gallery(release, out, sheets, tmp_path / f"chi{jobs}.png", jobs=jobs) == n_cand
        drawn[jobs] = {p.name: np.asarray(Image.open(p)) for p in sorted(out.glob("*.png"))}
    ids = set(read_catalog(release)[read_catalog(release)["is_lens"]]["id"])
    assert set(drawn[1]) == {f"{i}.png" for i in ids}
    for name, img in drawn[1].items():  # the same pixels whichever the number of processes
        assert np.array_equal(img, drawn[2][name]), name


class _Reporter:
    """A progress reporter that records what it is told."""

    def __init__(self, total):
        self.total, self.done, self.closed = total, 0, False

    def update(self, n=1):
        self.done += n

    def close(self):
        self.closed = True


def test_classify_and_gallery_report_progress_to_the_reporter_they_are_given(stack, tmp_path):
    """The workflow's scripts hand their own reporter (the log and the console)."""
    from chitah.steps.classify import classify_stack
    from chitah.steps.release import aggregate_release, gallery

    made = []

    def make(total):
        made.append(_Reporter(total))
        return made[-1]

    cat = tmp_path / "t0.h5"
    classify_stack(stack, cat, chunk_size=2, progress=make)
    assert [(r.total, r.done, r.closed) for r in made] == [(5, 5, True)]
    release = tmp_path / "candidates.h5"
    n_cand = aggregate_release([cat], [stack], release, release="r", config={})
    made.clear()
    gallery(release, tmp_path / "fig", {"quad": tmp_path / "q.png", "double": tmp_path / "d.png"},
            tmp_path / "chi.png", progress=make)
    assert [(r.total, r.done, r.closed) for r in made] == [(n_cand, n_cand, True)]


def test_show_draws_several_objects_and_names_an_unknown_id(stack, tmp_path, capsys):
    from PIL import Image

    from chitah.evaluation.figures import CANDIDATE_FIGSIZE

    size = tuple(round(v * 100) for v in CANDIDATE_FIGSIZE)  # at the default 100 dpi
    cat = tmp_path / "cat.h5"
    assert main(["classify", str(stack), "-o", str(cat), "--quiet"]) == 0
    out = tmp_path / "figs"
    assert main(["show", str(cat), "obj-0", "obj-1", "--stack", str(stack), "-o",
                 str(out)]) == 0
    for name in ("obj-0.png", "obj-1.png"):
        with Image.open(out / name) as im:
            assert im.format == "PNG" and im.size == size
    one = tmp_path / "one.png"
    assert main(["show", str(cat), "nope", "obj-3", "--stack", str(stack), "-o",
                 str(tmp_path / "more")]) == 1
    assert "no object with id 'nope'" in capsys.readouterr().err
    assert (tmp_path / "more" / "obj-3.png").exists()
    assert main(["show", str(cat), "obj-3", "--stack", str(stack), "-o", str(one)]) == 0
    with Image.open(one) as im:
        assert im.size == size


def test_show_of_an_object_without_stored_cutouts_names_the_stack_to_give(stack, tmp_path,
                                                                         capsys):
    """A release catalogue keeps the candidates' cutouts only, a tile's classify catalogue
    none: ``chitah show`` names ``--stack`` and the tile's stack where the workflow writes it
    (``results/<release>/cutouts/<tile>.h5``), and says when that file is not there."""
    import shutil

    from chitah.steps.release import aggregate_release

    rel = tmp_path / "results" / "r"
    (rel / "classify").mkdir(parents=True)
    (rel / "cutouts").mkdir()
    cat = rel / "classify" / "t0.h5"
    assert main(["classify", str(stack), "-o", str(cat), "--quiet"]) == 0
    shutil.copy(stack, rel / "cutouts" / "t0.h5")
    release = rel / "candidates.h5"
    aggregate_release([cat], [rel / "cutouts" / "t0.h5"], release, release="r", config={})
    rows = read_catalog(release)
    other = str(rows["id"][~rows["is_lens"]][0])
    png = tmp_path / "x.png"
    assert main(["show", str(release), other, "-o", str(png)]) == 1
    err = capsys.readouterr().err
    assert f"object {other!r} is not a candidate" in err
    assert f"--stack {rel / 'cutouts' / 't0.h5'}" in err and "no such file" not in err
    assert main(["show", str(cat), other, "-o", str(png)]) == 1  # a classify catalogue
    err = capsys.readouterr().err
    assert "holds no cutouts" in err and f"--stack {rel / 'cutouts' / 't0.h5'}" in err
    (rel / "cutouts" / "t0.h5").unlink()
    assert main(["show", str(release), other, "-o", str(png)]) == 1
    assert "no such file here" in capsys.readouterr().err
    assert main(["show", str(release), other, "--stack", str(stack), "-o", str(png)]) == 0


def test_redecide_changes_only_the_decision_and_names_what_it_did(stack, tmp_path, capsys):
    cat = tmp_path / "cat.h5"
    assert main(["classify", str(stack), "-o", str(cat)]) == 0
    c = read_catalog(cat)
    lenses = c["is_lens"].copy()
    same = tmp_path / "same.h5"
    assert main(["redecide", str(cat), "-o", str(same)]) == 0  # its own thresholds
    s = read_catalog(same)
    assert s["is_lens"].tolist() == lenses.tolist() and s["kind"].tolist() == c["kind"].tolist()
    strict = tmp_path / "strict.h5"
    assert main(["redecide", str(cat), "-o", str(strict), "--chi2-quad", "1e-9",
                 "--chi2-double", "1e-9"]) == 0
    assert "rows changed" in capsys.readouterr().err
    t = read_catalog(strict)
    assert not t["is_lens"].any() and t.meta["chi2_quad"] == 1e-9
    assert t.meta["redecided"]["from"] == "cat.h5"
    for col in ("chi2", "theta_e", "img_x", "status", "ra"):  # the numbers stay
        np.testing.assert_array_equal(np.asarray(t[col]), np.asarray(c[col]))
    assert main(["redecide", str(cat), "-o", str(strict), "--allow", "magic"]) == 1
    assert "cannot switch off ['magic']" in capsys.readouterr().err
    assert main(["redecide", str(cat), "-o", str(cat)]) == 1  # never over its input
    from chitah.steps.redecide import redecide_catalogue

    whole = redecide_catalogue(cat, tmp_path / "a.h5", chi2_quad=0.5, chi2_double=0.01)
    chunked = redecide_catalogue(cat, tmp_path / "b.h5", chi2_quad=0.5, chi2_double=0.01,
                                 chunk=2)  # rows read and written two at a time
    assert whole == chunked
    a, b = read_catalog(tmp_path / "a.h5"), read_catalog(tmp_path / "b.h5")
    assert a["is_lens"].tolist() == b["is_lens"].tolist() and a["kind"].tolist() == \
        b["kind"].tolist()


def test_variance_of_one_band_only_warns_naming_the_file_and_uses_none(stack, tmp_path):
    one = tmp_path / "one.h5"
    _copy_with(stack, one, lambda g: g.__delitem__("variance/z"))
    with pytest.warns(UserWarning, match=r"one\.h5: /variance/g is given but /variance/z is "
                                         r"not: no variance is used for either band"):
        s = CutoutStack(one)
    with s:
        c = s.chunk(0, 2)
        assert not s.has_variance and c["var_g"] is None and c["var_z"] is None


def test_the_classifier_names_the_missing_variance():
    from chitah.method.classify import classify_batch

    sys_ = make_system("quad", seed=0)
    with pytest.raises(ValueError, match="var_g is given but var_z is not"):
        classify_batch(sys_.g, sys_.z, sys_.psf_g, sys_.psf_z, 0.186, var_g=sys_.var_g)
    with pytest.raises(ValueError, match=r"pixel_scale must be >= 0\.01 and <= 5\.0"):
        classify_batch(sys_.g, sys_.z, sys_.psf_g, sys_.psf_z, 1e6)


def test_an_object_outside_the_colour_cut_is_tried_with_a_bluer_quasar_only():
    """Passed as two-coloured only (its galaxy's colour outside the cut, hidden by a bright
    blue quasar's images), an object is tried as Cases 1/2; one-coloured objects not at
    all; a stack without the column (older stacks) as before."""
    from chitah.steps.classify import _hypotheses

    objects = np.zeros(3, dtype=[("two_colour", "?"), ("colour_in_range", "?")])
    objects["two_colour"] = [True, True, False]
    objects["colour_in_range"] = [True, False, True]
    assert _hypotheses(objects).tolist() == [[True, True], [True, False], [False, False]]
    older = np.zeros(2, dtype=[("two_colour", "?")])
    older["two_colour"] = [True, False]
    assert _hypotheses(older).tolist() == [[True, True], [False, False]]
