# Configuration look-ups and input functions of the chitah workflow.

import functools
import os
import sys

from chitah.io.tiles import (TILE_NAME_PATTERN, TileError, check_tile_names, find_tiles,
                             folder_names, sibling_files)
from chitah.steps.chunk import chunks_of
from chitah.steps.config import ConfigError, check_config
from chitah.steps.jobs import Layout


try:  # what the schema cannot see: keys given twice, ordered pairs, bands, compare pairs
    check_config(config, workflow.configfiles)
except ConfigError as err:
    sys.exit(f"chitah workflow: config: {err}")

localrules:
    all,
    summary,
    export,
    compare,


wildcard_constraints:
    release=r"[A-Za-z0-9_-]+",
    tile=TILE_NAME_PATTERN,
    chunk=TILE_NAME_PATTERN,
    band=r"[A-Za-z0-9]+",


def get_release(release):
    return config["releases"][release]


def get_bands(release):
    b = get_release(release).get("bands", {"blue": "g", "red": "z"})
    return b.get("blue", "g"), b.get("red", "z")


def get_release_dir(release):
    return get_release(release)["path"]


def is_simulated(release):
    return bool(get_release(release).get("simulate", False))


def get_demo_options():
    return dict(config.get("demo", {}))


@functools.cache
def get_tiles(release):
    """Tiles of a release: the config's list, the demo's names, or the folder's files.

    Found once per run (cached): the aggregation rules ask for them again for every
    list of per-tile files."""
    rel = get_release(release)
    if rel.get("tiles"):
        try:
            check_tile_names(rel["tiles"], f"releases: {release}: tiles")
        except TileError as exc:
            sys.exit(f"chitah workflow: {exc}")
        return tuple(rel["tiles"])
    if is_simulated(release):
        from chitah.sim.demo import DemoConfig, tile_names

        return tuple(tile_names(DemoConfig(**get_demo_options())))
    path = get_release_dir(release)
    if not os.path.isdir(path):
        sys.exit(f"chitah workflow: release {release!r}: folder {path!r} does not exist "
                 f"(set 'simulate: true' for a demo release)")
    try:
        tiles = find_tiles(path, get_bands(release))
        red = get_bands(release)[1]
        check_tile_names(tiles, path,
                         file_of=lambda t: os.path.join(path, f"{t}_{red}.fits"))
    except TileError as exc:
        sys.exit(f"chitah workflow: release {release!r}: {exc}")
    if not tiles:
        sys.exit(f"chitah workflow: release {release!r}: no tiles *_{get_bands(release)[1]}.fits "
                 f"in {path!r}")
    return tuple(tiles)


@functools.cache
def _folder_names(folder):
    """The names in a release folder, listed once per run: the siblings of every tile and
    band are looked up in it (asking the file system for each of the 27 possible sibling
    names of each tile, band and rule was most of our planning time)."""
    return folder_names(folder)


@functools.cache
def get_tile_files(release, tile, band):
    """The image of a tile and band and its sibling noise / mask files (looked up once per
    run: each per-tile rule's parameters and the release's ask again)."""
    folder = get_release_dir(release)
    image = os.path.join(folder, f"{tile}_{band}.fits")
    return (image, *(str(p) for p in sibling_files(image, _folder_names(folder))))


@functools.cache
def get_chunks(release):
    """``{chunk: [tiles]}`` of a release: its tiles in name order, ``tiles_per_job`` each
    (chitah.steps.chunk)."""
    return chunks_of(get_tiles(release), config.get("tiles_per_job", 1))


def get_chunk_tiles(wildcards):
    try:
        return get_chunks(wildcards.release)[wildcards.chunk]
    except KeyError:
        sys.exit(f"chitah workflow: release {wildcards.release!r} has no chunk "
                 f"{wildcards.chunk!r} (chunks: {', '.join(get_chunks(wildcards.release))})")


@functools.cache
def get_layout(release):
    blue, red = get_bands(release)
    return Layout(release, blue, red)


def chunk_runtime(base, per_tile):
    """A chunk job's time limit (minutes): ``base`` + ``per_tile`` per tile of the chunk."""
    return lambda wildcards: base + per_tile * len(get_chunk_tiles(wildcards))


def get_chunk_tile_files(wildcards):
    """``{tile: {"blue": [...], "red": [...]}}``: each tile's image, noise and mask files."""
    r = wildcards.release
    blue, red = get_bands(r)
    return {t: {"blue": list(get_tile_files(r, t, blue)), "red": list(get_tile_files(r, t, red))}
            for t in get_chunk_tiles(wildcards)}


def get_chunk_images(wildcards):
    return [p for f in get_chunk_tile_files(wildcards).values() for p in f["blue"] + f["red"]]


def _manifest(step):
    return lambda wildcards: f"results/{wildcards.release}/{step}/_chunks/{wildcards.chunk}.json"


def get_user_psfs(wildcards):
    """A user's PSF files of the chunk's tiles (``psf_files``: band -> pattern)."""
    files = get_release(wildcards.release).get("psf_files") or {}
    return [pattern.format(tile=t) for pattern in files.values() if pattern
            for t in get_chunk_tiles(wildcards)]


def get_user_psf_patterns(wildcards):
    return dict(get_release(wildcards.release).get("psf_files") or {})


def get_catalogues(wildcards):
    pattern = get_catalogue_pattern(wildcards)
    return [pattern.format(tile=t) for t in get_chunk_tiles(wildcards)] if pattern else []


def get_catalogue_pattern(wildcards):
    return get_release(wildcards.release).get("catalogue")


def get_release_manifests(step):
    """Every chunk manifest of ``step`` in a release (the release steps' inputs)."""
    def inputs(wildcards):
        return [f"results/{wildcards.release}/{step}/_chunks/{c}.json"
                for c in get_chunks(wildcards.release)]
    return inputs


def get_release_catalogues(wildcards):
    lay = get_layout(wildcards.release)
    return [lay.catalogue(t) for t in get_tiles(wildcards.release)]


def get_release_stacks(wildcards):
    lay = get_layout(wildcards.release)
    return [lay.stack(t) for t in get_tiles(wildcards.release)]


def get_release_preselected(wildcards):
    lay = get_layout(wildcards.release)
    return [lay.preselected(t) for t in get_tiles(wildcards.release)]


def get_release_inputs(wildcards):
    r = wildcards.release
    blue, red = get_bands(r)
    files = []
    for t in get_tiles(r):
        files += [*get_tile_files(r, t, blue), *get_tile_files(r, t, red)]
    return files


def get_truth(wildcards):
    """The truth table of a simulated release (or the release's ``truth`` file)."""
    if is_simulated(wildcards.release):
        return [os.path.join(get_release_dir(wildcards.release), "truth.ecsv")]
    path = get_release(wildcards.release).get("truth")
    return [path] if path else []


def get_final_outputs():
    out = []
    for r in config["releases"]:
        out += [f"results/{r}/candidates.h5", f"results/{r}/summary.json",
                f"results/{r}/gallery_quads.png", f"results/{r}/candidates.reg"]
    for a, b in config.get("compare", []):
        for name in (a, b):
            if name not in config["releases"]:
                sys.exit(f"chitah workflow: compare: unknown release {name!r}")
        out.append(f"results/compare/{a}__{b}.ecsv")
    return out


def _checked_classify_settings():
    """The ``classify:`` block, checked once when the workflow is parsed (a typo or a value
    out of range fails before any job runs, naming the key)."""
    from chitah.method.settings import Settings

    block = dict(config.get("classify") or {})
    try:
        settings = Settings.from_dict(block)
    except (TypeError, ValueError) as err:
        sys.exit(f"chitah workflow: config classify: {err}")
    # every value, resolved: a change of a default reruns the classification too
    return settings.to_dict()


CLASSIFY_SETTINGS = _checked_classify_settings()


def get_classify_settings():
    return dict(CLASSIFY_SETTINGS)


def get_release_dir_param(wildcards):
    return get_release_dir(wildcards.release)


def get_bands_param(wildcards):
    return get_bands(wildcards.release)


def get_zeropoint_param(wildcards):
    return get_release(wildcards.release).get("zeropoint", {})


def get_output_dir(wildcards, output):
    return os.path.dirname(output[-1])


def get_validation_dir(wildcards):
    return config["validation"]["data"]


def get_validation_data(wildcards):
    d = get_validation_dir(wildcards)
    return [os.path.join(d, "lensed_quasars", "castles.csv"),
            os.path.join(d, "lensed_quasars", "anguita2009_cosmos5921_0638.csv")]


def print_run_summary():
    """The end of a run on the console: per release, the funnel and where the results are."""
    import json

    for r in config["releases"]:
        path = f"results/{r}/summary.json"
        if not os.path.exists(path):
            continue
        with open(path) as fh:
            s = json.load(fh)
        f = s.get("funnel", {})
        print(f"\nchitah: release {r!r}: {s.get('quad_candidates', 0)} quad and "
              f"{s.get('double_candidates', 0)} double candidates of {s.get('n_objects', 0)} "
              f"classified objects", file=sys.stderr)
        if f:
            steps = ("detected", "after magnitude", "after colour", "after extended",
                     "in release catalogue", "candidates")
            print("  funnel: " + " -> ".join(f"{k.replace('after ', '')} {f[k]}"
                                             for k in steps if k in f), file=sys.stderr)
        for t in s.get("failed_tiles", []):
            print(f"  FAILED tile {t['tile']!r} at {t['step']}: {t['reason']} (its objects are "
                  f"missing; fix the file and rerun to add it)", file=sys.stderr)
        if "injected_lenses" in s:
            print(f"  injected lenses found: {s['recovered']} of {s['injected_lenses']}; "
                  f"false candidates: {s['false_candidates']}", file=sys.stderr)
        print(f"  results: results/{r}/ (candidates.h5 and .csv, summary.json, funnel.png, "
              f"gallery_quads.png, gallery_doubles.png, figures/); logs: logs/{r}/",
              file=sys.stderr)
    print("  all in one page: snakemake --report report.html", file=sys.stderr)
