"""Classify a chunk's cutout stacks: Cases 1/2, then the Case 3/4 retry, into catalogues."""

import sys
from pathlib import Path

sys.stderr = open(snakemake.log[0], "w")  # noqa: F821 - snakemake is injected
# this repository's chitah first, in whichever environment runs the job (the conda env
# envs/chitah.yaml installs none; a stale installed copy must not win)
sys.path.insert(0, str(Path(snakemake.scriptdir).resolve().parents[1]))  # noqa: F821

from chitah.progress import Progress, Tee  # noqa: E402
from chitah.steps.jobs import Layout, classify_chunk  # noqa: E402

sm = snakemake  # noqa: F821
release = sm.wildcards.release
# progress lines (at most every 5 s) in the log and on the console: the job's own stderr,
# which Snakemake passes through (sys.stderr is the log from the first line on)
both = Tee(sys.stderr, sys.__stderr__)


def progress(tile):
    return lambda n: Progress(n, f"classify {release}/{tile}", stream=both, every=5.0)


m = classify_chunk(Layout(release, *sm.params.bands), sm.params.tiles, sm.output[0],
                   settings=sm.params.settings, jobs=sm.threads, progress=progress)
for tile, e in m["tiles"].items():
    s = e["record"]
    if s:  # (None: kept from an earlier run)
        print(f"classify {release}/{tile}: {s['quad_lenses']} quad and {s['double_lenses']} "
              f"double lenses of {s['n_objects']} objects in {s['seconds']:.0f} s", file=both)
