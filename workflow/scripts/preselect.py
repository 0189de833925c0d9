"""Preselect potential lens galaxies of a tile (measured on the galaxy, not the blend)."""

import json
import sys
from pathlib import Path

sys.stderr = open(snakemake.log[0], "w")  # noqa: F821 - snakemake is injected
# this repository's chitah first, in whichever environment runs the job (the conda env
# envs/chitah.yaml installs none; a stale installed copy must not win)
sys.path.insert(0, str(Path(snakemake.scriptdir).resolve().parents[1]))  # noqa: F821

from chitah.steps.tile import preselect_step  # noqa: E402

sm = snakemake  # noqa: F821
blue, red = sm.params.bands
record = preselect_step(sm.params.release_dir, sm.wildcards.tile, blue, red,
                        sm.input.detections, sm.input.psf_blue, sm.input.psf_red,
                        dict(sm.params.cuts), sm.output[0],
                        catalogue=sm.input.catalogue[0] if sm.input.catalogue else None,
                        record_failure=True)
print(json.dumps(record, default=float), file=sys.stderr)
