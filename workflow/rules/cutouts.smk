# Cutout stacks (Contract 1) of the preselected objects, both bands on one grid.


rule cutouts:
    input:
        preselected=_manifest("preselect"),
        psf=_manifest("psf"),
    output:
        "results/{release}/cutouts/_chunks/{chunk}.json",
    params:
        tiles=get_chunk_tiles,
        bands=get_bands_param,
        tile_files=get_chunk_tile_files,
        release_dir=get_release_dir_param,
        size=config["cutouts"]["size"],
    log:
        "logs/{release}/cutouts/_chunks/{chunk}.log",
    benchmark:
        "benchmarks/{release}/cutouts/{chunk}.tsv"
    threads: 1
    resources:
        mem_mb=1500,
        runtime=chunk_runtime(5, 1),
    group:
        "chunk"
    conda:
        "../../envs/chitah.yaml"
    script:
        "../scripts/cutouts.py"
