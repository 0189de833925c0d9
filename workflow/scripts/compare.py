"""New, lost and changed candidates between two releases."""

import json
import sys
from pathlib import Path

sys.stderr = open(snakemake.log[0], "w")  # noqa: F821 - snakemake is injected
# this repository's chitah first, in whichever environment runs the job (the conda env
# envs/chitah.yaml installs none; a stale installed copy must not win)
sys.path.insert(0, str(Path(snakemake.scriptdir).resolve().parents[1]))  # noqa: F821

from chitah.steps.release import compare_releases  # noqa: E402

sm = snakemake  # noqa: F821
print(json.dumps(compare_releases(sm.input.old, sm.input.new, sm.output[0]), default=str),
      file=sys.stderr)
