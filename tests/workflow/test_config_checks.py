"""The workflow's config checked at load, before any job: what the schema cannot see
(keys given twice, ordered pairs, bands, compare pairs, tile names), each named."""

import pytest
import yaml
from conftest import ROOT, run_snakemake

from chitah.io.tiles import TileError, check_tile_names
from chitah.steps.config import ConfigError, check_config, find_duplicate_keys


def _config(**changes):
    return {"releases": {"dr1": {"path": "rel"}}, **changes}


def test_a_release_given_twice_in_one_file_is_named_with_its_lines(tmp_path):
    path = tmp_path / "config.yaml"
    path.write_text("releases:\n  dr1:\n    path: a\n  dr2:\n    path: b\n  dr1:\n    path: c\n"
                    "detect: {nsigma: 3}\ndetect: {nsigma: 4}\n")
    assert sorted(d[:3] for d in find_duplicate_keys(path)) == [("detect", 8, 9), ("dr1", 2, 6)]
    with pytest.raises(ConfigError) as info:
        check_config(yaml.safe_load(path.read_text()), [path, str(path)])
    msg = str(info.value)
    assert f"{path}: release 'dr1' is given twice (lines 2 and 6)" in msg
    assert f"{path}: key 'detect' is given twice (lines 8 and 9)" in msg
    assert msg.count("'dr1' is given twice") == 1  # one file named twice is read once


@pytest.mark.parametrize(("changes", "message"), [
    ({"preselect": {"mag_min": 23.0, "mag_max": 22.0}},
     "preselect: mag_min (23.0) must be below mag_max (22.0)"),
    ({"preselect": {"colour_min": 2.0, "colour_max": 2.0}},
     "preselect: colour_min (2.0) must be below colour_max (2.0)"),
    ({"cutouts": {"size": 42}}, "cutouts: size must be odd"),
    ({"psf": {"size": 30}}, "psf: size must be odd"),
    ({"releases": {"dr1": {"path": "rel", "bands": {"blue": "z", "red": "z"}}}},
     "releases: dr1: bands: blue and red are both 'z'"),
    ({"compare": [["dr1", "dr1"]]}, "compare: [dr1, dr1]: a release compared with itself"),
    ({"compare": [["dr1", "dr9"]]}, "compare: [dr1, dr9]: unknown release 'dr9'"),
    ({"releases": {"demo": {"path": "d", "simulate": True}}, "demo": {"overlap": 900}},
     "demo: DemoConfig.overlap must be in [0, size/2)"),
])
def test_cross_field_problems_are_named(changes, message):
    with pytest.raises(ConfigError) as info:
        check_config(_config(**changes))
    assert message in str(info.value)


def test_the_default_config_passes():
    from pathlib import Path

    path = Path(__file__).resolve().parents[2] / "config.yaml"
    check_config(yaml.safe_load(path.read_text()), [path])


def test_tile_names_outside_the_wildcard_are_named_with_their_file():
    check_tile_names(["demo00", "a+b", "9813-4_4"], "rel")
    with pytest.raises(TileError, match=r"rel: tile name '9813-4,4' \(file rel/9813-4,4_z\.fits\) "
                                        r"has characters other than letters, digits, '_', '\+', "
                                        r"'-'.*rename its files, e.g. to '9813-4_4'"):
        check_tile_names(["ok", "9813-4,4"], "rel", file_of=lambda t: f"rel/{t}_z.fits")
    with pytest.raises(TileError, match="tile name 'my tile'"):
        check_tile_names(["my tile"], "releases: dr1: tiles")


def _release(tmp_path, names):
    rel = tmp_path / "rel"
    rel.mkdir()
    for n in names:
        for b in "gz":
            (rel / f"{n}_{b}.fits").touch()  # a dry run reads file names only


def test_dry_run_names_a_duplicate_release_and_the_pair_order(tmp_path):
    _release(tmp_path, ["a1"])
    cfg = tmp_path / "twice.yaml"
    cfg.write_text("releases:\n  dr1: {path: rel}\n  dr1: {path: rel}\n"
                   "preselect: {mag_min: 23, mag_max: 22}\ncompare: [[dr1, dr1]]\n")
    res = run_snakemake(tmp_path, {"releases": {"dr1": {"path": "rel"}}}, "-n",
                        "--configfile", str(cfg), check=False)
    out = res.stdout + res.stderr
    assert res.returncode != 0
    assert f"{cfg}: release 'dr1' is given twice (lines 2 and 3)" in out, out[-2000:]
    assert "preselect: mag_min (23) must be below mag_max (22)" in out
    assert "compare: [dr1, dr1]: a release compared with itself" in out


def test_dry_run_names_a_tile_with_a_comma(tmp_path):
    _release(tmp_path, ["a1", "9813-4,4"])
    res = run_snakemake(tmp_path, _config(), "-n", check=False)
    out = res.stdout + res.stderr
    assert res.returncode != 0 and "MissingInputException" not in out
    assert "tile name '9813-4,4' (file rel/9813-4,4_z.fits) has characters other than" in out, \
        out[-2000:]



@pytest.mark.parametrize(("block", "name"), [({"retry": "false"}, "retry"),
                                             ({"chi2_quad": "3"}, "chi2_quad"),
                                             ({"retyr": True}, "retyr")])
def test_the_schema_names_classify_values_of_the_wrong_type(block, name):
    """The Snakefile's own check (``snakemake.utils.validate`` against the schema), in
    process: a string for a bool or a number, and a typo, are named."""
    from snakemake.exceptions import WorkflowError
    from snakemake.utils import validate

    config = _config(classify=block)
    with pytest.raises(WorkflowError, match=name):
        validate(config, str(ROOT / "workflow/schemas/config.schema.yaml"))
    validate(_config(), str(ROOT / "workflow/schemas/config.schema.yaml"))  # the valid one


def test_a_removed_classify_key_is_named_with_why_before_the_schema(tmp_path):
    """An old config that still sets a removed setting is told it was removed and why
    (the schema alone would only call it unexpected, with a page of schema)."""
    res = run_snakemake(tmp_path, _config(classify={"max_fifth": 0.45}), "-n", check=False)
    out = res.stdout + res.stderr
    assert res.returncode != 0
    assert "config classify: 'max_fifth' was removed on 2026-12-18" in out, out[-2000:]
    assert "delete the key" in out and "Additional properties" not in out
