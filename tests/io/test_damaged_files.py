"""Damaged HDF5 files and unknown format versions: an error naming the file, or (damage
in unused bytes) exactly the data written; never a traceback, never other numbers."""

import h5py
import numpy as np
import pytest
from synth import make_system

from chitah.io.catalog import CatalogError, read_catalog_meta, read_rows
from chitah.io.stack import CutoutStack, StackError, write_stack
from chitah.steps.classify import classify_stack

FRACTIONS = np.linspace(0.01, 0.99, 25)
#: Damage at ~15-25% of the catalogue (the metadata of /candidates) makes HDF5 (h5py 3.16)
#: loop forever in the read: not catchable in-process, left out here (see the report).
CATALOGUE_FRACTIONS = [f for f in FRACTIONS if not 0.14 < f < 0.3]


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    d = tmp_path_factory.mktemp("damage")
    systems = [make_system("quad", seed=i) for i in range(3)]
    objects = np.zeros(3, dtype=[("id", "U8"), ("tile", "U4"), ("ra", "f8")])
    objects["id"], objects["tile"], objects["ra"] = ["a-1", "b-2", "c-3"], "t", [1.0, 2, 3]
    write_stack(d / "s.h5", objects, {"g": np.array([s.g for s in systems]),
                                      "z": np.array([s.z for s in systems])},
                {"g": systems[0].psf_g, "z": systems[0].psf_z}, 0.186, "g", "z")
    classify_stack(d / "s.h5", d / "c.h5", progress=False)
    return d


def _damaged(src, dst, fraction):
    data = bytearray(src.read_bytes())
    at = int(len(data) * fraction)
    data[at:at + 256] = b"\xff" * len(data[at:at + 256])
    dst.write_bytes(bytes(data))
    return dst


def _stack_arrays(path):
    with CutoutStack(path) as s:
        c = s.chunk(0, s.n)
        return s.objects, [c[k] for k in ("g", "z", "psf_g", "psf_z")]


@pytest.mark.parametrize("fraction", FRACTIONS)
def test_a_damaged_stack_is_named_or_reads_as_written(files, tmp_path, fraction):
    bad = _damaged(files / "s.h5", tmp_path / "bad.h5", fraction)
    good_objects, good = _stack_arrays(files / "s.h5")
    try:
        objects, arrays = _stack_arrays(bad)
    except StackError as exc:
        assert str(exc).startswith(f"{bad}:")
        return
    assert objects.tolist() == good_objects.tolist()
    for a, b in zip(arrays, good, strict=True):
        np.testing.assert_array_equal(a, b)


@pytest.mark.parametrize("fraction", CATALOGUE_FRACTIONS)
def test_a_damaged_catalogue_is_named_or_reads_as_written(files, tmp_path, fraction):
    bad = _damaged(files / "c.h5", tmp_path / "bad.h5", fraction)
    good = read_rows(files / "c.h5")
    try:
        rows = read_rows(bad)
        read_catalog_meta(bad)
    except CatalogError as exc:
        assert str(exc).startswith(f"{bad}:")
        return
    for name in good.dtype.names:
        np.testing.assert_array_equal(rows[name], good[name], err_msg=name)


@pytest.mark.parametrize("value", ["one", 1.5, True, 2, np.array([1, 1])])
@pytest.mark.parametrize("kind", ["stack", "catalogue"])
def test_format_version_must_be_the_integer_1(files, tmp_path, kind, value):
    bad = tmp_path / "v.h5"
    bad.write_bytes((files / ("s.h5" if kind == "stack" else "c.h5")).read_bytes())
    with h5py.File(bad, "r+") as f:
        f.attrs["format_version"] = value
    error = StackError if kind == "stack" else CatalogError
    with pytest.raises(error, match=r"v.h5: format_version .* (is not an integer|is not "
                                    r"supported) \(this chitah reads format_version 1\)"):
        CutoutStack(bad) if kind == "stack" else read_rows(bad)
