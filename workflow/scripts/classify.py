"""Classify a tile's cutouts: Cases 1/2, then the Case 3/4 retry, into its catalogue."""

import sys
from pathlib import Path

sys.stderr = open(snakemake.log[0], "w")  # noqa: F821 - snakemake is injected
# this repository's chitah first, in whichever environment runs the job (the conda env
# envs/chitah.yaml installs none; a stale installed copy must not win)
sys.path.insert(0, str(Path(snakemake.scriptdir).resolve().parents[1]))  # noqa: F821

from chitah.method.settings import Settings  # noqa: E402
from chitah.progress import Progress, Tee  # noqa: E402
from chitah.steps.classify import classify_stack  # noqa: E402

sm = snakemake  # noqa: F821
label = f"classify {sm.wildcards.release}/{sm.wildcards.tile}"
# progress lines (at most every 5 s) in the log and on the console: the job's own stderr,
# which Snakemake passes through (sys.stderr is the log from the first line on)
both = Tee(sys.stderr, sys.__stderr__)
s = classify_stack(sm.input.stack, sm.output[0], settings=Settings.from_dict(sm.params.settings),
                   jobs=sm.threads, chunk_size=16,  # a progress line can come every 16 objects
                   progress=lambda n: Progress(n, label, stream=both, every=5.0))
print(s, file=sys.stderr)
print(f"{label}: {s['quad_lenses']} quad and {s['double_lenses']} double lenses of "
      f"{s['n_objects']} objects in {s['seconds']:.0f} s", file=both)
