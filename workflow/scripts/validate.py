"""Validation on real lenses and skies (chitah validate)."""

import json
import os
import sys
from pathlib import Path

sys.stderr = open(snakemake.log[0], "w")  # noqa: F821 - snakemake is injected
# this repository's chitah first, in whichever environment runs the job (the conda env
# envs/chitah.yaml installs none; a stale installed copy must not win)
sys.path.insert(0, str(Path(snakemake.scriptdir).resolve().parents[1]))  # noqa: F821

from chitah.method.settings import Settings  # noqa: E402
from chitah.steps.validation import run_validation  # noqa: E402

sm = snakemake  # noqa: F821
r = run_validation(sm.params.data, os.path.dirname(sm.output.record),
                   settings=Settings.from_dict(sm.params.settings))
print(json.dumps(r["cosmos5921"], default=float), file=sys.stderr)
