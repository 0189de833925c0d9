"""What made a file: the chitah version, its git commit, the time (for catalogue meta)."""

from __future__ import annotations

import os
import subprocess
from datetime import UTC, datetime
from functools import lru_cache
from pathlib import Path

from . import __version__

__all__ = ["git_commit", "provenance", "utc_now"]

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
