"""Fault injection: the workflow killed at random points and rerun gives the release an
uninterrupted run gives (slow: about one run of the tiny demo per seed)."""

import os
import random
import signal
import subprocess
import sys
import time

import h5py
import numpy as np
import pytest
import yaml
from conftest import ROOT, run_snakemake

from chitah.io.catalog import read_catalog

pytestmark = pytest.mark.slow

#: columns that measure the run, not the result
TIMING = {"time_ms"}


def _kill_after(workdir, config, delay):
    """Start the workflow, SIGKILL its whole process group after ``delay`` seconds."""
    cfg = workdir / "config.yaml"
    cfg.write_text(yaml.safe_dump(config))
    cmd = [sys.executable, "-m", "snakemake", "-s", str(ROOT / "Snakefile"), "--configfile",
           str(cfg), "-d", str(workdir), "--cores", "2"]
    with open(workdir / "killed.log", "w") as log:
        p = subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT, start_new_session=True,
                             env={**os.environ, "PYTHONWARNINGS": "ignore"})
        try:
            p.wait(timeout=delay)
        except subprocess.TimeoutExpired:
            os.killpg(p.pid, signal.SIGKILL)
            p.wait()
            return True
    return False  # finished before the kill


def _assert_same_release(a, b):
    ca, cb = read_catalog(a), read_catalog(b)
    assert ca.colnames == cb.colnames and len(ca) == len(cb) > 0
    for name in ca.colnames:
        if name in TIMING:
            continue
        x, y = np.asarray(ca[name]), np.asarray(cb[name])
        if x.dtype.kind == "f":
            np.testing.assert_array_equal(x, y, err_msg=name)  # NaN == NaN here
        else:
            assert (x == y).all(), name
    with h5py.File(a) as fa, h5py.File(b) as fb:
        for key in ("n_objects", "n_candidates", "n_duplicates", "area_deg2",
                    "n_failed_tiles", "inputs"):
            assert fa.attrs[key] == fb.attrs[key], key
        assert sorted(fa["cutouts"]) == sorted(fb["cutouts"])
        for name in fa["cutouts"]:
            np.testing.assert_array_equal(fa["cutouts"][name][()], fb["cutouts"][name][()],
                                          err_msg=name)


#: seeds of the kill points: one chain in the suite (the suite's time), more on request
#: (``CHITAH_FAULT_SEEDS=0,1,2,3 pytest tests/workflow/test_faults.py``)
SEEDS = [int(s) for s in os.environ.get("CHITAH_FAULT_SEEDS", "0").split(",")]


@pytest.mark.parametrize("seed", SEEDS)
def test_killed_and_rerun_gives_the_uninterrupted_release(demo_run, tmp_path, seed):
    """Two kills at random points of one run (the restart resumes, then is killed again),
    then a rerun to the end: the release of an uninterrupted run."""
    ref, config, res = demo_run
    span = res.elapsed  # the uninterrupted run's wall time: kills land inside a run
    rng = random.Random(seed)
    t0 = time.time()
    kills = []
    for _ in range(2):
        delay = rng.uniform(0.15, 0.85) * span
        kills.append((round(delay, 1), _kill_after(tmp_path, config, delay)))
        run_snakemake(tmp_path, config, "--unlock")
    run_snakemake(tmp_path, config, "--cores", "2")
    _assert_same_release(ref / "results/demo/candidates.h5",
                         tmp_path / "results/demo/candidates.h5")
    assert not list((tmp_path / "results").rglob("*.tmp"))
    assert any(killed for _, killed in kills), f"no kill landed (a run took {span:.0f} s)"
    print(f"seed {seed}: kills (delay s, killed) {kills}, total {time.time() - t0:.0f} s")
