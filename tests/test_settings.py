"""Settings: every field typed and checked with its name in the error; presets; round trip."""

from dataclasses import fields

import numpy as np
import pytest

from chitah.settings import Settings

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
                                    {"gamma_max": 1.5}, {"other_case_above": 2.0}])
def test_values_out_of_range_are_rejected(change):
    with pytest.raises(ValueError, match="Settings:"):
        Settings(**change)


def test_from_dict_names_unknown_keys_and_round_trips():
    with pytest.raises(ValueError, match="chi2_quadd"):
        Settings.from_dict({"chi2_quadd": 3.0})
    for s in (Settings(), Settings.paper(), Settings(chi2_quad=3.0, retry=False)):
        assert Settings.from_dict(s.to_dict()) == s
        assert Settings.from_dict(s.to_dict()).digest() == s.digest()


def test_paper_preset_turns_the_extensions_off_and_takes_changes():
    d, p = Settings().to_dict(), Settings.paper().to_dict()
    assert {k for k in d if d[k] != p[k]} >= {"use_variance", "image_plane", "two_colour",
                                              "light_limit", "max_fifth", "other_case"}
    assert Settings.paper(chi2_quad=3.0).chi2_quad == 3.0
    assert Settings.paper().digest() != Settings().digest()
    assert Settings().with_(chi2_quad=2.0).digest() != Settings().digest()
