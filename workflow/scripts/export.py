"""The candidates of a release as CSV and as a DS9 region file."""

import sys

sys.stderr = open(snakemake.log[0], "w")  # noqa: F821 - snakemake is injected

from chitah.steps.release import export_candidates  # noqa: E402

sm = snakemake  # noqa: F821
print(export_candidates(sm.input[0], sm.output.csv, sm.output.regions), "candidates",
      file=sys.stderr)
