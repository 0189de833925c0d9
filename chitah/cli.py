"""The ``chitah`` command line (run ``chitah --help``)."""

from __future__ import annotations

import argparse
import json
import sys

from . import __version__

__all__ = ["build_parser", "main"]


def _settings_from(args):
    from .settings import Settings

    base = {}
    if getattr(args, "settings", None):
        with open(args.settings) as fh:
            base = json.load(fh)
    for key in ("chi2_quad", "chi2_double", "chi2_kind", "quad_model"):
        value = getattr(args, key, None)
        if value is not None:
            base[key] = value
    if getattr(args, "no_retry", False):
        base["retry"] = False
    return Settings.from_dict(base)


def _cmd_classify(args):
    from .pipeline import classify_stack

    summary = classify_stack(args.stack, args.output, settings=_settings_from(args),
                             jobs=args.jobs, chunk_size=args.chunk_size,
                             progress=not args.quiet)
    print(f"classified {summary['n_objects']} objects in {summary['seconds']:.1f} s: "
          f"{summary['quad_lenses']} quad and {summary['double_lenses']} double lens "
          f"candidates; status {summary['status']} -> {args.output}", file=sys.stderr)
    return 0


def _add_settings_options(p):
    p.add_argument("--chi2-quad", type=float, default=None, metavar="X",
                   help="chi^2 threshold of potential quads (default 4)")
    p.add_argument("--chi2-double", type=float, default=None, metavar="X",
                   help="chi^2 threshold of potential doubles (default 1)")
    p.add_argument("--chi2", dest="chi2_kind", choices=["paper", "tensor"], default=None,
                   help="source-plane chi^2: the paper's Eq. (7) or the full magnification "
                        "tensor (default paper)")
    p.add_argument("--quad-model", choices=["sie", "sie_shear"], default=None,
                   help="mass model of potential quads (default sie)")
    p.add_argument("--no-retry", action="store_true",
                   help="do not retry failed objects as Cases 3/4 (quasar redder)")
    p.add_argument("--settings", metavar="JSON",
                   help="a JSON file of chitah.settings.Settings values (options override it)")


def build_parser():
    """The argument parser of the ``chitah`` command."""
    parser = argparse.ArgumentParser(
        prog="chitah",
        description="CHITAH: hunt strongly lensed quasars in multi-band imaging "
                    "(Chan et al. 2015).",
    )
    parser.add_argument("--version", action="version", version=f"chitah {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")

    p = sub.add_parser("classify", help="classify every object of a cutout stack",
                       description="Classify every object of a cutout stack (Cases 1/2, then "
                                   "a Case 3/4 retry) into an HDF5 candidate catalogue.")
    p.add_argument("stack", help="cutout stack (HDF5, Contract 1)")
    p.add_argument("-o", "--output", required=True, help="catalogue to write (HDF5)")
    _add_settings_options(p)
    p.add_argument("--jobs", type=int, default=1, help="worker processes (default 1)")
    p.add_argument("--chunk-size", type=int, default=64,
                   help="objects per work unit (default 64)")
    p.add_argument("--quiet", action="store_true", help="no progress on stderr")
    p.set_defaults(func=_cmd_classify)
    return parser


def main(argv=None):
    """Entry point of the ``chitah`` console script; returns the exit status."""
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.command is None:
        parser.print_help(sys.stderr)
        return 2
    try:
        return args.func(args)
    except (ValueError, OSError) as exc:
        print(f"chitah {args.command}: error: {exc}", file=sys.stderr)
        return 1


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
