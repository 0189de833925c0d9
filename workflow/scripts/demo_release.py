"""Simulate the demo release (chitah.sim.demo) into its folder."""

import sys
from pathlib import Path

sys.stderr = open(snakemake.log[0], "w")  # noqa: F821 - snakemake is injected
# this repository's chitah first, in whichever environment runs the job (the conda env
# envs/chitah.yaml installs none; a stale installed copy must not win)
sys.path.insert(0, str(Path(snakemake.scriptdir).resolve().parents[1]))  # noqa: F821

from chitah.steps.tile import make_demo_release  # noqa: E402

make_demo_release(snakemake.params.out_dir, snakemake.params.options,  # noqa: F821
                  jobs=snakemake.threads)  # noqa: F821
