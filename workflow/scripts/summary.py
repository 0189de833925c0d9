"""Summary of a release (injected lenses recovered for the demo)."""

import json
import sys

sys.stderr = open(snakemake.log[0], "w")  # noqa: F821 - snakemake is injected

from chitah.io.release import summarize_release  # noqa: E402

sm = snakemake  # noqa: F821
s = summarize_release(sm.input.catalogue, sm.output.summary, sm.output.table,
                      truth=sm.input.truth[0] if sm.input.truth else None)
print(json.dumps(s), file=sys.stderr)
