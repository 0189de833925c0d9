"""Settings: every field typed and checked with its name in the error; presets; round trip."""

from dataclasses import fields
from pathlib import Path

import numpy as np
import pytest
import yaml

from chitah.method.settings import CHOICES, GROUPS, RANGES, Settings, config_schema, schema_yaml

_WRONG = {"float": "4", "int": 4.5, "bool": 1, "str": 3}


@pytest.mark.parametrize("f", fields(Settings), ids=lambda f: f.name)
def test_every_field_rejects_a_value_of_the_wrong_type_by_name(f):
    with pytest.raises(ValueError, match=rf"Settings: {f.name} must be"):
        Settings(**{f.name: _WRONG[str(f.type)]})


def test_numbers_of_either_kind_are_accepted_and_non_finite_ones_are_not():
    assert Settings(chi2_quad=4).chi2_quad == 4  # a YAML integer for a float field
    assert Settings(chi2_quad=np.float32(3.5)).chi2_quad == 3.5
    assert Settings(n_sources=np.int64(5)).n_sources == 5
    for bad in (np.nan, np.inf):
        with pytest.raises(ValueError, match="chi2_double must be finite"):
            Settings(chi2_double=bad)


@pytest.mark.parametrize("change", [{"chi2_quad": 0.0}, {"sigma_image": -0.1},
                                    {"q_min": 1.0}, {"n_sources": 1},
                                    {"max_extended": -1.0}, {"quad_model": "nfw"},
                                    {"max_bad_fraction": 1.0}, {"flux_sigma": -1.0},
                                    {"double_angle": 400.0}, {"double_ratio": 0.0},
                                    {"gamma_max": 1.5}])
def test_values_out_of_range_are_rejected(change):
    with pytest.raises(ValueError, match="Settings:"):
        Settings(**change)


def test_from_dict_names_unknown_keys_and_round_trips():
    with pytest.raises(ValueError, match="chi2_quadd"):
        Settings.from_dict({"chi2_quadd": 3.0})
    with pytest.raises(ValueError, match="'other_case' was removed"):  # an old configuration
        Settings.from_dict({"other_case": False})
    for s in (Settings(), Settings.paper(), Settings(chi2_quad=3.0, retry=False)):
        assert Settings.from_dict(s.to_dict()) == s
        assert Settings.from_dict(s.to_dict()).digest() == s.digest()


def test_paper_preset_turns_the_extensions_off_and_takes_changes():
    d, p = Settings().to_dict(), Settings.paper().to_dict()
    assert {k for k in d if d[k] != p[k]} >= {"use_variance", "image_plane", "two_colour",
                                              "light_limit", "max_extended", "recentre_fwhm"}
    assert Settings.paper(chi2_quad=3.0).chi2_quad == 3.0
    assert Settings.paper().digest() != Settings().digest()
    assert Settings().with_(chi2_quad=2.0).digest() != Settings().digest()


def test_the_preset_key_picks_the_values_the_others_change():
    assert Settings.from_dict({"preset": "paper", "chi2_quad": 3.0}) == \
        Settings.paper(chi2_quad=3.0)
    assert Settings.from_dict({"preset": "default"}) == Settings()
    # a field the paper preset sets can be changed from it too
    assert Settings.from_dict({"preset": "paper", "use_variance": True}) == \
        Settings.paper(use_variance=True)
    assert Settings.paper(use_variance=True).use_variance
    with pytest.raises(ValueError, match="preset must be one of"):
        Settings.from_dict({"preset": "papr"})


def test_every_field_has_one_stage_and_every_number_and_name_a_range():
    grouped = [n for names in GROUPS.values() for n in names]
    assert sorted(grouped) == sorted(f.name for f in fields(Settings))  # each once
    for f in fields(Settings):
        if str(f.type) in ("float", "int"):
            assert f.name in RANGES, f.name
        if str(f.type) == "str":
            assert f.name in CHOICES, f.name


def _edges():
    """(field, value, accepted) at and just beyond every finite bound of RANGES."""
    out = []
    for name, (lo, hi, lo_in, hi_in) in RANGES.items():
        if name.startswith("kernel_"):
            continue  # tied to each other; below
        integer = name == "n_sources"
        step = 1 if integer else 1e-6
        out += [(name, lo, lo_in), (name, lo - step, False)]
        if hi is not None:
            out += [(name, hi, hi_in), (name, hi + step, False)]
    return out


@pytest.mark.parametrize(("name", "value", "accepted"), _edges(),
                         ids=lambda v: str(v))
def test_settings_and_the_workflow_schema_agree_at_every_bound(name, value, accepted):
    jsonschema = pytest.importorskip("jsonschema")
    valid = jsonschema.Draft202012Validator(config_schema()).is_valid({name: value})
    assert valid == accepted
    if accepted:
        assert getattr(Settings(**{name: value}), name) == value
    else:
        with pytest.raises(ValueError, match=rf"Settings: {name} must be"):
            Settings(**{name: value})


def test_the_schema_rejects_unknown_keys_and_names_and_accepts_both_presets():
    jsonschema = pytest.importorskip("jsonschema")
    v = jsonschema.Draft202012Validator(config_schema())
    assert v.is_valid(Settings().to_dict()) and v.is_valid(Settings.paper().to_dict())
    assert v.is_valid({"preset": "paper"})
    for bad in ({"chi2_quadd": 3.0}, {"quad_model": "nfw"}, {"retry": "yes"},
                {"preset": "papr"}):
        assert not v.is_valid(bad), bad
    with pytest.raises(ValueError, match="kernel_gauss_level must be below"):
        Settings(kernel_gauss_level=0.2, kernel_ratio_level=0.1)


def test_the_workflow_schema_file_is_the_generated_one():
    path = Path(__file__).resolve().parents[2] / "workflow/schemas/classify.schema.yaml"
    fix = "regenerate it: python -m chitah.method.settings > workflow/schemas/classify.schema.yaml"
    assert yaml.safe_load(path.read_text()) == config_schema(), fix
    assert path.read_text() == schema_yaml(), fix  # the text too: every description quoted
