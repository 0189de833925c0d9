"""The PSF of both bands of a chunk's tiles."""

import sys
from pathlib import Path

sys.stderr = open(snakemake.log[0], "w")  # noqa: F821 - snakemake is injected
# this repository's chitah first, in whichever environment runs the job (the conda env
# envs/chitah.yaml installs none; a stale installed copy must not win)
sys.path.insert(0, str(Path(snakemake.scriptdir).resolve().parents[1]))  # noqa: F821

from chitah.steps.jobs import Layout, psf_chunk  # noqa: E402

sm = snakemake  # noqa: F821
psf_chunk(Layout(sm.wildcards.release, *sm.params.bands), sm.params.tiles,
          sm.params.release_dir, sm.params.tile_files, sm.output[0],
          options=sm.params.options, user_psf=sm.params.user)  # defaults: the schema
