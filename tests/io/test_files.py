"""Atomic outputs, outputs checked against inputs, file names of ids (chitah.io.files)."""

import errno
import os
import subprocess
import sys
import textwrap

import numpy as np
import pytest
from astropy.table import Table

from chitah.io.files import (
    AtomicOutput,
    check_not_input,
    safe_filename,
    write_image,
    write_json,
    write_table,
)


def _write_all(path):
    """Every atomic writer of chitah.io.files, to ``path`` (its suffix picks the writer)."""
    if path.suffix == ".ecsv":
        write_table(Table({"a": [1, 2]}), path)
    elif path.suffix == ".json":
        write_json({"a": 1}, path)
    else:
        write_image(path, np.zeros((3, 3)))


@pytest.mark.parametrize("name", ["t.ecsv", "t.json", "t.fits"])
def test_writers_leave_only_the_target_with_the_usual_mode(tmp_path, name):
    _write_all(tmp_path / name)
    assert os.listdir(tmp_path) == [name]
    mask = os.umask(0)
    os.umask(mask)
    assert (tmp_path / name).stat().st_mode & 0o777 == 0o666 & ~mask


@pytest.mark.parametrize("name", ["t.ecsv", "t.json", "t.fits"])
def test_a_target_that_is_no_regular_file_is_refused(tmp_path, name):
    target = tmp_path / name
    os.mkfifo(target)  # a device node such as /dev/null behaves the same
    with pytest.raises(ValueError, match=f"{name}: the output exists and is not a regular"):
        _write_all(target)
    assert not target.is_file() and os.listdir(tmp_path) == [name]
    target.unlink()
    target.mkdir()
    with pytest.raises(ValueError, match="is a directory"):
        _write_all(target)


def test_the_temporary_file_is_beside_the_target(tmp_path):
    out = AtomicOutput(tmp_path / "sub" / "x.h5")
    assert out.tmp.parent == tmp_path / "sub" and out.tmp.name.endswith(".tmp")
    out.abort()
    assert not list((tmp_path / "sub").iterdir())


def test_a_killed_writers_temporary_is_removed_by_the_next_write(tmp_path):
    """SIGKILL leaves a writer's temporary behind; writing the target again removes it
    (and only the temporaries of that target)."""
    killed = AtomicOutput(tmp_path / "x.h5").tmp  # never committed nor aborted
    other = AtomicOutput(tmp_path / "y.h5").tmp
    with AtomicOutput(tmp_path / "x.h5") as out:
        out.tmp.write_text("new")
    assert not killed.exists() and other.exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(["x.h5", other.name])


def test_disk_full_names_the_output_and_leaves_nothing(tmp_path, monkeypatch):
    def full(*args, **kwargs):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(Table, "write", full)
    with pytest.raises(OSError, match=r"t\.ecsv: cannot write the output \(No space left") \
            as info:
        write_table(Table({"a": [1]}), tmp_path / "t.ecsv")
    assert info.value.errno == errno.ENOSPC
    assert not list(tmp_path.iterdir())


def test_a_file_size_limit_names_the_output_and_leaves_nothing(tmp_path):
    """``ulimit -f`` in a child process: the stack and catalogue writers (HDF5) fail."""
    code = textwrap.dedent(f"""
        import resource, signal, sys
        import numpy as np
        from chitah.io.stack import write_stack
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)  # EFBIG instead of a kill
        resource.setrlimit(resource.RLIMIT_FSIZE, (200_000, 200_000))
        rng = np.random.default_rng(1)
        objects = np.zeros(50, dtype=[("id", "U8")])
        objects["id"] = [f"o{{i}}" for i in range(50)]
        images = {{b: rng.normal(size=(50, 41, 41)) for b in "gz"}}
        psf = np.zeros((5, 5)); psf[2, 2] = 1
        try:
            write_stack({str(tmp_path / "s.h5")!r}, objects, images, {{"g": psf, "z": psf}},
                        0.2, "g", "z")
        except OSError as exc:
            print(exc)
            sys.exit(3)
    """)
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                       timeout=120, env={**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)})
    assert r.returncode == 3, r.stderr
    assert "s.h5: cannot write the output" in r.stdout
    assert not list(tmp_path.iterdir())


def test_an_output_that_is_an_input_is_refused(tmp_path):
    a = tmp_path / "a.h5"
    a.write_bytes(b"x")
    os.link(a, tmp_path / "hard.h5")
    for same in (a, tmp_path / "." / "a.h5", tmp_path / "hard.h5"):
        with pytest.raises(ValueError, match=r"-o/--output .* is the input .*a\.h5"):
            check_not_input(same, [None, tmp_path / "missing", a])
    check_not_input(tmp_path / "b.h5", [a])


@pytest.mark.parametrize("ids", [["../../evil", "%2E.%2F..%2Fevil"], ["a/b", "a%2Fb", "a_b"],
                                 ["λ-1", "μ-1"], ["", "%"], [".", ".."],
                                 ["x" * 300, "x" * 299 + "y"]])
def test_ids_map_to_distinct_plain_file_names(ids):
    names = [safe_filename(i) for i in ids]
    assert len(set(names)) == len(names)
    for n in names:
        assert n and "/" not in n and "\0" not in n and not n.startswith(".")
        assert len(n.encode()) <= 200
