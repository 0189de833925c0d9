"""Summary of a release: counts, the loss funnel, injected lenses' fates (simulations), and
its section of the report's front page."""

import json
import sys
from pathlib import Path

sys.stderr = open(snakemake.log[0], "w")  # noqa: F821 - snakemake is injected
# this repository's chitah first, in whichever environment runs the job (the conda env
# envs/chitah.yaml installs none; a stale installed copy must not win)
sys.path.insert(0, str(Path(snakemake.scriptdir).resolve().parents[1]))  # noqa: F821

from chitah.steps.release import summarize_release  # noqa: E402

sm = snakemake  # noqa: F821
s = summarize_release(sm.input.catalogue, sm.output.summary, sm.output.table,
                      truth=sm.input.truth[0] if sm.input.truth else None,
                      preselected=list(sm.params.preselected), funnel_png=sm.output.funnel,
                      page=sm.output.page,
                      links={"the loss funnel figure": sm.output.funnel,
                             "the candidate table (ECSV)": sm.output.table,
                             "summary.json": sm.output.summary})
print(json.dumps({k: v for k, v in s.items() if k != "injected"}), file=sys.stderr)
