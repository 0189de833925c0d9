"""Classify a tile's cutouts: Cases 1/2, then the Case 3/4 retry, into its catalogue."""

import sys
from pathlib import Path

sys.stderr = open(snakemake.log[0], "w")  # noqa: F821 - snakemake is injected
# this repository's chitah first, in whichever environment runs the job (the conda env
# envs/chitah.yaml installs none; a stale installed copy must not win)
sys.path.insert(0, str(Path(snakemake.scriptdir).resolve().parents[1]))  # noqa: F821

from chitah.method.settings import Settings  # noqa: E402
from chitah.steps.classify import classify_stack  # noqa: E402

sm = snakemake  # noqa: F821
s = classify_stack(sm.input.stack, sm.output[0], settings=Settings.from_dict(sm.params.settings),
                   jobs=sm.threads)
print(s, file=sys.stderr)
