"""The ``chitah`` console command."""

import json
import subprocess
import sys

import pytest

from chitah import __version__
from chitah.cli import main


def test_version_and_help(capsys):
    assert main([]) == 2
    assert "usage: chitah" in capsys.readouterr().err
    out = subprocess.run([sys.executable, "-m", "chitah.cli", "--version"], capture_output=True,
                         text=True, check=True)
    assert out.stdout.strip() == f"chitah {__version__}"


@pytest.mark.parametrize(("argv", "message"), [
    (["simulate", "-o", "m.h5", "--n-quads", "-1"], "argument --n-quads: must be an integer >= 0"),
    (["simulate", "-o", "m.h5", "--n-duds", "3.5"], "argument --n-duds: must be an integer >= 0"),
    (["classify", "s.h5", "-o", "c.h5", "--jobs", "0"], "argument --jobs: must be an integer >= 1"),
    (["validate", "--cosmos-pixel-scale", "1e6"],
     "argument --cosmos-pixel-scale: the pixel scale must be >= 0.01 and <= 5.0"),
])
def test_counts_and_sizes_of_the_options_are_checked_by_name(argv, message, capsys):
    with pytest.raises(SystemExit) as exc:
        main(argv)
    assert exc.value.code == 2
    assert message in capsys.readouterr().err


@pytest.mark.parametrize(("settings", "message"), [
    ('{"retry": "false"}', "Settings: retry must be true or false, got 'false'"),
    ('{"chi2_quad": "3"}', "Settings: chi2_quad must be a number, got '3'"),
    ('{"n_sources": true}', "Settings: n_sources must be an integer, got True"),
    ('{"chi2_quad": -1}', "Settings: chi2_quad must be > 0"),
    ('{"retyr": false}', "unknown key(s) ['retyr']"),
    ('{"retry": fals}', "--settings: not valid JSON"),
])
def test_settings_given_inline_are_checked_by_name(settings, message, tmp_path, capsys):
    assert main(["classify", str(tmp_path / "s.h5"), "-o", str(tmp_path / "c.h5"),
                 "--settings", settings]) == 1
    assert message in capsys.readouterr().err


def test_a_settings_file_is_checked_and_named(tmp_path, capsys):
    path = tmp_path / "settings.json"
    for text, message in (('{"retry": "false"}', "retry must be true or false"),
                          ("[1, 2]", f"--settings {path}: must be a JSON object"),
                          ("{", f"--settings {path}: not valid JSON")):
        path.write_text(text)
        assert main(["classify", str(tmp_path / "s.h5"), "-o", str(tmp_path / "c.h5"),
                     "--settings", str(path)]) == 1
        assert message in capsys.readouterr().err
    assert main(["classify", "s.h5", "-o", "c.h5", "--settings", str(tmp_path / "no.json")]) == 1
    assert f"--settings {tmp_path / 'no.json'}: cannot read" in capsys.readouterr().err


def test_simulate_config_keys_and_values_are_checked_by_name(tmp_path, capsys):
    path = tmp_path / "sim.json"
    for survey, message in (({"pixel_scal": 0.2}, "survey: unknown key(s) ['pixel_scal']"),
                            ({"pixel_scale": 1e6}, "SurveyConfig.pixel_scale must be >= 0.01"),
                            ({"size": "43"}, "SurveyConfig.size must be an integer"),
                            ({"gain": 0}, "SurveyConfig.gain must be > 0")):
        path.write_text(json.dumps({"survey": survey}))
        assert main(["simulate", "-o", str(tmp_path / "m.h5"), "--config", str(path),
                     "--quiet"]) == 1
        assert message in capsys.readouterr().err
    assert not (tmp_path / "m.h5").exists()
