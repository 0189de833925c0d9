# Classification: Cases 1/2 (quasar bluer), then in the same job the Case 3/4 retry of the
# non-lenses and double lenses (the first attempt carried in memory), re-decided.


rule classify:
    input:
        stack="results/{release}/cutouts/{tile}.h5",
    output:
        "results/{release}/classify/{tile}.h5",
    params:
        settings=get_classify_settings(),
    log:
        "logs/{release}/classify/{tile}.log",
    benchmark:
        "benchmarks/{release}/classify/{tile}.tsv"
    threads: 1
    resources:
        mem_mb=1500,
        runtime=60,
    group:
        "tile"
    conda:
        "../../envs/chitah.yaml"
    script:
        "../scripts/classify.py"
