"""Summary of a release: counts, the loss funnel, injected lenses' fates (simulations)."""

import json
import sys

sys.stderr = open(snakemake.log[0], "w")  # noqa: F821 - snakemake is injected

from chitah.steps.release import summarize_release  # noqa: E402

sm = snakemake  # noqa: F821
s = summarize_release(sm.input.catalogue, sm.output.summary, sm.output.table,
                      truth=sm.input.truth[0] if sm.input.truth else None,
                      preselected=list(sm.input.preselected), funnel_png=sm.output.funnel)
print(json.dumps({k: v for k, v in s.items() if k != "injected"}), file=sys.stderr)
