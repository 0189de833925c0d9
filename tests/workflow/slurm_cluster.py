"""A single-node SLURM cluster on loopback for the tests (root and Debian's packages).

Follows ../shared/notes/slurm.md: slurm-wlm and munge from apt, one node, no accounting;
daemons started here and stopped by the PIDs in their PID files.
"""

from __future__ import annotations

import os
import shutil
import signal
import socket
import subprocess
import time
from pathlib import Path

CONF = """ClusterName=ci
SlurmctldHost={host}(127.0.0.1)
SlurmUser=slurm
AuthType=auth/munge
CredType=cred/munge
MpiDefault=none
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SwitchType=switch/none
ReturnToService=2
SlurmctldPidFile=/run/slurmctld.pid
SlurmdPidFile=/run/slurmd.pid
StateSaveLocation=/var/spool/slurmctld
SlurmdSpoolDir=/var/spool/slurmd
SlurmctldLogFile=/var/log/slurm/slurmctld.log
SlurmdLogFile=/var/log/slurm/slurmd.log
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_Core_Memory
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
MinJobAge=300
KillWait=5
NodeName={host} NodeAddr=127.0.0.1 CPUs={cpus} RealMemory={mem} State=UNKNOWN
PartitionName=debug Nodes={host} Default=YES MaxTime=INFINITE State=UP
"""
PIDFILES = ("/run/slurmd.pid", "/run/slurmctld.pid", "/run/munge/munged.pid")


def _with_sbin():
    """Put the system folders (runuser, slurmctld, munged live there) on PATH: a CI shell
    or ``env -i`` may leave them out."""
    parts = os.environ.get("PATH", "").split(os.pathsep)
    extra = [d for d in ("/usr/local/sbin", "/usr/sbin", "/sbin") if d not in parts]
    if extra:
        os.environ["PATH"] = os.pathsep.join(parts + extra)


class ClusterUnavailable(RuntimeError):
    """No root, no apt, or the daemons would not start (the test then skips)."""


def _run(cmd, timeout=60):
    return subprocess.run(cmd, capture_output=True, text=True, timeout=timeout)


def install():
    _with_sbin()
    if os.geteuid() != 0:
        raise ClusterUnavailable("needs root to install and start SLURM")
    if shutil.which("slurmctld") and shutil.which("munged"):
        return
    if not shutil.which("apt-get"):
        raise ClusterUnavailable("no apt-get to install slurm-wlm and munge")
    env = {**os.environ, "DEBIAN_FRONTEND": "noninteractive"}
    for cmd in (["apt-get", "update", "-qq"], ["apt-get", "install", "-y", "-qq", "slurm-wlm",
                                                "munge"]):
        r = subprocess.run(cmd, capture_output=True, text=True, timeout=600, env=env)
        if r.returncode:
            raise ClusterUnavailable(f"{' '.join(cmd)} failed: {r.stderr[-500:]}")


def _wait(pred, timeout, what):
    t0 = time.time()
    while time.time() - t0 < timeout:
        if pred():
            return
        time.sleep(0.5)
    raise ClusterUnavailable(f"timed out waiting for {what}")


def start():
    """Configure and start munge, slurmctld and slurmd; returns when the node is idle."""
    install()
    stop()
    host = socket.gethostname().split(".")[0]
    meminfo = Path("/proc/meminfo").read_text().splitlines()
    mem = int(0.9 * int(next(x.split()[1] for x in meminfo if x.startswith("MemTotal"))) / 1024)
    Path("/etc/slurm").mkdir(parents=True, exist_ok=True)
    Path("/etc/slurm/slurm.conf").write_text(CONF.format(host=host, cpus=os.cpu_count(), mem=mem))
    for d in ("/var/spool/slurmctld", "/var/spool/slurmd", "/var/log/slurm"):
        Path(d).mkdir(parents=True, exist_ok=True)
    shutil.chown("/var/spool/slurmctld", "slurm", "slurm")
    _run(["install", "-d", "-o", "munge", "-g", "munge", "-m", "0755", "/run/munge"])
    _run(["runuser", "-u", "munge", "--", "/usr/sbin/munged"])
    _wait(lambda: Path("/run/munge/munge.socket.2").exists(), 30, "munged")
    _run(["/usr/sbin/slurmctld"])
    _run(["/usr/sbin/slurmd"])
    _wait(lambda: _run(["sinfo", "-h", "-o", "%t"]).stdout.strip() == "idle", 90,
          "the SLURM node to become idle")


def _alive(pid):
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    return True


def stop():
    """TERM the daemons by their PID files (slurmd, slurmctld, munged), KILL if needed."""
    for f in PIDFILES:
        p = Path(f)
        if not p.exists():
            continue
        try:
            pid = int(p.read_text().split()[0])
        except (ValueError, IndexError):
            continue
        if not _alive(pid):
            continue
        os.kill(pid, signal.SIGTERM)
        t0 = time.time()
        while _alive(pid) and time.time() - t0 < 15:
            time.sleep(0.2)
        if _alive(pid):
            os.kill(pid, signal.SIGKILL)
