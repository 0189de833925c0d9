"""The ``chitah`` console command."""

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
        with pytest.raises(ValueError, match="chunk_size must be a positive integer"):
            classify_stack(evil_stack, tmp_path / "c.h5", chunk_size=bad)
    with pytest.raises(ValueError, match="jobs must be a positive integer"):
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
