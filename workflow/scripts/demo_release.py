"""Simulate the demo release (chitah.sim.demo) into its folder."""

import sys

sys.stderr = open(snakemake.log[0], "w")  # noqa: F821 - snakemake is injected

from chitah.steps.tile import make_demo_release  # noqa: E402

make_demo_release(snakemake.params.out_dir, snakemake.params.options)  # noqa: F821
