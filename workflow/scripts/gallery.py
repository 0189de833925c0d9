"""Figures of every candidate, contact sheets and chi^2 histograms of a release (with a
truth table: injected lenses and false candidates marked), and their section of the
report's front page."""

import sys
from pathlib import Path

sys.stderr = open(snakemake.log[0], "w")  # noqa: F821 - snakemake is injected
# this repository's chitah first, in whichever environment runs the job (the conda env
# envs/chitah.yaml installs none; a stale installed copy must not win)
sys.path.insert(0, str(Path(snakemake.scriptdir).resolve().parents[1]))  # noqa: F821

from chitah.method.settings import Settings  # noqa: E402
from chitah.progress import Progress, Tee  # noqa: E402
from chitah.steps.release import gallery  # noqa: E402

sm = snakemake  # noqa: F821
label = f"gallery {sm.wildcards.release}: candidate figures"
both = Tee(sys.stderr, sys.__stderr__)  # the log and the console, as in classify.py
n = gallery(sm.input.catalogue, sm.output.figures, {"quad": sm.output.quads,
                                                     "double": sm.output.doubles},
            sm.output.chi2, settings=Settings.from_dict(sm.params.settings), jobs=sm.threads,
            truth=sm.input.truth[0] if sm.input.truth else None, page=sm.output.page,
            index=sm.output.index,
            progress=lambda k: Progress(k, label, stream=both, every=5.0, unit="figures"))
print(f"{n} candidate figures", file=sys.stderr)
