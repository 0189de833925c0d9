"""The ``chitah`` command line (run ``chitah --help``)."""

from __future__ import annotations

import argparse
import json
import sys

from . import __version__

__all__ = ["build_parser", "main"]


def _json_object(text, what):
    """A JSON object from ``text``; bad JSON or another kind of value names ``what``."""
    try:
        value = json.loads(text)
    except json.JSONDecodeError as exc:
        raise ValueError(f"{what}: not valid JSON ({exc})") from None
    if not isinstance(value, dict):
        raise ValueError(f"{what}: must be a JSON object ({{\"key\": value, ...}}), got "
                         f"{type(value).__name__}")
    return value


def _json_file(path, option):
    """The JSON object in the file ``path`` given to ``option``, the file named on error."""
    try:
        with open(path) as fh:
            text = fh.read()
    except OSError as exc:
        raise ValueError(f"{option} {path}: cannot read ({exc.strerror})") from None
    return _json_object(text, f"{option} {path}")


def _pixel_scale(text):
    """An argparse type: a pixel scale in :data:`chitah.bounds.PIXEL_SCALE_RANGE`."""
    from .bounds import check_pixel_scale

    try:
        return check_pixel_scale(float(text), "the pixel scale")
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None
def _positive_int(text):
    """argparse type: an integer >= 1 (the message names the value; argparse adds the
    option)."""
    return _int_at_least(text, 1, "a positive integer")


def _count(text):
    """argparse type: an integer >= 0."""
    return _int_at_least(text, 0, "an integer >= 0")


def _int_at_least(text, low, what):
    try:
        value = int(text)
    except ValueError:
        value = None
    if value is None or value < low:
        raise argparse.ArgumentTypeError(f"must be {what}, got {text!r}")
    return value


def _refuse_inputs(outputs, inputs):
    """A ValueError if an output file is one of the input files (-o over an input)."""
    from .io.files import check_not_input

    for out in outputs:
        check_not_input(out, inputs)


def _settings_from(args):
    from .method.settings import Settings

    base = {}
    if getattr(args, "settings", None):
        text = args.settings.strip()
        if text.startswith("{"):  # given inline
            base.update(_json_object(text, "--settings"))
        else:
            base.update(_json_file(args.settings, "--settings"))
    if getattr(args, "preset", None) == "paper":  # asked for on the command line: it wins
        base["preset"] = "paper"
    for key in ("chi2_quad", "chi2_double", "chi2_kind", "quad_model"):
        value = getattr(args, key, None)
        if value is not None:
            base[key] = value
    if getattr(args, "no_retry", False):
        base["retry"] = False
    return Settings.from_dict(base)


def _cmd_classify(args):
    from .steps.classify import classify_stack

    _refuse_inputs([args.output], [args.stack, args.settings])
    summary = classify_stack(args.stack, args.output, settings=_settings_from(args),
                             jobs=args.jobs, chunk_size=args.chunk_size,
                             progress=not args.quiet)
    print(f"classified {summary['n_objects']} objects in {summary['seconds']:.1f} s: "
          f"{summary['quad_lenses']} quad and {summary['double_lenses']} double lens "
          f"candidates; status {summary['status']} -> {args.output}", file=sys.stderr)
    return 0


def _cmd_redecide(args):
    from .steps.redecide import redecide_catalogue

    _refuse_inputs([args.output], [args.catalogue])
    r = redecide_catalogue(args.catalogue, args.output, chi2_quad=args.chi2_quad,
                           chi2_double=args.chi2_double, allow=args.allow)
    print(f"lenses before {r['before']}, after {r['after']}; {len(r['changed'])} rows "
          f"changed; wrote {args.output}", file=sys.stderr)
    return 0


def _cmd_simulate(args):
    from dataclasses import asdict

    from .bounds import from_mapping
    from .evaluation.study import write_mocks
    from .sim.simulate import POPULATIONS, PopulationConfig, SurveyConfig

    cfg = _json_file(args.config, "--config") if args.config else {}
    unknown = set(cfg) - {"survey", "population"}
    if unknown:
        raise ValueError(f"simulation config {args.config}: unknown section(s) {sorted(unknown)}")
    survey = from_mapping(SurveyConfig, {**cfg.get("survey", {}), "psf": args.psf},
                          f"simulation config {args.config}: survey")
    population = from_mapping(PopulationConfig, {**asdict(POPULATIONS[args.population]),
                                                 **cfg.get("population", {})},
                              f"simulation config {args.config}: population")
    truth = args.truth or str(args.output).removesuffix(".h5") + "_truth.ecsv"
    _refuse_inputs([args.output, truth], [args.config])
    _refuse_inputs([truth], [args.output])
    write_mocks(args.output, truth, n_quads=args.n_quads, n_doubles=args.n_doubles,
                n_duds=args.n_duds, survey=survey, population=population, seed=args.seed,
                progress=not args.quiet)
    print(f"wrote {args.n_quads + args.n_doubles + args.n_duds} mocks -> {args.output}, "
          f"truth -> {truth}", file=sys.stderr)
    return 0


def _cmd_evaluate(args):
    from pathlib import Path

    from .evaluation.evaluate import TRUTH_COLUMNS, evaluate
    from .evaluation.plots import roc_figure, tpr_theta_e_figure
    from .evaluation.study import write_tables
    from .io.catalog import read_catalog
    from .io.files import read_truth, write_json

    out = Path(args.output)
    _refuse_inputs([out / f"{args.label}{s}" for s in
                    (".json", ".ecsv", "_roc.png", "_tpr_theta_e.png")],
                   [args.catalogue, args.truth])
    truth = read_truth(args.truth, ("id", *TRUTH_COLUMNS))
    cat = read_catalog(args.catalogue)
    out.mkdir(parents=True, exist_ok=True)
    if len(truth) != len(cat) or list(truth["id"]) != list(cat["id"]):
        raise ValueError(f"{args.truth} and {args.catalogue} do not list the same objects")
    result = evaluate(truth, cat)
    write_json(result, out / f"{args.label}.json")
    write_tables(result, out / f"{args.label}.ecsv")
    roc_figure(result, out / f"{args.label}_roc.png", args.label)
    tpr_theta_e_figure(result, out / f"{args.label}_tpr_theta_e.png", args.label)
    _print_headline(result)
    return 0


def _print_headline(result):
    q = result["headline"]["quad_bright_large_chi2_4"]
    d = result["headline"]["double_bright_large_chi2_1"]
    def right(m):  # the TPR of lenses found with their own model (evaluate.right_model)
        r = m.get("tpr_right_model")
        return "" if r is None else f" (with the right model {r:.3f})"

    print(f"bright large-separation quads, chi2_th = 4: TPR {q['tpr']:.3f}{right(q)}, "
          f"FPR {q['fpr']:.3f}", file=sys.stderr)
    print(f"bright large-separation doubles, chi2_th = 1: TPR {d['tpr']:.3f}{right(d)}, "
          f"FPR {d['fpr']:.3f}", file=sys.stderr)


def _cmd_study(args):
    from .evaluation.study import run_study
    from .sim.simulate import POPULATIONS

    for psf in args.psf:
        result = run_study(args.output, psf=psf, n_quads=args.n_quads, n_doubles=args.n_doubles,
                           n_duds=args.n_duds, seed=args.seed, settings=_settings_from(args),
                           jobs=args.jobs, label=f"{args.label}_{psf}" if args.label else psf,
                           progress=not args.quiet, population=POPULATIONS[args.population])
        print(f"[{psf} PSF]", file=sys.stderr)
        _print_headline(result)
    return 0


def _cmd_show(args):
    from pathlib import Path

    from .evaluation.figures import candidate_figure
    from .io.files import safe_filename
    from .steps.release import load_candidate

    many = len(args.id) > 1
    if many and args.output:
        Path(args.output).mkdir(parents=True, exist_ok=True)
    settings = _settings_from(args)
    failed = 0
    for i in args.id:
        name = f"{safe_filename(i)}.png"  # an id is no path: ../x stays in the folder
        out = Path(args.output) / name if many and args.output else \
            Path(args.output or name)
        _refuse_inputs([out], [args.catalogue, args.stack, args.settings])
        try:
            c = load_candidate(args.catalogue, i, stack=args.stack)
        except ValueError as exc:  # one unknown id does not stop the others
            print(f"chitah show: {exc}", file=sys.stderr)
            failed += 1
            continue
        candidate_figure(out, c["g"], c["z"], c["row"], pixel_scale=c["pixel_scale"],
                         psf_g=c["psf_g"], psf_z=c["psf_z"], var_g=c["var_g"],
                         var_z=c["var_z"], wcs=c["wcs"], title=str(i), settings=settings)
        print(f"wrote {out}", file=sys.stderr)
    return 1 if failed else 0


def _cmd_validate(args):
    from .steps.validation import run_validation

    cut = None
    if args.cosmos_blue or args.cosmos_red:
        if not (args.cosmos_blue and args.cosmos_red and args.cosmos_psf_blue
                and args.cosmos_psf_red and args.cosmos_pixel_scale):
            raise ValueError("real COSMOS 5921+0638 cutouts need --cosmos-blue, --cosmos-red, "
                             "--cosmos-psf-blue, --cosmos-psf-red and --cosmos-pixel-scale")
        cut = {"blue": args.cosmos_blue, "red": args.cosmos_red,
               "psf_blue": args.cosmos_psf_blue, "psf_red": args.cosmos_psf_red,
               "pixel_scale": args.cosmos_pixel_scale}
    _refuse_inputs([args.output], [args.data])
    r = run_validation(args.data, args.output, settings=_settings_from(args), cosmos_cutouts=cut)
    c = r["cosmos5921"]
    print(f"COSMOS 5921+0638 ({c['input']}): {c['kind']}, case {c['case']}, chi2 {c['chi2']:.3f},"
          f" theta_e {c['theta_e']:.3f}\" (published 0.70-0.71\", CHITAH 0.74\"); lens: "
          f"{c['is_lens']}", file=sys.stderr)
    for k, v in r["known_lenses"].items():
        print(f"CASTLES {k}s: {v['lens_model_pass']}/{v['n']} fit a single "
              f"{'SIE' if k == 'quad' else 'SIS'}; rendered CFHTLS-like: "
              f"{v['rendered_recovered']}/{v['n']} recovered", file=sys.stderr)
    if "h1413" in r:
        print(f"H1413+117 (PS1 z): image positions vs CASTLES rms {r['h1413']['rms']:.3f}\" "
              f"(flipped parity: {r['h1413']['rms_flipped']:.3f}\")", file=sys.stderr)
    if "real_lenses" in r:
        q, d = r["real_lenses"]["quad"], r["real_lenses"]["double"]
        print(f"HST/JWST lenses degraded to CFHTLS-like seeing: quads {q['found']}/{q['n']}, "
              f"doubles {d['found']}/{d['n']} found (real_lenses.ecsv, real_lenses/*.png)",
              file=sys.stderr)
    print(f"-> {args.output}", file=sys.stderr)
    return 0


def _add_mock_options(p):
    p.add_argument("--n-quads", type=_count, default=2000, help="mock quads (default 2000)")
    p.add_argument("--n-doubles", type=_count, default=3000,
                   help="mock doubles (default 3000)")
    p.add_argument("--n-duds", type=_count, default=400, help="duds (default 400)")
    p.add_argument("--seed", type=_count, default=1,
                   help="seed of every random draw (default 1)")
    p.add_argument("--population", choices=["study", "realistic"], default="study",
                   help="'study': the paper's test bench (Gaussian 0.2 mag flux anomalies, "
                        "no hosts); 'realistic': flux anomalies of the CASTLES quads, real "
                        "shear, lensed hosts in half the systems (docs/study.md)")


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
                   help="chitah.method.settings.Settings values: a JSON file, or a JSON "
                        "object given inline ('{\"retry\": false}'); options override it. "
                        "Types are strict: true/false, not \"false\"; 3, not \"3\"")
    p.add_argument("--preset", choices=["default", "paper"], default="default",
                   help="'paper': the method exactly as published (the reference); the "
                        "settings file and options apply on top")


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
    p.add_argument("--jobs", type=_positive_int, default=1, help="worker processes (default 1)")
    p.add_argument("--chunk-size", type=_positive_int, default=64,
                   help="objects per work unit (default 64)")
    p.add_argument("--quiet", action="store_true", help="no progress on stderr")
    p.set_defaults(func=_cmd_classify)

    p = sub.add_parser("show", help="draw the diagnostic figures of objects",
                       description="Draw objects: cutouts, lens light with its centroid, "
                                   "quasar images with the fitted positions, critical curve, "
                                   "caustics and mapped sources, what the point sources "
                                   "leave, and the numbers.")
    p.add_argument("catalogue", help="a release catalogue (with cutouts) or a classify "
                                     "catalogue (then give --stack)")
    p.add_argument("id", nargs="+", help="object ids")
    p.add_argument("-o", "--output", help="PNG to write (one id; default ID.png), or the "
                                          "folder of the ID.png (several ids)")
    p.add_argument("--stack", help="the cutout stack of a classify catalogue")
    _add_settings_options(p)
    p.set_defaults(func=_cmd_show)

    p = sub.add_parser("validate", help="validation on real lenses and real skies",
                       description="COSMOS 5921+0638 (rendered from HST astrometry, or real "
                                   "B/z' cutouts), the CASTLES lenses, H1413+117 on Pan-STARRS "
                                   "pixels and the HSC/BASS/MzLS non-lens fields.")
    p.add_argument("--data", default="../shared/data", help="the real-data folder "
                                                           "(default ../shared/data)")
    p.add_argument("-o", "--output", default="results/validation",
                   help="folder (default results/validation)")
    p.add_argument("--cosmos-blue", help="real B (or g) cutout of COSMOS 5921+0638 (FITS)")
    p.add_argument("--cosmos-red", help="real z' cutout (FITS, same grid)")
    p.add_argument("--cosmos-psf-blue", help="PSF stamp of the blue cutout (FITS)")
    p.add_argument("--cosmos-psf-red", help="PSF stamp of the red cutout (FITS)")
    p.add_argument("--cosmos-pixel-scale", type=_pixel_scale,
                   help="arcsec per pixel of the cutouts (0.01-5)")
    _add_settings_options(p)
    p.set_defaults(func=_cmd_validate)

    p = sub.add_parser("simulate", help="make CFHTLS-like mock lenses and duds",
                       description="Simulate mock quads, doubles and duds (paper Section 3) "
                                   "into a cutout stack and a truth table.")
    p.add_argument("-o", "--output", required=True, help="cutout stack to write (HDF5)")
    p.add_argument("--truth", help="truth table to write (ECSV; default <output>_truth.ecsv)")
    p.add_argument("--psf", choices=["gaussian", "moffat"], default="gaussian")
    p.add_argument("--config", help="JSON with 'survey' and 'population' sections "
                                    "(chitah.sim.simulate.SurveyConfig / PopulationConfig fields)")
    _add_mock_options(p)
    p.add_argument("--quiet", action="store_true", help="no progress on stderr")
    p.set_defaults(func=_cmd_simulate)

    p = sub.add_parser("redecide", help="re-decide a catalogue at other thresholds or with "
                                        "vetoes off, without re-fitting",
                       description="Make the decision of Section 4 (and the Case 3/4 "
                                   "retry's) again from the chi2, kind and status both "
                                   "attempts recorded; a vetoed attempt keeps its fit.")
    p.add_argument("catalogue", help="catalogue (HDF5) of chitah classify or the workflow")
    p.add_argument("-o", "--output", required=True, help="re-decided copy (HDF5)")
    p.add_argument("--chi2-quad", type=float, help="threshold of quads (default: the "
                                                   "catalogue's)")
    p.add_argument("--chi2-double", type=float, help="threshold of doubles (default: the "
                                                     "catalogue's)")
    p.add_argument("--allow", nargs="*", default=[], metavar="VETO",
                   help="vetoes to switch off: faint_images, extended, case_conflict, "
                        "flux_excess, red_extended, underluminous, fifth_source (catalogues "
                        "made before 2026-12-18)")
    p.set_defaults(func=_cmd_redecide)

    p = sub.add_parser("evaluate", help="TPR/FPR/ROC of a classified mock set",
                       description="Evaluate a catalogue of classified mocks against their "
                                   "truth (Section 4): ROC curves, TPR vs theta_e, failures.")
    p.add_argument("catalogue", help="catalogue of the mocks (classify them with "
                                     "--settings containing {\"retry_all\": true})")
    p.add_argument("--truth", required=True, help="truth table (ECSV) of the mocks")
    p.add_argument("-o", "--output", required=True, help="folder for figures and tables")
    p.add_argument("--label", default="evaluation", help="file name stem (default evaluation)")
    p.set_defaults(func=_cmd_evaluate)

    p = sub.add_parser("study", help="the whole performance study: simulate, classify, "
                                     "evaluate", description="Reproduce the paper's performance"
                       " study (mocks, classification, ROC curves) for one or both PSFs; "
                       "reuses mocks and catalogues already in the output folder.")
    p.add_argument("-o", "--output", default="results/study", help="folder (default "
                                                                   "results/study)")
    p.add_argument("--psf", nargs="+", choices=["gaussian", "moffat"],
                   default=["gaussian", "moffat"])
    _add_mock_options(p)
    _add_settings_options(p)
    p.add_argument("--jobs", type=_positive_int, default=1, help="worker processes (default 1)")
    p.add_argument("--label", default="", help="prefix of the result files")
    p.add_argument("--quiet", action="store_true", help="no progress on stderr")
    p.set_defaults(func=_cmd_study)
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
