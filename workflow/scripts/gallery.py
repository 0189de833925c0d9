"""Figures of every candidate, contact sheets and chi^2 histograms of a release (with a
truth table: injected lenses and false candidates marked), and their section of the
report's front page."""

import sys

sys.stderr = open(snakemake.log[0], "w")  # noqa: F821 - snakemake is injected

from chitah.method.settings import Settings  # noqa: E402
from chitah.steps.release import gallery  # noqa: E402

sm = snakemake  # noqa: F821
n = gallery(sm.input.catalogue, sm.output.figures, {"quad": sm.output.quads,
                                                     "double": sm.output.doubles},
            sm.output.chi2, settings=Settings.from_dict(sm.params.settings), jobs=sm.threads,
            truth=sm.input.truth[0] if sm.input.truth else None, page=sm.output.page,
            index=sm.output.index)
print(f"{n} candidate figures", file=sys.stderr)
