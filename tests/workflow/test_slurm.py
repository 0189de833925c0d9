"""The workflow on a real (single-node, loopback) SLURM cluster (slow; needs root, and
CHITAH_SLURM_TEST=1: it installs system packages, so plain ``pytest`` never runs it)."""

import os
import subprocess
import sys

import numpy as np
import pytest
import yaml
from conftest import ROOT
from slurm_cluster import ClusterUnavailable, start, stop

from chitah.io.catalog import read_catalog

# skipped by a mark, not in the fixture: the session's demo_run fixture (a workflow run) is
# set up before a module-scoped one, so a skip there came after a minute's run
pytestmark = [pytest.mark.slow, pytest.mark.slurm, pytest.mark.skipif(
    os.environ.get("CHITAH_SLURM_TEST") != "1",
    reason="the real SLURM test installs slurm-wlm and munge with apt and starts their "
           "daemons: set CHITAH_SLURM_TEST=1 to run it (.ci/run does)")]


@pytest.fixture(scope="module")
def cluster():
    try:
        start()
    except ClusterUnavailable as exc:
        stop()
        pytest.skip(f"no SLURM cluster: {exc}")
    yield
    stop()


def test_workflow_runs_through_slurm_like_locally(cluster, demo_run, tmp_path):
    local, config, _ = demo_run  # the same release run locally
    remote = tmp_path / "slurm"
    remote.mkdir()
    (remote / "config.yaml").write_text(yaml.safe_dump(config))
    cmd = ["timeout", "-s", "INT", "-k", "30", "900", sys.executable, "-m", "snakemake",
           "--profile", str(ROOT / "profiles/slurm"), "-s", str(ROOT / "Snakefile"),
           "--configfile", str(remote / "config.yaml"), "-d", str(remote), "--jobs", "2",
           "--default-resources", "slurm_partition=debug", "mem_mb=500", "runtime=10",
           "--slurm-keep-successful-logs"]
    res = subprocess.run(cmd, capture_output=True, text=True)
    assert res.returncode == 0, res.stderr[-4000:]
    import re

    main_log = "\n".join(p.read_text() for p in (remote / ".snakemake" / "log").glob("*.log"))
    submitted = re.findall(r"has been submitted with SLURM jobid (\d+) \(log: (\S+)\)", main_log)
    assert len(submitted) >= 3  # the demo release, the tile groups, the release products
    assert any("group_chunk" in log for _, log in submitted)  # per-tile steps grouped
    logs = list((remote / ".snakemake" / "slurm_logs").rglob("*.log"))
    assert {p.stem for p in logs} >= {j for j, _ in submitted}  # one SLURM log per job id
    a = read_catalog(local / "results/demo/candidates.h5")
    b = read_catalog(remote / "results/demo/candidates.h5")
    assert len(a) == len(b) > 0
    for col in a.colnames:
        if col == "time_ms":
            continue
        x, y = np.asarray(a[col]), np.asarray(b[col])
        same = np.array_equal(x, y, equal_nan=True) if x.dtype.kind == "f" else \
            np.array_equal(x, y)
        assert same, col
