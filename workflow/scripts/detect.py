"""Detect sources on a tile's red band and measure both bands."""

import sys
from pathlib import Path

sys.stderr = open(snakemake.log[0], "w")  # noqa: F821 - snakemake is injected
# this repository's chitah first, in whichever environment runs the job (the conda env
# envs/chitah.yaml installs none; a stale installed copy must not win)
sys.path.insert(0, str(Path(snakemake.scriptdir).resolve().parents[1]))  # noqa: F821

from chitah.steps.tile import detect_step  # noqa: E402

sm = snakemake  # noqa: F821
blue, red = sm.params.bands
n = detect_step(sm.params.release_dir, sm.wildcards.tile, blue, red, sm.output[0],
                zeropoint=sm.params.zeropoint, record_failure=True, **sm.params.options)
print(f"{sm.wildcards.tile}: {n} sources", file=sys.stderr)
