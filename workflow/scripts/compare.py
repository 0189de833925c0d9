"""New, lost and changed candidates between two releases."""

import json
import sys

sys.stderr = open(snakemake.log[0], "w")  # noqa: F821 - snakemake is injected

from chitah.steps.release import compare_releases  # noqa: E402

sm = snakemake  # noqa: F821
print(json.dumps(compare_releases(sm.input.old, sm.input.new, sm.output[0]), default=str),
      file=sys.stderr)
