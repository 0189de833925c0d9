"""The release's candidate catalogue, with provenance."""

import sys
from pathlib import Path

sys.stderr = open(snakemake.log[0], "w")  # noqa: F821 - snakemake is injected
# this repository's chitah first, in whichever environment runs the job (the conda env
# envs/chitah.yaml installs none; a stale installed copy must not win)
sys.path.insert(0, str(Path(snakemake.scriptdir).resolve().parents[1]))  # noqa: F821

from chitah.steps.release import aggregate_release  # noqa: E402

sm = snakemake  # noqa: F821
n = aggregate_release(list(sm.params.catalogues), list(sm.params.stacks), sm.output[0],
                      release=sm.wildcards.release, config=dict(sm.params.config),
                      inputs=list(sm.params.tiles))
print(f"{n} candidates", file=sys.stderr)
