"""Cut the preselected objects of a tile out of both bands."""

import sys
from pathlib import Path

sys.stderr = open(snakemake.log[0], "w")  # noqa: F821 - snakemake is injected
# this repository's chitah first, in whichever environment runs the job (the conda env
# envs/chitah.yaml installs none; a stale installed copy must not win)
sys.path.insert(0, str(Path(snakemake.scriptdir).resolve().parents[1]))  # noqa: F821

from chitah.steps.tile import cutout_step  # noqa: E402

sm = snakemake  # noqa: F821
blue, red = sm.params.bands
n = cutout_step(sm.params.release_dir, sm.wildcards.tile, blue, red, sm.input.preselected,
                sm.input.psf_blue, sm.input.psf_red, sm.params.size, sm.output[0],
                record_failure=True)
print(f"{sm.wildcards.tile}: {n} cutouts", file=sys.stderr)
