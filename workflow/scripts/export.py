"""The candidates of a release as CSV and as a DS9 region file."""

import sys
from pathlib import Path

sys.stderr = open(snakemake.log[0], "w")  # noqa: F821 - snakemake is injected
# this repository's chitah first, in whichever environment runs the job (the conda env
# envs/chitah.yaml installs none; a stale installed copy must not win)
sys.path.insert(0, str(Path(snakemake.scriptdir).resolve().parents[1]))  # noqa: F821

from chitah.steps.release import export_candidates  # noqa: E402

sm = snakemake  # noqa: F821
print(export_candidates(sm.input[0], sm.output.csv, sm.output.regions), "candidates",
      file=sys.stderr)
