"""Helpers to run the Snakemake workflow in a temporary folder."""

import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml

ROOT = Path(__file__).resolve().parents[2]
SNAKEMAKE = [sys.executable, "-m", "snakemake"]

#: a tiny demo: 2 tiles of 600 pixels, a few injected lenses; a crowded star field so that
#: every 600-pixel tile has the PSF stars (>= 5 in g) that a real tile has
TINY_DEMO = {"n_tiles": 2, "size": 600, "n_quads": 3, "n_doubles": 3, "n_duds": 2,
             "star_density": 150000.0, "seed": 3}


def run_snakemake(workdir, config, *args, check=True, timeout=900):
    """Run the workflow of this repository in ``workdir`` with ``config`` (a dict)."""
    workdir = Path(workdir)
    cfg = workdir / "config.yaml"
    cfg.write_text(yaml.safe_dump(config))
    env = {**os.environ, "PYTHONWARNINGS": "ignore"}
    cmd = [*SNAKEMAKE, "-s", str(ROOT / "Snakefile"), "--configfile", str(cfg), "-d",
           str(workdir), *args]
    res = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=timeout)
    if check and res.returncode != 0:
        raise AssertionError(f"snakemake failed ({res.returncode}):\n{res.stdout[-3000:]}\n"
                             f"{res.stderr[-5000:]}")
    return res


def jobs_of(dry_run_output):
    """Rule names of the jobs a dry run lists (one per 'rule NAME:' line)."""
    out = []
    for line in dry_run_output.splitlines():
        s = line.strip()
        if (s.startswith("rule ") or s.startswith("localrule ")) and s.endswith(":"):
            out.append(s.split()[1].rstrip(":"))
    return out


@pytest.fixture(scope="session")
def demo_tiles(tmp_path_factory):
    """Three small simulated tiles (g, z) in a folder, made once."""
    from chitah.steps.tile import make_demo_release

    d = tmp_path_factory.mktemp("tiles")
    make_demo_release(d, {**TINY_DEMO, "n_tiles": 3})
    return d


def copy_tiles(src, dst, names):
    dst = Path(dst)
    dst.mkdir(parents=True, exist_ok=True)
    for n in names:
        for b in ("g", "z"):
            shutil.copy(Path(src) / f"{n}_{b}.fits", dst / f"{n}_{b}.fits")
    return dst


@pytest.fixture(scope="session")
def demo_run(tmp_path_factory):
    """The tiny demo release run once locally: (folder, config, result)."""
    wd = tmp_path_factory.mktemp("demo")
    config = {"releases": {"demo": {"path": "resources/demo", "simulate": True}},
              "demo": TINY_DEMO}
    t0 = time.perf_counter()
    res = run_snakemake(wd, config, "--cores", "2")
    res.elapsed = time.perf_counter() - t0  # wall seconds (the fault test kills within it)
    return wd, config, res


@pytest.fixture(scope="session")
def demo_report(demo_run):
    """report.html of the tiny demo run (``snakemake --report``), made once."""
    wd, config, _ = demo_run
    run_snakemake(wd, config, "--report", "report.html")
    return wd / "report.html"
