"""CHITAH: a strong-lens hunter for lensed quasars in imaging surveys.

An implementation of Chan et al. (2015, ApJ 807, 138) as a library (this package) and a
Snakemake survey workflow (the repository's ``Snakefile``).
"""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("chitah")
except PackageNotFoundError:  # pragma: no cover - running from a source tree
    __version__ = "0.0.0+unknown"

__all__ = ["__version__"]
