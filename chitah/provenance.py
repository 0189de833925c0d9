"""What made a file: the chitah version, its git commit, the time (for catalogue meta)."""

from __future__ import annotations

import hashlib
import os
import subprocess
from datetime import UTC, datetime
from functools import lru_cache
from pathlib import Path

from . import __version__

__all__ = ["git_commit", "provenance", "source_digest", "utc_now"]

#: The git commit when chitah does not run from a git checkout (or git is missing).
UNKNOWN = "unknown"


def _git(root, *args):
    env = {**os.environ, "GIT_OPTIONAL_LOCKS": "0"}  # `status` takes no index lock
    out = subprocess.run(["git", "-C", str(root), *args], capture_output=True, text=True,
                         timeout=10, check=True, env=env)
    return out.stdout.strip()


@lru_cache(maxsize=1)
def git_commit():
    """The commit of the git checkout chitah is imported from.

    Returns
    -------
    str
        40 hex digits, ``-dirty`` appended when tracked files differ from the commit;
        ``"unknown"`` when the package is not the top of a git checkout's ``chitah/``
        (an installed copy), or git is missing or fails.
    """
    package = Path(__file__).resolve().parent
    try:
        top = Path(_git(package, "rev-parse", "--show-toplevel")).resolve()
        if top / "chitah" != package:  # e.g. a site-packages inside another repository
            return UNKNOWN
        commit = _git(top, "rev-parse", "--verify", "HEAD")
        dirty = _git(top, "status", "--porcelain", "--untracked-files=no")
    except (OSError, subprocess.SubprocessError):
        return UNKNOWN
    return commit + ("-dirty" if dirty else "")


def source_digest(package_dir=None, exclude=()):
    """SHA-256 (hex) of the source of the ``chitah`` package (``package_dir``): every
    ``.py`` file's path relative to it and its bytes, in path order, but those in
    ``exclude`` (relative paths).  What made a cached result, where a git commit is not
    enough (uncommitted changes, an installed copy).

    Returns
    -------
    str
        64 hex digits.
    """
    root = Path(package_dir or Path(__file__).resolve().parent)
    h = hashlib.sha256()
    for path in sorted(root.rglob("*.py")):
        rel = path.relative_to(root).as_posix()
        if rel in exclude:
            continue
        h.update(rel.encode())
        h.update(path.read_bytes())
    return h.hexdigest()


def utc_now():
    """The time now, UTC, ISO 8601 to the second (``2025-01-31T12:00:00+00:00``)."""
    return datetime.now(UTC).isoformat(timespec="seconds")


def provenance():
    """``{"chitah_version", "git_commit", "created"}`` for a file written now.

    Returns
    -------
    dict of str
    """
    return {"chitah_version": __version__, "git_commit": git_commit(), "created": utc_now()}
