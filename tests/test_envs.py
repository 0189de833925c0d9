"""The environments the workflow can run in, read as specifications: ``envs/*.yaml`` for
``snakemake --sdm conda`` (exact versions, no paths, what pyproject.toml requires) and the
workflow scripts, which run the chitah of their own repository without an install.

Creating a conda environment cannot be tested here (no conda channel is reachable from
this project's machines): these tests check the file, not conda's solve."""

import ast
import importlib.metadata
import os
import re
import shutil
import subprocess
import sys
import sysconfig
import tomllib
from pathlib import Path

import pytest
import yaml
from packaging.requirements import Requirement
from packaging.specifiers import SpecifierSet
from packaging.utils import canonicalize_name

ROOT = Path(__file__).resolve().parents[1]
ENVS = sorted((ROOT / "envs").glob("*.yaml"))
PYPROJECT = tomllib.loads((ROOT / "pyproject.toml").read_text())
SCRIPTS = sorted((ROOT / "workflow" / "scripts").glob("*.py"))


def _entries(path):
    """(conda entries, pip entries) of an environment file."""
    deps = yaml.safe_load(path.read_text())["dependencies"]
    conda = [d for d in deps if isinstance(d, str)]
    pip = [x for d in deps if isinstance(d, dict) for x in d.get("pip", [])]
    return conda, pip


def _pins(path):
    """{canonical name: version} of every pinned entry (conda ``name=v``, pip ``name==v``)."""
    conda, pip = _entries(path)
    out = {}
    for e in conda:
        name, _, version = e.partition("=")
        out[canonicalize_name(name)] = version.lstrip("=")
    for e in pip:
        r = Requirement(e)
        out[canonicalize_name(r.name)] = str(r.specifier).removeprefix("==")
    return out


def test_there_is_an_environment_and_every_conda_directive_names_one():
    assert ENVS
    for smk in (ROOT / "workflow" / "rules").glob("*.smk"):
        for rel in re.findall(r'conda:\s*\n\s*"([^"]+)"', smk.read_text()):
            assert (smk.parent / rel).resolve() in {p.resolve() for p in ENVS}, (smk, rel)


@pytest.mark.parametrize("path", ENVS, ids=[p.name for p in ENVS])
def test_every_entry_is_an_exact_version_and_none_is_a_path(path):
    conda, pip = _entries(path)
    assert "conda-forge" in yaml.safe_load(path.read_text())["channels"]
    for e in conda:  # conda: name=version (one = or two), nothing looser
        assert re.fullmatch(r"[A-Za-z0-9_.-]+==?[0-9][A-Za-z0-9_.]*", e), \
            f"{path.name}: {e!r} is not pinned to one version"
    for e in pip:  # pip: a package name and ==version, no -e, path, URL or option
        assert not e.startswith(("-", ".", "/", "~")) and "://" not in e and "/" not in e, \
            f"{path.name}: {e!r} is a path, URL or option (conda resolves paths inside " \
            f".snakemake/conda/)"
        spec = Requirement(e).specifier
        assert len(spec) == 1 and next(iter(spec)).operator == "==", \
            f"{path.name}: {e!r} is not pinned to one version"


@pytest.mark.parametrize("path", ENVS, ids=[p.name for p in ENVS])
def test_the_pins_give_what_pyproject_requires(path):
    pins = _pins(path)
    assert SpecifierSet(PYPROJECT["project"]["requires-python"]).contains(pins["python"])
    for dep in PYPROJECT["project"]["dependencies"]:
        r = Requirement(dep)
        name = canonicalize_name(r.name)
        assert name in pins, f"{path.name}: no {r.name} (pyproject.toml: {dep})"
        assert r.specifier.contains(pins[name]), \
            f"{path.name}: {r.name}=={pins[name]} does not satisfy pyproject.toml's {dep}"
    assert "chitah" not in pins  # the scripts import the repository's (below)


@pytest.mark.parametrize("path", ENVS, ids=[p.name for p in ENVS])
def test_the_pins_are_closed_under_their_requirements(path):
    """Every pinned package installed here at its pinned version: its own requirements
    (for this platform and Python, no extras) are pinned too, at versions they allow (the
    environment is the whole set, not a start for a solver to fill in)."""
    pins = _pins(path)
    checked = 0
    for name, version in pins.items():
        try:
            dist = importlib.metadata.distribution(name)
        except importlib.metadata.PackageNotFoundError:
            continue
        if dist.version != version:
            continue  # another version here: its metadata says nothing of the pinned one
        checked += 1
        for req in dist.requires or []:
            r = Requirement(req)
            if r.marker is not None and not r.marker.evaluate({"extra": ""}):
                continue
            dep = canonicalize_name(r.name)
            assert dep in pins, f"{path.name}: {name}=={version} needs {req}, not pinned"
            assert r.specifier.contains(pins[dep], prereleases=True), \
                f"{path.name}: {name}=={version} needs {req}, pinned {dep}=={pins[dep]}"
    if not checked:
        pytest.skip("no pinned package is installed here at its pinned version")


def test_every_workflow_script_puts_its_repository_first():
    """Before its first chitah import, each script inserts its repository's root (two
    folders up from ``workflow/scripts``) at the front of ``sys.path``."""
    for script in SCRIPTS:
        body = ast.parse(script.read_text()).body
        first_import = next(i for i, n in enumerate(body) if isinstance(n, ast.ImportFrom)
                            and (n.module or "").split(".")[0] == "chitah")
        before = ast.unparse(body[:first_import])
        assert "sys.path.insert(0, str(Path(snakemake.scriptdir).resolve().parents[1]))" \
            in before, f"{script.name}: no repository path before its chitah import"


def test_a_workflow_script_runs_its_repositorys_chitah_where_none_is_installed(tmp_path):
    """A copy of the repository and an interpreter that cannot import chitah (site-packages
    on its path, their .pth files, hence any editable install, not read): a job's script
    imports the copy's chitah, as in the conda environment."""
    repo = tmp_path / "clone"
    shutil.copytree(ROOT / "chitah", repo / "chitah",
                    ignore=shutil.ignore_patterns("__pycache__"))
    shutil.copytree(ROOT / "workflow" / "scripts", repo / "workflow" / "scripts")
    site = [sysconfig.get_paths()[k] for k in ("purelib", "platlib")]
    harness = f"""
import sys, types
sys.path = [p for p in sys.path if p] + {site!r}
try:
    import chitah
except ImportError:
    pass
else:
    raise SystemExit("chitah is importable without the script: " + chitah.__file__)
script = {str(repo / "workflow" / "scripts" / "demo_release.py")!r}
snakemake = types.SimpleNamespace(
    log=[{str(tmp_path / "demo.log")!r}], scriptdir={str(repo / "workflow" / "scripts")!r},
    threads=1,
    params=types.SimpleNamespace(out_dir={str(tmp_path / "release")!r}, options=dict(
        n_tiles=1, size=200, n_quads=1, n_doubles=0, n_duds=0, overlap=0)))
exec(compile(open(script).read(), script, "exec"), {{"snakemake": snakemake,
                                                    "__file__": script}})
print(sys.modules["chitah"].__file__)
"""
    res = subprocess.run([sys.executable, "-S", "-c", harness], capture_output=True,
                         text=True, cwd=tmp_path, env={**os.environ, "PYTHONPATH": ""})
    assert res.returncode == 0, res.stdout + res.stderr
    assert Path(res.stdout.strip()).resolve() == (repo / "chitah" / "__init__.py").resolve()
    assert (tmp_path / "release" / "demo00_z.fits").is_file()


def test_the_library_imports_without_snakemake():
    """Snakemake is the ``workflow`` extra: no module of chitah imports it."""
    code = ("import importlib, pkgutil, sys, chitah\n"
            "for m in pkgutil.walk_packages(chitah.__path__, 'chitah.'):\n"
            "    if not m.name.endswith('__main__'):\n"
            "        importlib.import_module(m.name)\n"
            "print(sorted(n for n in sys.modules if n.split('.')[0] == 'snakemake'))")
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True)
    assert res.stdout.strip() == "[]"
    deps = [canonicalize_name(Requirement(d).name) for d in PYPROJECT["project"]["dependencies"]]
    assert "snakemake" not in deps
    extras = PYPROJECT["project"]["optional-dependencies"]
    assert any(Requirement(d).name == "snakemake" for d in extras["workflow"])


def test_the_readme_installs_the_extras_its_commands_need():
    """The README's first code block: the workflow's command installs ``[workflow]``, the
    tests' ``[test]`` (which includes the workflow: tests/workflow/ runs Snakemake)."""
    block = (ROOT / "README.md").read_text().split("```")[1]
    run = next(ln for ln in block.splitlines() if "snakemake" in ln)
    test = next(ln for ln in block.splitlines() if "pytest" in ln)
    assert "'.[workflow]'" in run and "'.[test]'" in test
    extras = PYPROJECT["project"]["optional-dependencies"]
    assert "chitah[slurm]" in extras["test"] and "chitah[workflow]" in extras["slurm"]
