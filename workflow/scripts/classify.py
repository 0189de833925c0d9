"""Classify a tile's cutouts as Cases 1/2 (the first attempt)."""

import sys

sys.stderr = open(snakemake.log[0], "w")  # noqa: F821 - snakemake is injected

from chitah.method.settings import Settings  # noqa: E402
from chitah.steps.classify import classify_stack  # noqa: E402

sm = snakemake  # noqa: F821
s = classify_stack(sm.input.stack, sm.output[0], settings=Settings.from_dict(sm.params.settings),
                   stage="first", jobs=sm.threads)
print(s, file=sys.stderr)
