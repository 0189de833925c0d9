# Classification: Cases 1/2 (quasar bluer), then in the same job the Case 3/4 retry of the
# non-lenses and double lenses (the first attempt carried in memory), re-decided.


rule classify:
    input:
        stacks=_manifest("cutouts"),
    output:
        "results/{release}/classify/_chunks/{chunk}.json",
    params:
        tiles=get_chunk_tiles,
        bands=get_bands_param,
        settings=get_classify_settings(),
    log:
        "logs/{release}/classify/_chunks/{chunk}.log",
    benchmark:
        "benchmarks/{release}/classify/{chunk}.tsv"
    threads: 1
    resources:
        mem_mb=1500,
        runtime=chunk_runtime(10, 5),
    group:
        "chunk"
    conda:
        "../../envs/chitah.yaml"
    script:
        "../scripts/classify.py"
