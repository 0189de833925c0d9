"""The PSF of one tile and band."""

import json
import sys

sys.stderr = open(snakemake.log[0], "w")  # noqa: F821 - snakemake is injected

from chitah.steps.tile import psf_step  # noqa: E402

sm = snakemake  # noqa: F821
opts = dict(sm.params.options)
info = psf_step(sm.params.release_dir, sm.wildcards.tile, sm.wildcards.band,
                sm.input.detections, sm.output.fits, sm.output.info,
                size=opts.get("size", 31), min_stars=opts.get("min_stars", 5),
                fallback_fwhm=opts.get("fallback_fwhm"), method=opts.get("method", "stack"),
                user_psf=sm.input.get("user"))
print(json.dumps(info, default=float), file=sys.stderr)
