# Detection on the red band (forced photometry in the blue) and the preselection cuts,
# measured on each object's galaxy once its quasar light is taken out (needs the PSFs).
# Every per-tile rule runs over a chunk of tiles (`tiles_per_job`; chitah.steps.chunk):
# each tile's files as before, the job's output the chunk's manifest.  Only detection
# lists the tiles' images as input (the later steps depend on its manifest, so a replaced
# image reruns them too; each tile's own record says which tiles to redo): Snakemake
# resolves every input file of every job, ~0.5 ms each, most of a large release's planning.


rule detect:
    input:
        get_chunk_images,
    output:
        "results/{release}/detect/_chunks/{chunk}.json",
    params:
        tiles=get_chunk_tiles,
        bands=get_bands_param,
        tile_files=get_chunk_tile_files,
        release_dir=get_release_dir_param,
        zeropoint=get_zeropoint_param,
        options=config.get("detect", {}),
    log:
        "logs/{release}/detect/_chunks/{chunk}.log",
    benchmark:
        "benchmarks/{release}/detect/{chunk}.tsv"
    threads: 1
    resources:
        mem_mb=1500,
        runtime=chunk_runtime(5, 2),
    group:
        "chunk"
    conda:
        "../../envs/chitah.yaml"
    script:
        "../scripts/detect.py"


rule preselect:
    input:
        detections=_manifest("detect"),
        psf=_manifest("psf"),
        catalogues=get_catalogues,
    output:
        "results/{release}/preselect/_chunks/{chunk}.json",
    params:
        tiles=get_chunk_tiles,
        bands=get_bands_param,
        tile_files=get_chunk_tile_files,
        release_dir=get_release_dir_param,
        catalogue=get_catalogue_pattern,
        cuts=config.get("preselect", {}),
    log:
        "logs/{release}/preselect/_chunks/{chunk}.log",
    benchmark:
        "benchmarks/{release}/preselect/{chunk}.tsv"
    threads: 1
    resources:
        mem_mb=500,
        runtime=chunk_runtime(5, 1),
    group:
        "chunk"
    conda:
        "../../envs/chitah.yaml"
    script:
        "../scripts/preselect.py"
