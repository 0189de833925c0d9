"""Cut the preselected objects of a tile out of both bands."""

import sys

sys.stderr = open(snakemake.log[0], "w")  # noqa: F821 - snakemake is injected

from chitah.steps.tile import cutout_step  # noqa: E402

sm = snakemake  # noqa: F821
blue, red = sm.params.bands
n = cutout_step(sm.params.release_dir, sm.wildcards.tile, blue, red, sm.input.preselected,
                sm.input.psf_blue, sm.input.psf_red, sm.params.size, sm.output[0],
                record_failure=True)
print(f"{sm.wildcards.tile}: {n} cutouts", file=sys.stderr)
