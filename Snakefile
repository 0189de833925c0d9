# chitah: a survey pipeline for strongly lensed quasars (Chan et al. 2015).
# Stages: tiles -> detect/preselect -> PSF -> cutouts -> classify (Cases 1/2, then 3/4)
#         -> per-release catalogue -> summary, comparison of releases, report
#         (its front page: workflow/report/workflow.rst).

import sys

from snakemake.utils import min_version, validate

# this repository's chitah for the checks and input functions below, as for the jobs
# (workflow/scripts/*.py): an installed copy of another version must not win
sys.path.insert(0, workflow.basedir)

min_version("9.0")


configfile: "config.yaml"


# a key of the classify: block that was removed is named with why, before the schema
# (which would only call it unexpected)
from chitah.method.settings import removed_keys_message

_removed = removed_keys_message(config.get("classify") or {})
if _removed:
    sys.exit(f"chitah workflow: config classify: {_removed}")
validate(config, "workflow/schemas/config.schema.yaml")


# snakemake --report report.html opens on this page: what ran, the funnel, the candidates
report: "workflow/report/workflow.rst"


include: "workflow/rules/common.smk"
include: "workflow/rules/demo.smk"
include: "workflow/rules/preselect.smk"
include: "workflow/rules/psf.smk"
include: "workflow/rules/cutouts.smk"
include: "workflow/rules/classify.smk"
include: "workflow/rules/report.smk"
include: "workflow/rules/aggregate.smk"
include: "workflow/rules/validate.smk"


rule all:
    input:
        get_final_outputs(),
    default_target: True


onsuccess:
    print_run_summary()
