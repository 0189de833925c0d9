"""The PSF-matching kernel of a tile."""

import json
import sys

sys.stderr = open(snakemake.log[0], "w")  # noqa: F821 - snakemake is injected

from chitah.io.stages import match_step  # noqa: E402

sm = snakemake  # noqa: F821
print(json.dumps(match_step(sm.input.blue, sm.input.red, sm.output.fits, sm.output.info)),
      file=sys.stderr)
