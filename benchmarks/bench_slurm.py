"""Job counts and overheads of the workflow on SLURM versus a local run.

Usage::

    python benchmarks/bench_slurm.py [--tiles 2] [--size 600] [--group 4]

Needs root and apt (starts the single-node loopback cluster of
``tests/workflow/slurm_cluster.py`` and stops it by PID afterwards).  Runs a small demo
release (``--tiles`` tiles of ``--size`` pixels) twice from scratch, once with
``--cores 2`` and once with ``--profile profiles/slurm --jobs 2``, and prints: wall time of
each, the number of SLURM jobs submitted and how many rule instances they carried, and
the overhead per SLURM job ((slurm - local) / jobs).  On a real cluster the overhead is
set by the scheduler (queue wait, node start-up); this measures the floor: sbatch,
Snakemake's status polling and the Python start-up in every job.
"""

from __future__ import annotations

import argparse
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests" / "workflow"))
from slurm_cluster import start, stop  # noqa: E402


def snakemake(workdir, config, *args):
    cfg = Path(workdir) / "config.yaml"
    cfg.write_text(yaml.safe_dump(config))
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-m", "snakemake", "-s", str(ROOT / "Snakefile"),
                    "--configfile", str(cfg), "-d", str(workdir), "all", *args],
                   check=True, timeout=1800, stdout=subprocess.DEVNULL,
                   stderr=subprocess.DEVNULL)
    return time.perf_counter() - t0


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--tiles", type=int, default=2)
    ap.add_argument("--size", type=int, default=600)
    ap.add_argument("--group", type=int, default=4,
                    help="chunks of tiles (tiles_per_job 1: tiles) per grouped SLURM job")
    args = ap.parse_args()
    demo = {"n_tiles": args.tiles, "size": args.size, "n_quads": 3, "n_doubles": 3,
            "n_duds": 2, "n_stars": 45, "n_galaxies": 20, "seed": 3}
    config = {"releases": {"demo": {"path": "resources/demo", "simulate": True}},
              "demo": demo}
    base = Path(tempfile.mkdtemp(prefix="chitah-slurm-"))
    (base / "local").mkdir()
    (base / "slurm").mkdir()
    t_local = snakemake(base / "local", config, "--cores", "2")
    start()
    try:
        t_slurm = snakemake(base / "slurm", config, "--profile", str(ROOT / "profiles/slurm"),
                            "--jobs", "2", "--group-components", f"chunk={args.group}",
                            "--default-resources", "slurm_partition=debug", "mem_mb=500",
                            "runtime=10")
    finally:
        stop()
    log = "\n".join(p.read_text() for p in (base / "slurm/.snakemake/log").glob("*.log"))
    jobs = re.findall(r"has been submitted with SLURM jobid (\d+) \(log: (\S+)\)", log)
    grouped = sum("group_chunk" in p for _, p in jobs)
    local_log = "\n".join(p.read_text() for p in (base / "local/.snakemake/log").glob("*.log"))
    n_rules = len(re.findall(r"^(?:local)?rule \w+:", local_log, flags=re.M))
    print(f"demo release: {args.tiles} tiles of {args.size} px, group chunk={args.group}")
    print(f"local  --cores 2:          {t_local:7.1f} s, {n_rules} rule instances")
    print(f"SLURM  --profile slurm:    {t_slurm:7.1f} s, {len(jobs)} SLURM jobs "
          f"({grouped} grouped per-tile jobs)")
    print(f"overhead: {t_slurm - t_local:.1f} s in all, "
          f"{(t_slurm - t_local) / max(len(jobs), 1):.1f} s per SLURM job")
    print(f"folders kept in {base}")


if __name__ == "__main__":
    main()
