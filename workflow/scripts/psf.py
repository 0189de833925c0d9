"""The PSF of one tile and band."""

import json
import sys
from pathlib import Path

sys.stderr = open(snakemake.log[0], "w")  # noqa: F821 - snakemake is injected
# this repository's chitah first, in whichever environment runs the job (the conda env
# envs/chitah.yaml installs none; a stale installed copy must not win)
sys.path.insert(0, str(Path(snakemake.scriptdir).resolve().parents[1]))  # noqa: F821

from chitah.steps.tile import psf_step  # noqa: E402

sm = snakemake  # noqa: F821
info = psf_step(sm.params.release_dir, sm.wildcards.tile, sm.wildcards.band,
                sm.input.detections, sm.output.fits, sm.output.info,
                user_psf=sm.input.get("user"), record_failure=True,
                **sm.params.options)  # defaults: the schema
print(json.dumps(info, default=float), file=sys.stderr)
