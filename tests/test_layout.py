"""The layering the README states: ``chitah.io`` (file formats) imports nothing of the
method, and a classify job imports neither astropy nor ``scipy.optimize`` (start-up)."""

import subprocess
import sys


def _modules_after(code):
    code = f"{code}; import sys; print(' '.join(sys.modules))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True)
    return set(out.stdout.split())


def test_the_file_formats_import_nothing_of_the_method():
    mods = _modules_after("import chitah.io.stack, chitah.io.catalog, chitah.io.tiles, "
                          "chitah.io.files, chitah.io.lenses")
    assert not {m for m in mods if m.startswith(("chitah.method", "chitah.lensmodel"))}


def test_a_classify_job_does_not_import_astropy_or_scipy_optimize():
    mods = _modules_after("import chitah.cli, chitah.steps.classify")
    assert "astropy" not in mods and "scipy.optimize" not in mods
