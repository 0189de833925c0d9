"""The ``chitah`` console command."""

import json
import os
import subprocess
import sys

import numpy as np
import pytest
from synth import make_system

from chitah import __version__
from chitah.cli import main
from chitah.io.stack import write_stack


def test_version_and_help(capsys):
    assert main([]) == 2
    assert "usage: chitah" in capsys.readouterr().err
    out = subprocess.run([sys.executable, "-m", "chitah.cli", "--version"], capture_output=True,
                         text=True, check=True)
    assert out.stdout.strip() == f"chitah {__version__}"


@pytest.mark.parametrize(("argv", "message"), [
    (["simulate", "-o", "m.h5", "--n-quads", "-1"], "argument --n-quads: must be an integer >= 0"),
    (["simulate", "-o", "m.h5", "--n-duds", "3.5"], "argument --n-duds: must be an integer >= 0"),
    (["classify", "s.h5", "-o", "c.h5", "--jobs", "0"],
     "argument --jobs: must be a positive integer"),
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


def test_simulate_population_preset_with_config_on_top(tmp_path):
    from chitah.io.files import read_truth

    path = tmp_path / "sim.json"
    path.write_text(json.dumps({"population": {"host_fraction": 1.0}}))
    assert main(["simulate", "-o", str(tmp_path / "m.h5"), "--population", "realistic",
                 "--config", str(path), "--n-quads", "2", "--n-doubles", "1", "--n-duds", "0",
                 "--quiet"]) == 0
    truth = read_truth(tmp_path / "m_truth.ecsv", ("id", "host_zmag"))
    pop = truth.meta["simulation"]["population"]
    assert pop["anomalies"] == "castles" and pop["shear_sigma"] == 0.07  # the preset
    assert pop["host_fraction"] == 1.0 and np.all(np.isfinite(truth["host_zmag"]))  # on top


@pytest.fixture(scope="module")
def evil_stack(tmp_path_factory):
    """A two-object stack whose first id is a path out of any folder."""
    systems = [make_system("quad", seed=0), make_system("double", seed=1)]
    objects = np.zeros(2, dtype=[("id", "U16")])
    objects["id"] = ["../../evil", "plain-1"]
    path = tmp_path_factory.mktemp("cli") / "s.h5"
    write_stack(path, objects, {"g": np.array([s.g for s in systems]),
                                "z": np.array([s.z for s in systems])},
                {"g": systems[0].psf_g, "z": systems[0].psf_z}, 0.186, "g", "z")
    return path


@pytest.mark.parametrize("argv", [
    ["classify", "{stack}", "-o", "{stack}"],
    ["classify", "{stack}", "-o", "{link}"],
    ["redecide", "{stack}", "-o", "{stack}"],
    ["show", "{stack}", "x", "-o", "{stack}"],
    ["simulate", "-o", "{stack}", "--truth", "{stack}", "--n-quads", "0", "--n-doubles", "0",
     "--n-duds", "1"],
    ["evaluate", "{stack}", "--truth", "{json}", "-o", "{dir}", "--label", "t"],
    ["validate", "--data", "{dir}", "-o", "{dir}"],
])
def test_an_output_over_an_input_is_refused(evil_stack, tmp_path, argv, capsys):
    copy = tmp_path / "in.h5"
    copy.write_bytes(evil_stack.read_bytes())
    os.link(copy, tmp_path / "link.h5")
    (tmp_path / "t.json").write_text("{}")
    before = copy.read_bytes()
    names = {"stack": copy, "link": tmp_path / "link.h5", "json": tmp_path / "t.json",
             "dir": tmp_path}
    assert main([a.format(**names) for a in argv]) == 1
    assert "is the input" in capsys.readouterr().err
    assert copy.read_bytes() == before


@pytest.mark.parametrize("target", ["fifo", "dir"])
def test_an_output_that_is_no_regular_file_is_refused(evil_stack, tmp_path, target, capsys):
    out = tmp_path / "out"
    os.mkfifo(out) if target == "fifo" else out.mkdir()  # as /dev/null is, to root
    assert main(["classify", str(evil_stack), "-o", str(out), "--quiet"]) == 1
    err = capsys.readouterr().err
    assert f"{out}: the output exists and is" in err
    assert (out.is_fifo() if target == "fifo" else out.is_dir())
    assert os.listdir(tmp_path) == ["out"]  # no temporary file left


@pytest.mark.parametrize(("option", "value"), [("--chunk-size", "-1"), ("--chunk-size", "0"),
                                               ("--jobs", "0"), ("--jobs", "two")])
def test_counts_must_be_positive_integers(evil_stack, tmp_path, option, value, capsys):
    with pytest.raises(SystemExit) as info:
        main(["classify", str(evil_stack), "-o", str(tmp_path / "c.h5"), option, value])
    assert info.value.code == 2
    assert f"argument {option}: must be a positive integer, got '{value}'" in \
        capsys.readouterr().err
    assert not (tmp_path / "c.h5").exists()


def test_classify_stack_names_a_bad_chunk_size(evil_stack, tmp_path):
    from chitah.steps.classify import classify_stack

    for bad in (0, -1, 2.5, True):
        with pytest.raises(ValueError, match=r"chunk_size must be (an integer|>= 1)"):
            classify_stack(evil_stack, tmp_path / "c.h5", chunk_size=bad)
    with pytest.raises(ValueError, match="jobs must be >= 1"):
        classify_stack(evil_stack, tmp_path / "c.h5", jobs=0)


def test_show_keeps_every_figure_in_its_folder(evil_stack, tmp_path, monkeypatch):
    cat = tmp_path / "c.h5"
    assert main(["classify", str(evil_stack), "-o", str(cat), "--quiet"]) == 0
    out = tmp_path / "a" / "b" / "figs"
    assert main(["show", str(cat), "../../evil", "plain-1", "--stack", str(evil_stack),
                 "-o", str(out)]) == 0
    assert sorted(os.listdir(out)) == ["%2E.%2F..%2Fevil.png", "plain-1.png"]
    assert sorted(p.name for p in tmp_path.rglob("*.png")) == sorted(os.listdir(out))
    monkeypatch.chdir(out)  # one id, no -o: ID.png in the working folder
    assert main(["show", str(cat), "../../evil", "--stack", str(evil_stack)]) == 0
    assert len(list(tmp_path.rglob("*.png"))) == 2


def test_redecide_help_names_every_veto_it_can_take_back(capsys):
    from chitah.evaluation.evaluate import ALLOWABLE

    with pytest.raises(SystemExit):
        main(["redecide", "--help"])
    text = " ".join(capsys.readouterr().out.split())
    assert all(status in text for status in ALLOWABLE), ALLOWABLE
