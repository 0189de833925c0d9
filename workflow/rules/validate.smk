# Validation on real lenses and skies (target: snakemake validate).


rule validate:
    input:
        get_validation_data,
    output:
        record=report(
            "results/validation/validation.json",
            caption="../report/validation.rst",
            category="Validation",
        ),
        figure=report(
            "results/validation/cosmos5921.png",
            caption="../report/cosmos.rst",
            category="Validation",
        ),
        table="results/validation/known_lenses.ecsv",
    params:
        data=get_validation_dir,
        settings=get_classify_settings(),
    log:
        "logs/validation.log",
    threads: 1
    resources:
        mem_mb=1500,
        runtime=20,
    conda:
        "../../envs/chitah.yaml"
    script:
        "../scripts/validate.py"
