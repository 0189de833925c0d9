"""The ``chitah`` command line.

Subcommands are added by the stages that need them (``classify``, ``simulate``,
``evaluate``, ``validate``, ``show``); run ``chitah --help`` for the list.
"""

from __future__ import annotations

import argparse
import sys

from . import __version__

__all__ = ["build_parser", "main"]


def build_parser():
    """The argument parser of the ``chitah`` command."""
    parser = argparse.ArgumentParser(
        prog="chitah",
        description="CHITAH: hunt strongly lensed quasars in multi-band imaging "
                    "(Chan et al. 2015).",
    )
    parser.add_argument("--version", action="version", version=f"chitah {__version__}")
    parser.add_subparsers(dest="command", metavar="COMMAND")
    return parser


def main(argv=None):
    """Entry point of the ``chitah`` console script; returns the exit status."""
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.command is None:
        parser.print_help(sys.stderr)
        return 2
    return args.func(args)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
